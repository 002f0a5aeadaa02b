// The DSMC engine gives bitwise identical particle states on any rank count:
// a run on the world communicator (1, 2 or 4 ranks, split along x, y, z or as
// the decomposition chooses) is gathered to rank 0, sorted by particle id and
// compared value by value (and by a hash) with the one-process engine
// (the original Dsmc(grid, ...) constructor) run on MPI_COMM_SELF. This holds
// because particle ids are assigned independently of the rank count
// (init_gas over id slices, then migration), streaming uses the global box,
// a cell's collisions happen on its owner with random numbers keyed by
// (seed, step, GLOBAL cell id) and pairs are picked from the cell's particles
// in id order. Boxes: fully periodic, and diffuse walls (different
// temperatures, a moving wall) along y with periodic x and z.
//
// Broken variant, to show the comparison can fail: the serial run with one
// step fewer differs in (almost) every particle (checked below).
//
// The same through a deck: a [particles] run (profiles, walls) on the world
// equals the run on MPI_COMM_SELF, particle for particle; a checkpoint written
// on all ranks restarts on one rank and continues bitwise.
//
// Migration unit tests: particles placed in other ranks' blocks (also far
// away, across periodic wraps) end up on their owners, counts conserved, with
// the local cells recorded for the sort.
#include <gtest/gtest.h>

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/migration.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/sim/particles.hpp"
#include "fluctus/sim/simulation.hpp"
#include "particle_gather.hpp"

using namespace fluctus;
using namespace fluctus::particles;

