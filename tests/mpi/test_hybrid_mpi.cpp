// The fluctuating hybrid (a 4 x 4 DSMC patch, K = 2, in a periodic 12 x 8 x 1
// continuum) is bitwise the same on 1, 2 and 4 ranks: every particle (by id)
// and every continuum value after 30 steps, with the patch straddling the rank
// boundaries along x (splits 2x1, 4x1), y (1x2) or both (2x2). A restart from
// a checkpoint written after 15 steps continues bitwise. A run one step short
// differs (the comparison can fail).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include "fluctus/io/h5_file.hpp"
#include "mpi/particle_gather.hpp"
#include "support/hybrid_case.hpp"
#include "support/temp_dir.hpp"

namespace fluctus {
namespace {

std::string deck(const std::array<int, 3>& split) {
  return "[run]\nsteps = 1\ndt = 0.05\nseed = 5\n"
         "[grid]\ncells = [12, 8, 1]\nlength = [12.0, 8.0, 1.0]\nranks = [" +
         std::to_string(split[0]) + ", " + std::to_string(split[1]) + ", " + std::to_string(split[2]) +
         "]\n"
         "[continuum]\ndensity = 0.2250790790392765\ntemperature = 1.0\n"
         "[particles]\ndensity = 0.2250790790392765\nparticles_per_cell = 40\n"
         "[hybrid]\npatch_lo = [4, 2, 0]\npatch_n = [4, 4, 1]\nsubsteps = 2\n";
}

struct Cell {
  std::int64_t id;
  std::array<double, 5> u;
};

// Every continuum cell value, on rank 0 of `comm`, in cell-id order.
std::vector<Cell> gather_state(const test::HybridCase& c, MPI_Comm comm) {
  const core::Field& U = c.hybrid->state();
  const core::Box& b = c.dec->local_box();
  std::vector<Cell> mine;
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i) {
        Cell cell{c.dec->grid().cell_id(i + b.lo[0], j + b.lo[1], k + b.lo[2]), {}};
        for (int q = 0; q < 5; ++q) cell.u[static_cast<std::size_t>(q)] = U(q, i, j, k);
        mine.push_back(cell);
      }
  return test::gather_sorted(mine, comm);
}

struct HybridRun {
  std::vector<test::Particle> particles;
  std::vector<Cell> cells;
};

HybridRun run(MPI_Comm comm, const std::array<int, 3>& split, int steps) {
  test::HybridCase c(deck(split), {}, core::Comm(comm));
  c.run(0, steps);
  return {test::gather(c.hybrid->particles().dsmc().store(), comm), gather_state(c, comm)};
}

std::size_t differences(const HybridRun& a, const HybridRun& b) {
  if (a.particles.size() != b.particles.size() || a.cells.size() != b.cells.size()) return ~std::size_t{0};
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    const test::Particle &p = a.particles[i], &q = b.particles[i];
    bool same = p.id == q.id && p.species == q.species;
    for (int d = 0; d < 3; ++d) same = same && p.x[d] == q.x[d] && p.v[d] == q.v[d];
    n += same ? 0 : 1;
  }
  for (std::size_t i = 0; i < a.cells.size(); ++i) n += a.cells[i].id == b.cells[i].id && a.cells[i].u == b.cells[i].u ? 0 : 1;
  return n;
}

constexpr int kSteps = 30;

TEST(HybridMpi, BitwiseOnAnyRankCountWithThePatchStraddlingRanks) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  HybridRun serial;
  if (rank == 0) serial = run(MPI_COMM_SELF, {1, 1, 1}, kSteps);
  std::vector<std::array<int, 3>> splits{{size, 1, 1}};
  if (size == 2) splits.push_back({1, 2, 1});
  if (size == 4) splits.push_back({2, 2, 1});
  for (const auto& split : splits) {
    const HybridRun dist = run(MPI_COMM_WORLD, split, kSteps);
    if (rank != 0) continue;
    SCOPED_TRACE("split " + std::to_string(split[0]) + "x" + std::to_string(split[1]));
    ASSERT_GT(serial.particles.size(), 500u);
    EXPECT_EQ(differences(dist, serial), 0u);
  }
}

TEST(HybridMpi, RestartIsBitwise) {
  const int size = core::Comm::world().size();
  const std::array<int, 3> split{size, 1, 1};
  const HybridRun straight = run(MPI_COMM_WORLD, split, kSteps);
  test::TempDir dir("hybrid_restart");
  const std::string path = dir.file("checkpoint.h5");
  {
    test::HybridCase a(deck(split));
    a.run(0, kSteps / 2);
    io::H5File f = io::H5File::create(path, core::Comm::world());
    a.hybrid->save(f, "/hybrid");
    f.commit();
  }
  test::HybridCase b(deck(split));
  {
    const io::H5File f = io::H5File::open(path, core::Comm::world());
    b.hybrid->restore(f, "/hybrid");
  }
  b.run(kSteps / 2, kSteps);
  const HybridRun restarted{test::gather(b.hybrid->particles().dsmc().store(), MPI_COMM_WORLD),
                      gather_state(b, MPI_COMM_WORLD)};
  if (core::Comm::world().rank() == 0) {
    EXPECT_EQ(differences(restarted, straight), 0u);
    const HybridRun short_run = run(MPI_COMM_SELF, {1, 1, 1}, kSteps - 1);
    EXPECT_GT(differences(short_run, straight), 100u);  // the comparison can fail
  }
}

}  // namespace
}  // namespace fluctus
