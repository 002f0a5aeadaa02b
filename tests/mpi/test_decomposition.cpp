// Decomposition and halo exchange on 1, 2 and 4 ranks: every ghost value,
// corners included, must equal the owner's value of the periodic image, for
// cell- and face-centred fields, periodic and walled directions.
#include <gtest/gtest.h>

#include <set>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"

using namespace fluctus;
using core::Centering;
using core::Comm;
using core::Decomposition;
using core::Grid;

namespace {

constexpr double kUnset = -12345.0;

double value(int c, int I, int J, int K) { return c * 1e7 + I + 100.0 * J + 10000.0 * K; }

int wrap(int i, int n) { return ((i % n) + n) % n; }

// Fills owned values with value(global index) and ghosts with kUnset.
void fill(core::Field& f) {
  const auto& L = f.layout();
  for (int c = 0; c < f.num_components(); ++c)
    for (int k = -L.ghost[2]; k < L.extent(2) - L.ghost[2]; ++k)
      for (int j = -L.ghost[1]; j < L.extent(1) - L.ghost[1]; ++j)
        for (int i = -L.ghost[0]; i < L.extent(0) - L.ghost[0]; ++i) {
          const bool owned = i >= 0 && j >= 0 && k >= 0 && i < L.owned_extent[0] && j < L.owned_extent[1] &&
                             k < L.owned_extent[2];
          f(c, i, j, k) = owned ? value(c, L.box.lo[0] + i, L.box.lo[1] + j, L.box.lo[2] + k) : kUnset;
        }
}

// Checks every local value after an exchange. Along a periodic direction the
// global index wraps modulo the number of distinct values (cells, or faces =
// cells); along a walled direction, ghosts beyond the domain stay unset.
int check(const core::Field& f, const Decomposition& dec) {
  const auto& L = f.layout();
  const auto ext = dec.global_extent(L.centering);
  int bad = 0;
  for (int c = 0; c < f.num_components(); ++c)
    for (int k = -L.ghost[2]; k < L.extent(2) - L.ghost[2]; ++k)
      for (int j = -L.ghost[1]; j < L.extent(1) - L.ghost[1]; ++j)
        for (int i = -L.ghost[0]; i < L.extent(0) - L.ghost[0]; ++i) {
          std::array<int, 3> g{L.box.lo[0] + i, L.box.lo[1] + j, L.box.lo[2] + k};
          bool outside = false;
          for (int d = 0; d < 3; ++d) {
            if (dec.periodic(d))
              g[d] = wrap(g[d], dec.grid().cells(d));
            else if (g[d] < 0 || g[d] >= ext[d])
              outside = true;
          }
          const double expect = outside ? kUnset : value(c, g[0], g[1], g[2]);
          if (f(c, i, j, k) != expect) {
            if (bad < 5)
              ADD_FAILURE() << "rank " << dec.rank() << " comp " << c << " local (" << i << "," << j << "," << k
                            << ") = " << f(c, i, j, k) << ", expected " << expect;
            ++bad;
          }
        }
  return bad;
}

void exchange_and_check(const Grid& grid, std::array<bool, 3> periodic, int ghost, Centering centering,
                        std::array<int, 3> ranks = {0, 0, 0}) {
  Decomposition dec(grid, Comm::world(), periodic, ranks);
  core::Field f = dec.make_field({"a", "b"}, ghost, centering);
  fill(f);
  dec.exchange_halos(f);
  EXPECT_EQ(check(f, dec), 0);
  // Twice gives the same (the exchange is idempotent).
  dec.exchange_halos(f);
  EXPECT_EQ(check(f, dec), 0);
}

}  // namespace

TEST(Decomposition, BoxesTileTheGrid) {
  const Grid grid({16, 8, 4}, {16.0, 8.0, 4.0});
  Decomposition dec(grid, Comm::world(), {true, true, true});
  const int n = dec.size();
  EXPECT_EQ(dec.ranks()[0] * dec.ranks()[1] * dec.ranks()[2], n);
  std::set<std::int64_t> seen;
  std::int64_t total = 0;
  for (int r = 0; r < n; ++r) {
    const core::Box b = dec.box_of(r);
    total += b.count();
    for (int k = b.lo[2]; k < b.lo[2] + b.n[2]; ++k)
      for (int j = b.lo[1]; j < b.lo[1] + b.n[1]; ++j)
        for (int i = b.lo[0]; i < b.lo[0] + b.n[0]; ++i) seen.insert(grid.cell_id(i, j, k));
  }
  EXPECT_EQ(total, grid.num_cells());
  EXPECT_EQ(static_cast<std::int64_t>(seen.size()), grid.num_cells());
  EXPECT_EQ(dec.box_of(dec.rank()), dec.local_box());
}

