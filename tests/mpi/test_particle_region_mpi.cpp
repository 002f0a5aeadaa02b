// The particle region (ParticleDomain with a box of hydro cells smaller than
// the grid): on 1, 2 and 4 ranks, split along x, y or as the decomposition
// chooses, the particle states are bitwise those of the same region on
// MPI_COMM_SELF (gathered to rank 0 in id order), including a rank whose block
// is empty (4 ranks along x: blocks [0,2), [2,4), [4,6), [6,8) against the
// region [1,6)); the region's faces inside the grid are open (the particles
// leaving are removed, and as many as free flight predicts); a periodic
// direction the region spans stays periodic, a wall it reaches stays a wall;
// a FaceTally on the region's grid counts every removal (mass, and the
// energy the gas lost to round-off); sampling onto the hydro cells fills the
// region's cells only; a shift by a
// hydro cell removes exactly the particles of the cells it leaves, keeps the
// collision state of the cells it keeps, and runs on bitwise on any rank count;
// idsmc on a region of whole rank blocks (one of them empty) runs bitwise too.
//
// Grid 8 x 4 x 2 hydro cells of size 1, periodic x and y, specular walls in z;
// 2 particle cells per hydro cell along x; region x in [1, 6), all of y and z:
// open faces at x = 1 and x = 6 (inside the periodic x direction), periodic y,
// walls z. 40 particles per particle cell at the start (3200 in the region).
//
// Physics check (the open faces remove what leaves, nothing else): the first
// stream of a uniform Maxwellian gas of number density n at k_B T = 1 (m = 1)
// removes on average N = 2 A n Δt sqrt(k_B T/(2π m)) particles through the two
// open faces of area A = 4 × 2 (free flight; a particle needs |v_x| Δt > 5 to
// cross the region, probability ~1e-22 at Δt = 0.25). With n = 80, Δt = 0.25:
// N = 127.7, a Poisson count (each particle leaves independently with a small
// probability), σ = sqrt(N) = 11.3; pass at 4σ. Broken variant: the faces the
// whole grid has (periodic x, no region boundaries) remove none and fail it.
#include <gtest/gtest.h>

#include <mpi.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <numbers>
#include <set>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/isotropic_dsmc.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/particles/sampling.hpp"
#include "particle_gather.hpp"

using namespace fluctus;
using namespace fluctus::particles;

