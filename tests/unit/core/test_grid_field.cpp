// Grid geometry and Field storage (layout, indexing, alignment, owned copies).
#include <gtest/gtest.h>

#include <cstdint>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/grid.hpp"

using namespace fluctus;

TEST(Grid, GeometryAndInactiveDirections) {
  const core::Grid g({32, 16, 1}, {8.0, 4.0, 2.0}, {-4.0, 0.0, 0.0});
  EXPECT_EQ(g.dimension(), 2);
  EXPECT_TRUE(g.active(0));
  EXPECT_FALSE(g.active(2));
  EXPECT_DOUBLE_EQ(g.dx(0), 0.25);
  EXPECT_DOUBLE_EQ(g.dx(2), 2.0);
  EXPECT_DOUBLE_EQ(g.cell_volume(), 0.25 * 0.25 * 2.0);
  EXPECT_DOUBLE_EQ(g.cell_center(0, 0), -3.875);
  EXPECT_EQ(g.num_cells(), 512);
  EXPECT_EQ(g.cell_id(1, 2, 0), 2 * 32 + 1);
  EXPECT_THROW(core::Grid({0, 1, 1}, {1, 1, 1}), Error);
  EXPECT_THROW(core::Grid({4, 1, 1}, {1, -1, 1}), Error);
}

TEST(Field, LayoutIndexingAndAlignment) {
  core::FieldLayout L;
  L.box = {{4, 0, 0}, {6, 5, 1}};
  L.ghost = {2, 2, 0};
  L.owned_extent = {6, 5, 1};
  core::Field f(L, {"rho", "jx", "E"});
  EXPECT_EQ(f.num_components(), 3);
  EXPECT_EQ(f.component_index("jx"), 1);
  EXPECT_THROW((void)f.component_index("jy"), Error);
  EXPECT_EQ(f.stride(0), 1);
  EXPECT_EQ(f.stride(1), 10);
  EXPECT_EQ(f.index(0, 0, 0), 2 * 10 + 2);
  EXPECT_EQ(f.index(-2, -2, 0), 0);
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(f.component(c)) % 64, 0u) << "component " << c;
  f(1, 3, 2, 0) = 7.5;
  EXPECT_EQ(f.at_global(1, 7, 2, 0), 7.5);
  EXPECT_EQ(f.origin(1)[3 + 2 * f.stride(1)], 7.5);
  // Components do not overlap.
  f.fill(0.0);
  f(0, 5, 4, 0) = 1.0;
  f(2, -2, -2, 0) = 2.0;
  EXPECT_EQ(f(1, 5, 4, 0), 0.0);
  EXPECT_EQ(f(0, -2, -2, 0), 0.0);
}

TEST(Field, OwnedCopyRoundTripAndDeepCopy) {
  core::FieldLayout L;
  L.box = {{0, 0, 0}, {3, 2, 2}};
  L.ghost = {1, 1, 1};
  L.centering = core::Centering::face(0);
  L.owned_extent = {4, 2, 2};  // the top x-face of a walled direction is owned
  core::Field f(L, {"u"});
  std::vector<double> in(16);
  for (std::size_t m = 0; m < in.size(); ++m) in[m] = double(m) + 0.5;
  f.set_owned(0, in);
  EXPECT_EQ(f(0, 3, 0, 0), 3.5);
  EXPECT_EQ(f(0, 0, 1, 0), 4.5);
  core::Field g = f;  // deep copy
  f(0, 0, 0, 0) = -1.0;
  std::vector<double> out;
  EXPECT_EQ(g.copy_owned(0, out), 16u);
  EXPECT_EQ(out, in);
  EXPECT_THROW(f.set_owned(0, std::vector<double>(3)), Error);
}