namespace {

constexpr double kLambda = 2.0, kPerCell = 10.0;
constexpr int kSteps = 40;

using test::gather;
using test::hash;
using test::Particle;

DsmcParams gas_params() {
  DsmcParams p;
  p.n_eff = 1.0 / (std::sqrt(2.0) * std::numbers::pi * kLambda) / kPerCell;
  return p;
}

const core::Grid kHydro({8, 8, 4}, {8.0, 8.0, 4.0});

GasInit gas(std::uint64_t n) {
  GasInit g;
  g.num_particles = n;
  g.first_id = 17;
  g.axis = 1;
  g.concentration_lo = 0.2;
  g.concentration_hi = 0.7;
  return g;
}

/// The engine on the decomposition of `comm` (ranks per direction `split`),
/// initialised from id slices and run kSteps; every particle on rank 0.
/// With `tally_mass`, a FaceTally counts planes x = 3 and y = 5 and the mass
/// through them (summed over the ranks) is returned there.
std::vector<Particle> run_distributed(MPI_Comm comm, std::array<int, 3> split, const DomainBoundaries& bc,
                                      int steps, std::uint64_t* sent = nullptr, double* tally_mass = nullptr) {
  const std::array<bool, 3> periodic{bc.face[0][0].kind == BoundaryKind::kPeriodic,
                                     bc.face[1][0].kind == BoundaryKind::kPeriodic,
                                     bc.face[2][0].kind == BoundaryKind::kPeriodic};
  const core::Decomposition dec(kHydro, core::Comm(comm), periodic, split);
  const ParticleDomain domain(dec);
  const DsmcParams p = gas_params();
  const core::Rng rng(31);
  Dsmc dsmc(domain, bc, p, std::make_unique<NtcHardSphere>(p, domain.local_cells()), rng);
  FaceTally tally(kHydro, p.mass);
  tally.select(core::FaceSet::plane(tally.grid(), 0, 3));
  tally.select(core::FaceSet::plane(tally.grid(), 1, 5));
  if (tally_mass) dsmc.set_face_tally(&tally);
  const auto n = static_cast<std::uint64_t>(kPerCell * static_cast<double>(kHydro.num_cells()));
  const auto r = static_cast<std::uint64_t>(dec.rank()), P = static_cast<std::uint64_t>(dec.size());
  init_gas(dsmc.store(), domain.global_cells(), gas(n), p.mass, rng, n * r / P, n * (r + 1) / P);
  dsmc.sort();
  for (int s = 0; s < steps; ++s) dsmc.step(0.5);
  if (sent) *sent = dsmc.migration_totals().sent;
  if (tally_mass) *tally_mass = core::Comm(comm).sum(tally.sum(core::FaceSet::plane(tally.grid(), 0, 3)).mass + tally.sum(core::FaceSet::plane(tally.grid(), 1, 5)).mass);
  return gather(dsmc.store(), comm);
}

/// The one-process engine (the original constructor) on the same gas.
std::vector<Particle> run_serial(const DomainBoundaries& bc, int steps, double* tally_mass = nullptr) {
  const DsmcParams p = gas_params();
  const core::Rng rng(31);
  Dsmc dsmc(kHydro, bc, p, std::make_unique<NtcHardSphere>(p, kHydro), rng);
  FaceTally tally(kHydro, p.mass);
  tally.select(core::FaceSet::plane(tally.grid(), 0, 3));
  tally.select(core::FaceSet::plane(tally.grid(), 1, 5));
  if (tally_mass) dsmc.set_face_tally(&tally);
  const auto n = static_cast<std::uint64_t>(kPerCell * static_cast<double>(kHydro.num_cells()));
  init_gas(dsmc.store(), kHydro, gas(n), p.mass, rng, 0, n);
  dsmc.sort();
  for (int s = 0; s < steps; ++s) dsmc.step(0.5);
  if (tally_mass) *tally_mass = tally.sum(core::FaceSet::plane(tally.grid(), 0, 3)).mass + tally.sum(core::FaceSet::plane(tally.grid(), 1, 5)).mass;
  return gather(dsmc.store(), MPI_COMM_SELF);
}

DomainBoundaries walls_in_y() {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[1][0] = FaceBoundary::diffuse(1.3);
  bc.face[1][1] = FaceBoundary::diffuse(0.8, {0.4, 0.0, -0.2});
  return bc;
}

/// With `tally`, also the mass through two tallied planes (whole particles of
/// mass 1, so the sum is exact in any order) equals the serial run's.
void expect_identical(const DomainBoundaries& bc, const char* what, bool tally = false) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  std::vector<Particle> serial;
  double serial_mass = 0.0;
  if (rank == 0) serial = run_serial(bc, kSteps, tally ? &serial_mass : nullptr);
  std::vector<std::array<int, 3>> splits{{0, 0, 0}};
  if (size > 1) splits.insert(splits.end(), {{size, 1, 1}, {1, size, 1}, {1, 1, size}});
  for (const auto& split : splits) {
    std::uint64_t sent = 0;
    double dist_mass = 0.0;
    const auto dist = run_distributed(MPI_COMM_WORLD, split, bc, kSteps, &sent, tally ? &dist_mass : nullptr);
    const auto total_sent = static_cast<std::uint64_t>(core::Comm::world().sum(static_cast<std::int64_t>(sent)));
    if (rank != 0) continue;
    SCOPED_TRACE(std::string(what) + ", split " + std::to_string(split[0]) + "x" + std::to_string(split[1]) + "x" +
                 std::to_string(split[2]));
    if (size > 1) {
      EXPECT_GT(total_sent, 1000u);  // particles really crossed rank boundaries
    }
    ASSERT_EQ(dist.size(), serial.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < dist.size(); ++i) {
      const Particle& a = dist[i];
      const Particle& b = serial[i];
      bool same = a.id == b.id && a.species == b.species;
      for (int d = 0; d < 3; ++d) same = same && a.x[d] == b.x[d] && a.v[d] == b.v[d];
      differ += same ? 0 : 1;
    }
    EXPECT_EQ(differ, 0u);
    EXPECT_EQ(hash(dist), hash(serial));
    if (tally) {
      EXPECT_NE(serial_mass, 0.0);
      EXPECT_EQ(dist_mass, serial_mass) << "tallied mass";
    }
    std::printf("[dsmc mpi] %s on %d rank(s), split %dx%dx%d: %zu particles, %llu migrations, hash %016llx "
                "(serial %016llx)\n",
                what, size, split[0], split[1], split[2], dist.size(), static_cast<unsigned long long>(total_sent),
                static_cast<unsigned long long>(hash(dist)), static_cast<unsigned long long>(hash(serial)));
  }
}

}  // namespace

TEST(DsmcMpi, PeriodicBoxBitwiseOnAnyRankCount) {
  expect_identical(DomainBoundaries::all(FaceBoundary::periodic()), "periodic");
}

TEST(DsmcMpi, DiffuseWallsBitwiseOnAnyRankCount) { expect_identical(walls_in_y(), "diffuse walls in y"); }

// Open faces in x: the particles that reach them are removed by the stream
// (the last particle moving into the slot) on the ranks that also list leavers.
TEST(DsmcMpi, OpenFacesBitwiseOnAnyRankCount) {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[0][0] = FaceBoundary::open();
  bc.face[0][1] = FaceBoundary::open();
  expect_identical(bc, "open faces in x");
}