namespace {

using test::gather;
using test::hash;
using test::Particle;

const core::Grid kHydro({8, 4, 2}, {8.0, 4.0, 2.0});
const core::Box kRegion{{1, 0, 0}, {5, 4, 2}};
constexpr std::array<int, 3> kRefine{2, 1, 1};
constexpr double kPerCell = 40.0, kDt = 0.25;
constexpr int kSteps = 12;

DomainBoundaries grid_faces() {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[2][0] = FaceBoundary::specular();
  bc.face[2][1] = FaceBoundary::specular();
  return bc;
}

DsmcParams gas_params() {
  DsmcParams p;
  p.n_eff = 0.02;  // λ = 1/(√2 π n N_ef d²) ≈ 0.14: collisions matter
  return p;
}

struct Outcome {
  std::vector<Particle> particles;  // rank 0: all, by id
  std::int64_t removed = 0;         // by open faces, all ranks
  std::int64_t first_removed = 0;   // by the first stream
  std::int64_t shifted_out = 0;     // by the shift
  std::int64_t in_left_cell = 0;    // particles in hydro cells x = 1 just before the shift
  int empty_ranks = 0;
  double sampled_mass = 0, sampled_outside = 0;  // Σ ρ V over the region's hydro cells, and elsewhere
  std::int64_t count_before_sample = 0;
  double tally_mass = 0, tally_energy = 0;  // inflow through the region's boundary (tally), all ranks
  double energy_change = 0;                 // Σ m v²/2 at the end − at the start (before a shift)
};

/// The region on the decomposition of `comm` (ranks per direction `split`):
/// kSteps steps, then (with `shift`) the region moved by +1 hydro cell in x
/// and kSteps more. `whole_grid_faces`: the broken variant (the grid's faces,
/// no open region faces).
Outcome run(MPI_Comm comm, std::array<int, 3> split, bool shift, bool whole_grid_faces = false, int steps = kSteps) {
  const core::Comm c(comm);
  const core::Decomposition dec(kHydro, c, {true, true, false}, split);
  const ParticleDomain domain(dec, kRefine, kRegion);
  const DsmcParams p = gas_params();
  const core::Rng rng(77);
  Dsmc dsmc(domain, grid_faces(), p, std::make_unique<NtcHardSphere>(p, domain.local_cells()), rng);
  EXPECT_EQ(dsmc.boundaries().face[0][0].kind, BoundaryKind::kOpen);  // the engine's region faces
  Outcome out;
  const auto n = static_cast<std::uint64_t>(kPerCell * static_cast<double>(domain.region_cells().num_cells()));
  const auto r = static_cast<std::uint64_t>(dec.rank()), P = static_cast<std::uint64_t>(dec.size());
  GasInit g;
  g.num_particles = n;
  init_gas(dsmc.store(), domain.region_cells(), g, p.mass, rng, n * r / P, n * (r + 1) / P);
  dsmc.sort();
  out.empty_ranks = static_cast<int>(c.sum(std::int64_t{domain.empty() ? 1 : 0}));
  // Every crossing of the region's faces, on the region's grid (the x faces
  // are its boundary; z walls tally out and back in, net zero).
  FaceTally tally(dsmc.global_cells(), p.mass);
  const core::FaceSet boundary =
      core::FaceSet::box_boundary(dsmc.global_cells(), dsmc.global_cells().box(), {false, true, false});
  tally.select(boundary);
  if (!whole_grid_faces) dsmc.set_face_tally(&tally);
  const double e0 = c.sum(totals(dsmc.store(), p.mass).kinetic_energy);
  DomainBoundaries broken = dsmc.boundaries();
  broken.face[0] = {FaceBoundary::periodic(), FaceBoundary::periodic()};
  const auto step = [&](int s) {
    dsmc.set_step_count(static_cast<std::uint64_t>(s));
    std::uint64_t removed = 0;
    if (whole_grid_faces) {
      // The stream on the region's box with periodic x faces (one rank only).
      const auto key = static_cast<std::uint32_t>(s);
      removed = stream(dsmc.store(), dsmc.global_cells(), broken, kDt, p.mass, rng, key).removed;
    } else {
      removed = dsmc.stream(kDt).removed;
    }
    dsmc.sort();
    (void)dsmc.collide(kDt);
    return c.sum(static_cast<std::int64_t>(removed));
  };
  for (int s = 0; s < steps; ++s) {
    const std::int64_t k = step(s);
    if (s == 0) out.first_removed = k;
    out.removed += k;
  }
  if (whole_grid_faces) return out;
  out.energy_change = c.sum(totals(dsmc.store(), p.mass).kinetic_energy) - e0;
  const FaceFlux inflow = tally.inflow(boundary);
  out.tally_mass = c.sum(inflow.mass);
  out.tally_energy = c.sum(inflow.energy);
  dsmc.set_face_tally(nullptr);
  // Sampling onto the hydro cells: the region's cells hold the mass, the others zero.
  core::Field f = dec.make_field(hydro_species_component_names(), 0);
  const core::Box& pb = domain.local_box();
  std::array<int, 3> offset{};
  for (std::size_t u = 0; u < 3; ++u) offset[u] = pb.lo[u] / kRefine[u] - dec.local_box().lo[u];
  if (!domain.empty()) sample_onto_hydro(dsmc.store(), dsmc.cells(), kRefine, p.mass, p.n_eff, f, offset);
  double in = 0, outside = 0;
  const core::Box& hb = dec.local_box();
  for (int k = 0; k < hb.n[2]; ++k)
    for (int j = 0; j < hb.n[1]; ++j)
      for (int i = 0; i < hb.n[0]; ++i)
        (kRegion.contains(hb.lo[0] + i, hb.lo[1] + j, hb.lo[2] + k) ? in : outside) += f(0, i, j, k);
  out.sampled_mass = c.sum(in);
  out.sampled_outside = c.sum(outside);
  out.count_before_sample = c.sum(static_cast<std::int64_t>(dsmc.store().size()));
  if (shift) {
    std::int64_t left = 0;
    for (std::size_t i = 0; i < dsmc.store().size(); ++i) left += dsmc.store().x(0)[i] < 2.0 ? 1 : 0;
    out.in_left_cell = c.sum(left);
    // The NTC state of a cell the region keeps must follow it.
    const auto& ntc = dynamic_cast<const NtcHardSphere&>(*dsmc.model());
    std::vector<std::pair<std::uint64_t, double>> kept;
    for (std::size_t q = 0; q < domain.num_local_cells() && !dsmc.domain()->empty(); ++q)
      kept.emplace_back(dsmc.domain()->global_cell_id(q), ntc.vr_max()[q]);
    out.shifted_out = c.sum(static_cast<std::int64_t>(dsmc.shift_region({1, 0, 0})));
    EXPECT_EQ(dsmc.domain()->region().lo[0], 2);
    for (const auto& [id, vr] : kept) {
      if (const auto local = dsmc.domain()->local_cell_of(id)) {
        EXPECT_EQ(ntc.vr_max()[*local], vr) << "cell " << id;
      }
    }
    for (int s = steps; s < 2 * steps; ++s) out.removed += step(s);
  }
  out.particles = gather(dsmc.store(), comm);
  return out;
}

void expect_same(const Outcome& a, const Outcome& b) {
  ASSERT_EQ(a.particles.size(), b.particles.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    const Particle& x = a.particles[i];
    const Particle& y = b.particles[i];
    bool same = x.id == y.id && x.species == y.species;
    for (int d = 0; d < 3; ++d) same = same && x.x[d] == y.x[d] && x.v[d] == y.v[d];
    differ += same ? 0 : 1;
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(hash(a.particles), hash(b.particles));
  EXPECT_EQ(a.removed, b.removed);
  EXPECT_EQ(a.tally_mass, b.tally_mass);
  EXPECT_EQ(a.shifted_out, b.shifted_out);
}

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int world_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

}  // namespace

TEST(ParticleRegion, DomainGeometry) {
  const core::Decomposition dec(kHydro, core::Comm(MPI_COMM_SELF), {true, true, false});
  const ParticleDomain whole(dec, kRefine);
  EXPECT_TRUE(whole.whole_grid());
  EXPECT_EQ(whole.region_box(), whole.global_cells().box());
  const ParticleDomain d(dec, kRefine, kRegion);
  EXPECT_FALSE(d.whole_grid());
  EXPECT_EQ(d.region_box(), (core::Box{{2, 0, 0}, {10, 4, 2}}));
  EXPECT_EQ(d.region_cells().origin(0), 1.0);
  EXPECT_EQ(d.region_cells().length(0), 5.0);
  EXPECT_EQ(d.region_cells().dx(0), d.global_cells().dx(0));
  EXPECT_EQ(d.block(), (core::Box{{0, 0, 0}, {10, 4, 2}}));
  EXPECT_EQ(d.local_box(), d.region_box());
  EXPECT_EQ(d.global_cell_id(0), static_cast<std::uint64_t>(d.global_cells().cell_id(2, 0, 0)));
  EXPECT_EQ(d.local_cell_of(static_cast<std::uint64_t>(d.global_cells().cell_id(3, 1, 0))),
            std::optional<std::size_t>(11));
  EXPECT_FALSE(d.local_cell_of(static_cast<std::uint64_t>(d.global_cells().cell_id(1, 0, 0))).has_value());
  const DomainBoundaries f = d.region_boundaries(grid_faces());
  EXPECT_EQ(f.face[0][0].kind, BoundaryKind::kOpen);      // inside the periodic x
  EXPECT_EQ(f.face[0][1].kind, BoundaryKind::kOpen);
  EXPECT_EQ(f.face[1][0].kind, BoundaryKind::kPeriodic);  // spans y
  EXPECT_EQ(f.face[2][1].kind, BoundaryKind::kSpecular);  // reaches the z walls
  // A region on a wall keeps the wall there and opens the other face.
  const core::Decomposition walls(kHydro, core::Comm(MPI_COMM_SELF), {false, true, false});
  DomainBoundaries wb = grid_faces();
  wb.face[0] = {FaceBoundary::diffuse(1.0), FaceBoundary::specular()};
  const ParticleDomain at_wall(walls, kRefine, core::Box{{0, 0, 0}, {3, 4, 2}});
  const DomainBoundaries fw = at_wall.region_boundaries(wb);
  EXPECT_EQ(fw.face[0][0].kind, BoundaryKind::kDiffuse);
  EXPECT_EQ(fw.face[0][1].kind, BoundaryKind::kOpen);
  // Regions that leave the grid are refused, and a failed shift changes nothing.
  EXPECT_THROW(ParticleDomain(dec, kRefine, core::Box{{6, 0, 0}, {3, 4, 2}}), Error);
  EXPECT_THROW(ParticleDomain(dec, kRefine, core::Box{{0, 0, 0}, {0, 4, 2}}), Error);
  ParticleDomain m(dec, kRefine, kRegion);
  EXPECT_THROW(m.shift({3, 0, 0}), Error);
  EXPECT_EQ(m.region(), kRegion);
  m.shift({-1, 0, 0});
  EXPECT_EQ(m.region().lo[0], 0);
  EXPECT_EQ(m.region_cells().origin(0), 0.0);
}

TEST(ParticleRegion, BitwiseOnAnyRankCountWithEmptyBlocks) {
  const int rank = world_rank(), size = world_size();
  Outcome serial;
  if (rank == 0) serial = run(MPI_COMM_SELF, {0, 0, 0}, false);
  std::vector<std::array<int, 3>> splits{{0, 0, 0}};
  if (size > 1) splits.insert(splits.end(), {{size, 1, 1}, {1, size == 4 ? 4 : size, 1}});
  for (const auto& split : splits) {
    const Outcome dist = run(MPI_COMM_WORLD, split, false);
    if (rank != 0) continue;
    SCOPED_TRACE("split " + std::to_string(split[0]) + "x" + std::to_string(split[1]) + "x" + std::to_string(split[2]));
    expect_same(dist, serial);
    if (size == 4 && split[0] == 4) {
      EXPECT_EQ(dist.empty_ranks, 1);  // the block [6, 8) lies outside the region
    }
    std::printf("[region mpi] %d rank(s), split %dx%dx%d: %zu particles, %lld removed, %d empty block(s), hash "
                "%016llx\n",
                size, split[0], split[1], split[2], dist.particles.size(), static_cast<long long>(dist.removed),
                dist.empty_ranks, static_cast<unsigned long long>(hash(dist.particles)));
  }
}

TEST(ParticleRegion, OpenFacesRemoveTheFreeFlightOutflow) {
  if (world_rank() != 0) return;
  const Outcome r = run(MPI_COMM_SELF, {0, 0, 0}, false);
  // n = 40 per particle cell of volume 0.5; A = 4 x 2 per face.
  const double n = kPerCell / 0.5, A = 8.0;
  const double expected = 2.0 * A * n * kDt * std::sqrt(1.0 / (2.0 * std::numbers::pi));
  const double sigma = std::sqrt(expected);
  const auto first = static_cast<double>(r.first_removed);
  std::printf("[region] first stream removed %lld, free flight %.1f +- %.1f; %lld in %d steps\n",
              static_cast<long long>(r.first_removed), expected, sigma, static_cast<long long>(r.removed), kSteps);
  EXPECT_LT(std::fabs(first - expected), 4.0 * sigma);
  // Every removal is a particle fewer; sampling sees exactly the rest, in the region's cells only.
  const auto initial = static_cast<std::int64_t>(kPerCell * 5 * 2 * 4 * 2);
  EXPECT_EQ(static_cast<std::int64_t>(r.particles.size()), initial - r.removed);
  // The tally of the region's faces accounts for every removal: mass and energy out.
  EXPECT_EQ(r.tally_mass, -static_cast<double>(r.removed));
  EXPECT_NEAR(r.tally_energy, r.energy_change, 1e-10 * std::fabs(r.energy_change));
  EXPECT_LT(r.energy_change, 0.0);
  EXPECT_GT(r.removed, 5 * r.first_removed);
  EXPECT_NEAR(r.sampled_mass, static_cast<double>(r.count_before_sample) * gas_params().n_eff, 1e-9);
  EXPECT_EQ(r.sampled_outside, 0.0);
  for (const Particle& p : r.particles) {
    ASSERT_GE(p.x[0], 1.0);
    ASSERT_LT(p.x[0], 6.0);
  }
  // Broken variant: without the region's open faces nothing leaves, and the check fails.
  const Outcome broken = run(MPI_COMM_SELF, {0, 0, 0}, false, true, 1);
  EXPECT_GT(std::fabs(static_cast<double>(broken.first_removed) - expected), 4.0 * sigma);
}

TEST(ParticleRegion, ShiftBitwiseOnAnyRankCount) {
  const int rank = world_rank(), size = world_size();
  Outcome serial;
  if (rank == 0) serial = run(MPI_COMM_SELF, {0, 0, 0}, true);
  std::vector<std::array<int, 3>> splits{{0, 0, 0}};
  if (size > 1) splits.push_back({size, 1, 1});
  for (const auto& split : splits) {
    const Outcome dist = run(MPI_COMM_WORLD, split, true);
    if (rank != 0) continue;
    SCOPED_TRACE("split " + std::to_string(split[0]) + "x" + std::to_string(split[1]) + "x" + std::to_string(split[2]));
    expect_same(dist, serial);
    // The shift removed exactly the particles of the hydro cells x = 1 it left.
    EXPECT_GT(dist.shifted_out, 100);
    EXPECT_EQ(dist.shifted_out, dist.in_left_cell);
    for (const Particle& p : dist.particles) {
      ASSERT_GE(p.x[0], 2.0);
      ASSERT_LT(p.x[0], 7.0);
    }
  }
}

// idsmc needs a region of whole rank blocks (its ghost layout): every rank
// refuses the same misaligned region; an aligned one with an empty block runs.
TEST(ParticleRegion, GridFreeModelsNeedWholeBlocks) {
  const int size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank: every region is one block";
  const core::Decomposition dec(kHydro, core::Comm::world(), {true, true, false}, {size, 1, 1});
  DsmcParams p;
  p.diameter = 0.5;
  const ParticleDomain misaligned(dec, {1, 1, 1}, kRegion);
  IsotropicDsmc model(p, misaligned.local_cells());
  EXPECT_THROW(model.check_geometry(misaligned, {false, true, false}), Error);
  const int w = 8 / size;  // hydro cells per block along x
  const ParticleDomain aligned(dec, {1, 1, 1}, core::Box{{0, 0, 0}, {8 - w, 4, 2}});
  EXPECT_NO_THROW(model.check_geometry(aligned, {false, true, false}));
  EXPECT_EQ(aligned.empty(), dec.rank() == size - 1);
}

namespace {

// idsmc (n = 10, D = 0.5, χ = 1, N_ef = 1) in the region [0, 8 − 8/P) × all y
// × all z ([0, 4) for P = 1) of the grid split in P blocks along x, or on
// MPI_COMM_SELF with the same region; 8 steps; every particle on rank 0.
std::vector<Particle> run_idsmc(MPI_Comm comm, int P, int& empty) {
  const core::Comm c(comm);
  const core::Decomposition dec(kHydro, c, {true, true, false}, {c.size(), 1, 1});
  const int nx = P == 1 ? 4 : 8 - 8 / P;  // whole blocks of 8/P cells, the last one left out
  const ParticleDomain domain(dec, {1, 1, 1}, core::Box{{0, 0, 0}, {nx, 4, 2}});
  DsmcParams p;
  p.diameter = 0.5;
  const core::Rng rng(5);
  auto model = std::make_unique<IsotropicDsmc>(p, domain.local_cells());
  model->check_geometry(domain, {false, true, false});
  Dsmc dsmc(domain, grid_faces(), p, std::move(model), rng);
  const auto n = static_cast<std::uint64_t>(10.0 * domain.region_cells().volume());
  const auto r = static_cast<std::uint64_t>(dec.rank()), R = static_cast<std::uint64_t>(dec.size());
  GasInit g;
  g.num_particles = n;
  init_gas(dsmc.store(), domain.region_cells(), g, p.mass, rng, n * r / R, n * (r + 1) / R);
  dsmc.sort();
  std::uint64_t collisions = 0;
  for (int s = 0; s < 8; ++s) collisions += dsmc.step(0.1).collisions;
  EXPECT_GT(c.sum(static_cast<std::int64_t>(collisions)), 1000);
  empty = static_cast<int>(c.sum(std::int64_t{domain.empty() ? 1 : 0}));
  return gather(dsmc.store(), comm);
}

}  // namespace

// The pair search on a region of whole blocks (ghosts between the non-empty
// ranks, none to the empty one) gives the one-rank states bitwise.
TEST(ParticleRegion, GridFreeRegionBitwiseOnAnyRankCount) {
  const int size = world_size();
  int empty_self = 0, empty = 0;
  Outcome serial, dist;
  if (world_rank() == 0) serial.particles = run_idsmc(MPI_COMM_SELF, size, empty_self);
  dist.particles = run_idsmc(MPI_COMM_WORLD, size, empty);
  if (world_rank() != 0) return;
  expect_same(dist, serial);
  EXPECT_EQ(empty, size > 1 ? 1 : 0);
  std::printf("[region mpi] idsmc on %d rank(s): %zu particles, %d empty block(s), hash %016llx\n", size,
              dist.particles.size(), empty, static_cast<unsigned long long>(hash(dist.particles)));
}
