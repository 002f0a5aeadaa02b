// Random fields are independent of the decomposition: on 1 and 2 ranks, and
// for several process grids, every rank fills its block of a 16 x 8 x 4
// periodic grid with normals keyed by global cell id (Rng::fill_normal along
// x-rows, three draws per cell into three components), and the gathered global
// field must equal, bit for bit, a serial fill of the whole grid and the
// scalar Rng::normal of every cell.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"

using namespace fluctus;
using core::Comm;
using core::Decomposition;
using core::Grid;
using core::Rng;
using core::RngPurpose;

namespace {

constexpr std::uint32_t kSeed = 20240611u;
constexpr std::uint32_t kStep = 17;
constexpr std::uint32_t kStage = 2;
constexpr int kComponents = 3;

Grid test_grid() { return Grid({16, 8, 4}, {16.0, 8.0, 4.0}); }

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// FNV-1a over the bit patterns of the values, in order.
std::uint64_t hash(const std::vector<double>& v) {
  std::uint64_t h = 0xcbf29ce484222325u;
  for (double x : v) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    for (int b = 0; b < 8; ++b) {
      h ^= (bits >> (8 * b)) & 0xFFu;
      h *= 0x100000001b3u;
    }
  }
  return h;
}

// The whole grid filled on one rank, component-major then cell id:
// global[c * ncells + id] is draw c of cell id.
std::vector<double> serial_field(const Grid& grid) {
  const Rng rng(kSeed);
  const auto ncells = static_cast<std::size_t>(grid.num_cells());
  std::vector<double> global(kComponents * ncells);
  const int nx = grid.cells(0);
  for (int k = 0; k < grid.cells(2); ++k)
    for (int j = 0; j < grid.cells(1); ++j) {
      const auto id0 = static_cast<std::size_t>(grid.cell_id(0, j, k));
      rng.fill_normal(RngPurpose::kContinuumNoise, id0, static_cast<std::size_t>(nx), kComponents,
                      kStep, kStage, global.data() + id0, ncells);
    }
  return global;
}

// Each rank fills its own cells; the rows of one call span the three
// components (stride = the field's component stride). Returns the global
// field assembled on every rank.
std::vector<double> distributed_field(const Decomposition& dec, int& local_mismatches) {
  const Grid& grid = dec.grid();
  const Rng rng(kSeed);
  core::Field f = dec.make_field({"a", "b", "c"}, 1);
  const core::Box& box = dec.local_box();
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j) {
      const auto id0 =
          static_cast<std::uint64_t>(grid.cell_id(box.lo[0], box.lo[1] + j, box.lo[2] + k));
      rng.fill_normal(RngPurpose::kContinuumNoise, id0, static_cast<std::size_t>(box.n[0]),
                      kComponents, kStep, kStage, f.component(0) + f.index(0, j, k),
                      f.component_stride());
    }
  // Locally: every owned value is the scalar draw of its global cell, and no
  // ghost was written.
  local_mismatches = 0;
  for (int c = 0; c < kComponents; ++c)
    for (int k = -1; k <= box.n[2]; ++k)
      for (int j = -1; j <= box.n[1]; ++j)
        for (int i = -1; i <= box.n[0]; ++i) {
          const int gi = box.lo[0] + i, gj = box.lo[1] + j, gk = box.lo[2] + k;
          const bool owned = box.contains(gi, gj, gk);
          const double expect =
              owned ? rng.normal(RngPurpose::kContinuumNoise,
                                 static_cast<std::uint64_t>(grid.cell_id(gi, gj, gk)), kStep,
                                 kStage, static_cast<std::uint32_t>(c))
                    : 0.0;
          if (!same_bits(f(c, i, j, k), expect)) ++local_mismatches;
        }
  // Globally: each cell's values land at its global position; all other ranks
  // add exact zeros, so the sum is the value bit for bit (no draw is -0.0).
  const auto ncells = static_cast<std::size_t>(grid.num_cells());
  std::vector<double> global(kComponents * ncells, 0.0);
  for (int c = 0; c < kComponents; ++c)
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j)
        for (int i = 0; i < box.n[0]; ++i) {
          const auto id = static_cast<std::size_t>(
              grid.cell_id(box.lo[0] + i, box.lo[1] + j, box.lo[2] + k));
          global[static_cast<std::size_t>(c) * ncells + id] = f(c, i, j, k);
        }
  dec.comm().sum_in_place(global);
  return global;
}

// The process grids to try with this many ranks: the decomposition's own
// choice, and splits along x (cutting x-rows) and along z where they divide.
std::vector<std::array<int, 3>> process_grids(const Grid& grid, int nranks) {
  std::vector<std::array<int, 3>> out = {{0, 0, 0}};
  if (grid.cells(0) % nranks == 0) out.push_back({nranks, 1, 1});
  if (grid.cells(1) % nranks == 0) out.push_back({1, nranks, 1});
  if (grid.cells(2) % nranks == 0) out.push_back({1, 1, nranks});
  return out;
}

}  // namespace

TEST(RngMpi, NormalFieldIsIndependentOfTheDecomposition) {
  const Comm world = Comm::world();
  const Grid grid = test_grid();
  const std::vector<double> serial = serial_field(grid);
  const std::uint64_t serial_hash = hash(serial);

  // The serial fill itself matches the scalar draws.
  const Rng rng(kSeed);
  const auto ncells = static_cast<std::size_t>(grid.num_cells());
  for (int c = 0; c < kComponents; ++c)
    for (std::size_t id = 0; id < ncells; id += 7)
      ASSERT_TRUE(same_bits(serial[static_cast<std::size_t>(c) * ncells + id],
                            rng.normal(RngPurpose::kContinuumNoise, id, kStep, kStage,
                                       static_cast<std::uint32_t>(c))));

  for (const auto& ranks : process_grids(grid, world.size())) {
    const Decomposition dec(grid, world, {true, true, true}, ranks);
    SCOPED_TRACE("process grid " + std::to_string(dec.ranks()[0]) + " x " +
                 std::to_string(dec.ranks()[1]) + " x " + std::to_string(dec.ranks()[2]) +
                 ", rank " + std::to_string(world.rank()));
    int local_mismatches = -1;
    const std::vector<double> global = distributed_field(dec, local_mismatches);
    EXPECT_EQ(local_mismatches, 0);
    EXPECT_EQ(world.sum(static_cast<std::int64_t>(local_mismatches)), 0);

    std::size_t differ = 0;
    for (std::size_t n = 0; n < global.size(); ++n) differ += !same_bits(global[n], serial[n]);
    EXPECT_EQ(differ, 0u);
    EXPECT_EQ(hash(global), serial_hash);
    // Every rank holds the same global field: compare hashes across ranks.
    const auto h = static_cast<double>(hash(global) >> 11);  // exact in a double
    EXPECT_EQ(world.min(h), world.max(h));
  }
}

TEST(RngMpi, FieldIsNotTrivial) {
  // Guards the comparison above against a field of zeros or repeats: the
  // serial field has mean ~0 and variance ~1 (N = 3 x 512 values, s.e. 0.026
  // and 0.036)
  // and all values distinct.
  const std::vector<double> serial = serial_field(test_grid());
  double s1 = 0, s2 = 0;
  for (double x : serial) {
    s1 += x;
    s2 += x * x;
  }
  const double n = static_cast<double>(serial.size());
  EXPECT_NEAR(s1 / n, 0.0, 5 * std::sqrt(1 / n));
  EXPECT_NEAR(s2 / n, 1.0, 5 * std::sqrt(2 / n));
  std::vector<double> sorted = serial;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
}