// The streaming pass with a face tally (the per-particle path) on one rank of
// several records the same local cells and leavers as without.
TEST(DsmcMpi, OpenFacesWithTallyBitwiseOnAnyRankCount) {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[0][0] = FaceBoundary::open();
  bc.face[0][1] = FaceBoundary::open();
  expect_identical(bc, "open faces in x, tallied", true);
}

TEST(DsmcMpi, ComparisonCanFail) {
  // One step fewer: the states differ (the check above is not vacuous).
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) return;
  const auto a = run_serial(walls_in_y(), kSteps), b = run_serial(walls_in_y(), kSteps - 1);
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) differ += a[i].x[0] != b[i].x[0] ? 1 : 0;
  EXPECT_GT(differ, a.size() * 9 / 10);
  EXPECT_NE(hash(a), hash(b));
}

TEST(Migration, ParticlesReachTheirOwnersCountsConserved) {
  const core::Comm world = core::Comm::world();
  const core::Decomposition dec(kHydro, world, {true, true, true});
  const ParticleDomain domain(dec, {2, 1, 1});  // particle cells refine x by 2
  ASSERT_EQ(domain.global_cells().cells(0), 16);
  ParticleStore store(static_cast<std::size_t>(domain.local_cells().num_cells()));
  // Every rank places 200 particles anywhere in the box (most on other ranks).
  const core::Rng rng(5);
  const int rank = world.rank();
  for (int p = 0; p < 200; ++p) {
    const auto id = static_cast<std::uint64_t>(rank * 1000 + p);
    std::array<double, 3> x{};
    for (int d = 0; d < 3; ++d)
      x[static_cast<std::size_t>(d)] = kHydro.length(d) * rng.uniform(core::RngPurpose::kTest, id, 0, 0, static_cast<std::uint32_t>(d));
    store.add(x, {double(p), 0.0, 0.0}, id, static_cast<std::uint8_t>(p % 3));
  }
  Migrator m(domain);
  const std::size_t before = store.size();
  const MigrationStats s = m.migrate(store);
  EXPECT_EQ(world.sum(static_cast<std::int64_t>(s.sent)), world.sum(static_cast<std::int64_t>(s.received)));
  if (world.size() > 1) {
    EXPECT_GT(world.sum(static_cast<std::int64_t>(s.sent)), 0);
  }
  ASSERT_TRUE(store.cells_recorded());
  const CellIndexer global(domain.global_cells());
  const core::Box& box = domain.local_box();
  // (Through a const view: taking positions for writing would forget the recorded cells.)
  const ParticleStore& view = store;
  std::size_t marked = 0;
  for (std::size_t i = 0; i < store.size(); ++i) {
    const std::int64_t g[3] = {global.index(view.x(0)[i], 0), global.index(view.x(1)[i], 1),
                               global.index(view.x(2)[i], 2)};
    const bool mine = box.contains(int(g[0]), int(g[1]), int(g[2]));
    if (!mine) {
      EXPECT_EQ(store.cell_buffer()[i], store.drop_cell()) << "id " << view.id()[i];
      ++marked;
      continue;
    }
    const std::uint32_t local = static_cast<std::uint32_t>(((g[2] - box.lo[2]) * box.n[1] + (g[1] - box.lo[1])) * box.n[0] +
                                                            (g[0] - box.lo[0]));
    EXPECT_EQ(store.cell_buffer()[i], local);
  }
  // Arrivals took some leavers' slots, the others are appended; the leavers
  // left over wait, marked, for the sort to drop them.
  EXPECT_LE(marked, s.sent);
  EXPECT_EQ(store.size(), before + s.received - (s.sent - marked));
  // The sort drops the leavers and gives every cell its particles; every
  // record travelled whole, and a second migration moves nothing.
  store.sort_by_cell(CellIndexer(domain.local_cells()));
  EXPECT_EQ(store.size(), before + s.received - s.sent);
  EXPECT_EQ(world.sum(static_cast<std::int64_t>(store.size())), 200 * world.size());
  for (std::size_t i = 0; i < store.size(); ++i) {
    const std::int64_t g[3] = {global.index(store.x(0)[i], 0), global.index(store.x(1)[i], 1),
                               global.index(store.x(2)[i], 2)};
    EXPECT_TRUE(box.contains(int(g[0]), int(g[1]), int(g[2]))) << "id " << store.id()[i];
    EXPECT_EQ(store.v(0)[i], double(store.id()[i] % 1000));
    EXPECT_EQ(store.species()[i], (store.id()[i] % 1000) % 3);
  }
  const MigrationStats again = m.migrate(store);
  EXPECT_EQ(world.sum(static_cast<std::int64_t>(again.sent)), 0);
}

