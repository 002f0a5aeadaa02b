// Structures on many ranks: the replicated structures and the candidates
// gathered in id order give bitwise the same run on 1, 2 and 4 ranks as the
// one-process engine (docs/theory.md "Suspended structures"): a fast bead
// that crosses rank boundaries and periodic faces in a periodic box, and a
// piston on a rank boundary between x walls (diffuse at one end, so the
// diffuse-wall candidates are exercised), 40 steps, every particle and the
// structure compared bit for bit after gathering by id, splits along x, y, z.
//
// Broken variant, to show the comparison can fail: the serial run with the
// structure one step behind differs.
#include <gtest/gtest.h>

#include <mpi.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/structures/structure_set.hpp"
#include "particle_gather.hpp"

using namespace fluctus;
using namespace fluctus::particles;
using namespace fluctus::structures;
using test::gather;
using test::hash;
using test::Particle;

namespace {

const core::Grid kHydro({8, 8, 8}, {8.0, 8.0, 8.0});
constexpr int kSteps = 40;

DsmcParams gas_params() {
  DsmcParams p;
  p.n_eff = 1.0 / (std::sqrt(2.0) * std::numbers::pi * 1.0) / 5.0;  // λ = 1 at 5 per cell
  return p;
}

struct Case {
  const char* name;
  DomainBoundaries bc;
  std::vector<Bead> beads;
  std::vector<Piston> pistons;
};

Case bead_case() {
  Bead b;
  b.position = {3.9, 4.05, 7.6};  // on the x and y rank boundaries, across the periodic z faces
  b.velocity = {0.6, -0.5, 0.4};
  b.radius = 1.2;
  b.mass = 15.0;
  return {"bead", DomainBoundaries::all(FaceBoundary::periodic()), {b}, {}};
}

Case piston_case() {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[0] = {FaceBoundary::specular(), FaceBoundary::diffuse(1.2)};
  Piston p;
  p.position = 4.0 + 1e-3;  // on the rank boundary of 2 and 4 ranks along x
  p.velocity = -0.3;
  p.mass = 12.0;
  return {"piston", bc, {}, {p}};
}

struct Result {
  std::vector<Particle> particles;
  std::vector<double> structure;  // every structure's position, velocity, impulse
};

std::vector<double> state(const StructureSet& s) {
  std::vector<double> out;
  for (const Bead& b : s.beads())
    for (std::size_t d = 0; d < 3; ++d) out.insert(out.end(), {b.position[d], b.velocity[d], b.impulse[d]});
  for (const Piston& p : s.pistons()) out.insert(out.end(), {p.position, p.velocity, p.impulse});
  return out;
}

// The gas (init_gas over id slices, particles inside a bead removed) on `comm`
// split as `split`; or, with comm = MPI_COMM_SELF and no split, the one-process engine.
Result run(const Case& c, MPI_Comm comm, std::array<int, 3> split, bool serial, int steps) {
  const DsmcParams p = gas_params();
  const core::Rng rng(7);
  StructureSet set(c.beads, c.pistons);
  set.validate(kHydro, c.bc);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(5.0 * static_cast<double>(kHydro.num_cells()));
  std::unique_ptr<Dsmc> dsmc;
  std::unique_ptr<core::Decomposition> dec;
  std::unique_ptr<ParticleDomain> domain;
  if (serial) {
    dsmc = std::make_unique<Dsmc>(kHydro, c.bc, p, std::make_unique<NtcHardSphere>(p, kHydro), rng);
    init_gas(dsmc->store(), kHydro, g, p.mass, rng, 0, g.num_particles);
  } else {
    const std::array<bool, 3> periodic{c.bc.face[0][0].kind == BoundaryKind::kPeriodic,
                                       c.bc.face[1][0].kind == BoundaryKind::kPeriodic,
                                       c.bc.face[2][0].kind == BoundaryKind::kPeriodic};
    dec = std::make_unique<core::Decomposition>(kHydro, core::Comm(comm), periodic, split);
    domain = std::make_unique<ParticleDomain>(*dec);
    dsmc = std::make_unique<Dsmc>(*domain, c.bc, p, std::make_unique<NtcHardSphere>(p, domain->local_cells()), rng);
    const auto r = static_cast<std::uint64_t>(dec->rank()), P = static_cast<std::uint64_t>(dec->size());
    init_gas(dsmc->store(), kHydro, g, p.mass, rng, g.num_particles * r / P, g.num_particles * (r + 1) / P);
  }
  set.exclude(dsmc->store(), kHydro);
  dsmc->set_stream_hook(&set);
  dsmc->sort();
  for (int s = 0; s < steps; ++s) dsmc->step(0.2);
  return {gather(dsmc->store(), serial ? MPI_COMM_SELF : comm), state(set)};
}

std::size_t differing(const Result& a, const Result& b) {
  if (a.particles.size() != b.particles.size() || a.structure.size() != b.structure.size()) return ~std::size_t{0};
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.particles.size(); ++i)
    n += std::memcmp(&a.particles[i], &b.particles[i], sizeof(Particle)) != 0 ? 1 : 0;
  for (std::size_t k = 0; k < a.structure.size(); ++k) n += a.structure[k] != b.structure[k] ? 1 : 0;
  return n;
}

void expect_identical(const Case& c) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  Result serial;
  if (rank == 0) serial = run(c, MPI_COMM_SELF, {0, 0, 0}, true, kSteps);
  std::vector<std::array<int, 3>> splits{{0, 0, 0}};
  if (size > 1) splits.insert(splits.end(), {{size, 1, 1}, {1, size, 1}, {1, 1, size}});
  for (const auto& split : splits) {
    const Result dist = run(c, MPI_COMM_WORLD, split, false, kSteps);
    if (rank != 0) continue;
    SCOPED_TRACE(std::string(c.name) + ", split " + std::to_string(split[0]) + "x" + std::to_string(split[1]) + "x" +
                 std::to_string(split[2]));
    EXPECT_EQ(differing(dist, serial), 0u);
    std::printf("[structures mpi] %s on %d rank(s), split %dx%dx%d: %zu particles, hash %016llx (serial %016llx), "
                "structure x %.6f v %.6f\n",
                c.name, size, split[0], split[1], split[2], dist.particles.size(),
                static_cast<unsigned long long>(hash(dist.particles)),
                static_cast<unsigned long long>(hash(serial.particles)), dist.structure[0], dist.structure[1]);
  }
  if (rank == 0) {
    // Not vacuous: the structure moved and the state one step behind differs.
    EXPECT_NE(serial.structure[1], c.beads.empty() ? c.pistons[0].velocity : c.beads[0].velocity[0]);
    const Result behind = run(c, MPI_COMM_SELF, {0, 0, 0}, true, kSteps - 1);
    EXPECT_GT(differing(behind, serial), serial.particles.size() / 2);
  }
}

}  // namespace

TEST(StructuresMpi, BeadAcrossRankBoundariesBitwise) { expect_identical(bead_case()); }

TEST(StructuresMpi, PistonOnARankBoundaryBitwise) { expect_identical(piston_case()); }