TEST(Decomposition, SplitsTheLongestDirectionsFirst) {
  const Grid grid({64, 8, 1}, {1, 1, 1});
  const auto p = Decomposition::choose_ranks(grid, 4, {0, 0, 0});
  EXPECT_EQ(p, (std::array<int, 3>{4, 1, 1}));
  const auto q = Decomposition::choose_ranks(Grid({16, 16, 16}, {1, 1, 1}), 4, {0, 0, 0});
  EXPECT_EQ(q[0] * q[1] * q[2], 4);
  EXPECT_EQ(q[0], 1);  // x rows stay whole when the split costs the same
}

TEST(Decomposition, ClearErrorsWhenTheGridCannotBeSplit) {
  try {
    (void)Decomposition::choose_ranks(Grid({30, 1, 1}, {1, 1, 1}), 4, {0, 0, 0});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
    EXPECT_EQ(std::string(e.what()),
              "Decomposition: cannot split 30 x 1 x 1 cells into 4 equal blocks: every split direction's cell "
              "count must be divisible by its rank count (choose a rank count that divides the cell counts, or "
              "set grid.ranks)");
  }
  EXPECT_THROW((void)Decomposition::choose_ranks(Grid({8, 8, 1}, {1, 1, 1}), 2, {1, 1, 2}), Error);
  EXPECT_THROW((void)Decomposition::choose_ranks(Grid({8, 8, 8}, {1, 1, 1}), 4, {3, 0, 0}), Error);
  EXPECT_THROW((void)Decomposition::choose_ranks(Grid({8, 8, 8}, {1, 1, 1}), 4, {2, 1, 1}), Error);
  EXPECT_THROW((void)Decomposition::choose_ranks(Grid({8, 8, 8}, {1, 1, 1}), 4, {-1, 0, 0}), Error);
  // A ghost layer wider than a rank's block cannot be filled by one neighbour.
  if (Comm::world().size() == 4) {
    Decomposition dec(Grid({4, 4, 4}, {1, 1, 1}), Comm::world(), {true, true, true}, {4, 1, 1});
    EXPECT_THROW((void)dec.layout(2), Error);
  }
}

TEST(HaloExchange, CellFieldPeriodic3D) {
  exchange_and_check(Grid({16, 8, 4}, {1, 1, 1}), {true, true, true}, 2, Centering::cell());
}

TEST(HaloExchange, CellFieldWalledX) {
  exchange_and_check(Grid({16, 8, 4}, {1, 1, 1}), {false, true, true}, 1, Centering::cell());
}

TEST(HaloExchange, CellFieldAllWalls) {
  exchange_and_check(Grid({8, 8, 8}, {1, 1, 1}), {false, false, false}, 2, Centering::cell());
}

TEST(HaloExchange, FaceFieldsPeriodicAndWalled) {
  const Grid grid({16, 8, 4}, {1, 1, 1});
  for (int d = 0; d < 3; ++d) {
    exchange_and_check(grid, {true, true, true}, 1, Centering::face(d));
    exchange_and_check(grid, {false, true, false}, 1, Centering::face(d));
  }
}

TEST(HaloExchange, EdgeField) {
  Centering edge;
  edge.stagger = {1, 1, 0};
  exchange_and_check(Grid({8, 8, 4}, {1, 1, 1}), {true, false, true}, 1, edge);
}

TEST(HaloExchange, FlatGridHasNoGhostsInInactiveDirections) {
  const Grid grid({16, 8, 1}, {1, 1, 1});
  Decomposition dec(grid, Comm::world(), {true, true, true});
  const auto L = dec.layout(2);
  EXPECT_EQ(L.ghost[2], 0);
  EXPECT_EQ(L.extent(2), 1);
  exchange_and_check(grid, {true, true, true}, 2, Centering::cell());
  exchange_and_check(Grid({32, 1, 1}, {1, 1, 1}), {true, true, true}, 3, Centering::cell());
}

TEST(HaloExchange, ExplicitProcessGrid) {
  const int n = Comm::world().size();
  if (n != 4) GTEST_SKIP() << "needs 4 ranks";
  exchange_and_check(Grid({8, 8, 8}, {1, 1, 1}), {true, true, true}, 1, Centering::cell(), {1, 2, 2});
  exchange_and_check(Grid({8, 8, 8}, {1, 1, 1}), {true, false, true}, 1, Centering::face(1), {2, 2, 1});
}