TEST(Migration, LocalCellSizeIsTheGlobalOne) {
  // 3 hydro cells of 1/3 per rank: dx * n rounded must still divide back to dx.
  const core::Comm world = core::Comm::world();
  const int size = world.size();
  const core::Grid g({3 * size, 2, 1}, {1.0, 0.7, 0.3}, {-0.1, 0.2, 0.0});
  const core::Decomposition dec(g, world, {true, true, true}, {size, 1, 1});
  const ParticleDomain domain(dec, {3, 3, 5});
  for (int d = 0; d < 3; ++d) EXPECT_EQ(domain.local_cells().dx(d), domain.global_cells().dx(d));
  EXPECT_EQ(domain.local_cells().cell_volume(), domain.global_cells().cell_volume());
  EXPECT_EQ(domain.global_cells().cells(2), 1);  // inactive directions are not refined
  EXPECT_EQ(domain.global_cell_id(0),
            static_cast<std::uint64_t>(domain.global_cells().cell_id(domain.local_box().lo[0], 0, 0)));
}

TEST(DsmcMpi, DeckRunBitwiseOnAnyRankCount) {
  const std::string deck =
      "[run]\nsteps = 20\ndt = 0.4\nseed = 11\n[grid]\ncells = [8, 8, 4]\nlength = [8.0, 8.0, 4.0]\n"
      "periodic = [true, false, true]\n[log]\nlevel = \"quiet\"\n"
      "[particles]\ndensity = 0.1125395395196383\nboundary_y_lo = \"diffuse\"\nboundary_y_hi = \"diffuse\"\n"
      "wall_temperature_y_hi = 1.4\nwall_velocity_y_lo = [0.5, 0.0, 0.0]\nprofile_axis = \"y\"\n"
      "concentration_profile = \"linear\"\nconcentration_hi = 1.0\ndensity_profile = \"linear\"\n"
      "density_hi = 0.2\n";
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::string dir = std::string(FLUCTUS_BINARY_DIR) + "/test_scratch/dsmc_mpi_np" + std::to_string(size);
  const std::string with_dir = deck + "[output]\ndir = \"" + dir + "\"\n";
  std::string checkpoint;
  const auto run = [&](MPI_Comm comm, bool save) {
    sim::Simulation s(core::Config::from_string(with_dir, "mpi.toml"), core::Comm(comm));
    for (int k = 0; k < 20; ++k) {
      s.step();
      if (save && k == 9) {
        s.write_checkpoint();
        checkpoint = s.files_written().back();
      }
    }
    const auto* p = dynamic_cast<const sim::Particles*>(s.component("particles"));
    return gather(p->dsmc().store(), comm);
  };
  std::vector<Particle> serial;
  if (rank == 0) serial = run(MPI_COMM_SELF, false);
  const auto dist = run(MPI_COMM_WORLD, true);
  if (rank != 0) return;
  {
    // Restart the world's step-10 checkpoint on one rank.
    sim::Simulation s(core::Config::from_string(with_dir, "mpi.toml"), core::Comm(MPI_COMM_SELF));
    s.restart(checkpoint);
    ASSERT_EQ(s.step_count(), 10);
    for (int k = 10; k < 20; ++k) s.step();
    const auto* p = dynamic_cast<const sim::Particles*>(s.component("particles"));
    const auto restarted = gather(p->dsmc().store(), MPI_COMM_SELF);
    EXPECT_EQ(hash(restarted), hash(serial)) << "restart on 1 rank of a checkpoint from " << size;
  }
  ASSERT_EQ(dist.size(), serial.size());
  EXPECT_EQ(hash(dist), hash(serial));
  std::size_t differ = 0;
  for (std::size_t i = 0; i < dist.size(); ++i)
    differ += std::memcmp(&dist[i], &serial[i], sizeof(Particle)) == 0 ? 0 : 1;
  EXPECT_EQ(differ, 0u);
  std::printf("[dsmc mpi] deck run: %zu particles, hash %016llx\n", dist.size(),
              static_cast<unsigned long long>(hash(dist)));
}
