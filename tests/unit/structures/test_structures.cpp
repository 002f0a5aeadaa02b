// Single collisions of a particle with a bead and with a piston: the contact
// time puts the particle on the surface, and the elastic collision exchanges
// momentum and energy exactly (to round-off) with the formulas of
// docs/theory.md "Suspended structures"; the cut-cell volume quadrature; the
// deck-free validation errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "fluctus/core/error.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/structures/bead.hpp"
#include "fluctus/structures/piston.hpp"
#include "fluctus/structures/structure_set.hpp"

using namespace fluctus;
using namespace fluctus::structures;

TEST(Bead, ContactTimeOfHeadOnMissAndReceding) {
  EXPECT_DOUBLE_EQ(sphere_contact_time({3, 0, 0}, {-1, 0, 0}, 1.0), 2.0);
  // Grazing at impact parameter b < a: |r + u t| = a at t = 3 − sqrt(a² − b²).
  EXPECT_NEAR(sphere_contact_time({3, 0.6, 0}, {-1, 0, 0}, 1.0), 3.0 - 0.8, 1e-15);
  EXPECT_TRUE(std::isinf(sphere_contact_time({3, 1.2, 0}, {-1, 0, 0}, 1.0)));  // misses
  EXPECT_TRUE(std::isinf(sphere_contact_time({3, 0, 0}, {1, 0, 0}, 1.0)));     // recedes
  EXPECT_EQ(sphere_contact_time({0.999, 0, 0}, {-1, 0, 0}, 1.0), 0.0);        // inside, approaching: now
}

TEST(Bead, CollisionConservesMomentumAndEnergyExactly) {
  const core::Rng rng(5);
  const double m = 1.0;
  double worst_p = 0, worst_e = 0;
  for (std::uint32_t k = 0; k < 1000; ++k) {
    Bead b;
    b.radius = 1.3;
    b.mass = 7.5;
    for (std::uint32_t d = 0; d < 3; ++d) b.velocity[d] = 0.3 * rng.normal(core::RngPurpose::kTest, k, 0, 0, d);
    double v[3];
    std::array<double, 3> r{}, u{};
    for (std::uint32_t d = 0; d < 3; ++d) {
      v[d] = rng.normal(core::RngPurpose::kTest, k, 0, 1, d);
      r[d] = 3.0 * rng.normal(core::RngPurpose::kTest, k, 0, 2, d);
      u[d] = v[d] - b.velocity[d];
    }
    if (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] <= b.radius * b.radius) continue;  // starts inside
    const double t = sphere_contact_time(r, u, b.radius);
    if (std::isinf(t)) continue;
    for (std::size_t d = 0; d < 3; ++d) r[d] += u[d] * t;
    const double rr = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    EXPECT_NEAR(rr, b.radius, 1e-12);
    double p0[3], e0 = 0, un0 = 0;
    for (std::size_t d = 0; d < 3; ++d) {
      p0[d] = m * v[d] + b.mass * b.velocity[d];
      e0 += 0.5 * m * v[d] * v[d] + 0.5 * b.mass * b.velocity[d] * b.velocity[d];
      un0 += (v[d] - b.velocity[d]) * r[d] / rr;
    }
    ASSERT_LT(un0, 0.0);
    const std::array<double, 3> v_before{v[0], v[1], v[2]}, V_before = b.velocity;
    const double J = collide(b, r, v, m);
    EXPECT_NEAR(J, -2.0 * m * b.mass * un0 / (m + b.mass), 1e-13);
    double e1 = 0, un1 = 0;
    for (std::size_t d = 0; d < 3; ++d) {
      worst_p = std::fmax(worst_p, std::fabs(m * v[d] + b.mass * b.velocity[d] - p0[d]));
      e1 += 0.5 * m * v[d] * v[d] + 0.5 * b.mass * b.velocity[d] * b.velocity[d];
      un1 += (v[d] - b.velocity[d]) * r[d] / rr;
      // The bead's impulse is what the particle lost.
      EXPECT_NEAR(b.impulse[d], -m * (v[d] - v_before[d]), 1e-14);
      EXPECT_NEAR(b.impulse[d], b.mass * (b.velocity[d] - V_before[d]), 1e-14);
    }
    worst_e = std::fmax(worst_e, std::fabs(e1 - e0) / e0);
    EXPECT_NEAR(un1, -un0, 1e-13);  // the normal relative velocity reverses
  }
  EXPECT_LT(worst_p, 1e-14);
  EXPECT_LT(worst_e, 1e-14);
}

TEST(Piston, ContactTimeAndTheOneDimensionalCollision) {
  EXPECT_DOUBLE_EQ(plane_contact_time(2.0, -0.5, 1), 4.0);  // right side, moving left
  EXPECT_DOUBLE_EQ(plane_contact_time(2.0, 0.5, -1), 4.0);  // left side, moving right
  EXPECT_TRUE(std::isinf(plane_contact_time(2.0, 0.5, 1)));
  EXPECT_EQ(plane_contact_time(-1e-17, -0.5, 1), 0.0);  // round-off past the plane: now
  Piston p;
  p.mass = 9.0;
  p.velocity = 0.25;
  double v = -1.5;
  const double m = 1.0, M = p.mass, V0 = p.velocity, v0 = v;
  collide(p, v, m);
  EXPECT_DOUBLE_EQ(p.velocity, V0 + 2 * m * (v0 - V0) / (M + m));
  EXPECT_DOUBLE_EQ(v, v0 + 2 * M * (V0 - v0) / (M + m));
  EXPECT_NEAR(m * v + M * p.velocity, m * v0 + M * V0, 1e-15);
  EXPECT_NEAR(m * v * v + M * p.velocity * p.velocity, m * v0 * v0 + M * V0 * V0, 1e-14);
  EXPECT_NEAR(p.impulse, M * (p.velocity - V0), 1e-15);
}

TEST(StructureSet, FreeVolumeQuadrature) {
  // Cells of size 0.5 tiling [-2, 2]³ around a sphere of radius 1.3: the
  // covered volumes add up to (4/3) π a³ (midpoint error ~1e-3), a far cell is whole.
  const double a = 1.3, h = 0.5;
  double covered = 0;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        const std::array<double, 3> lo{-2 + i * h, -2 + j * h, -2 + k * h}, hi{lo[0] + h, lo[1] + h, lo[2] + h};
        covered += (1.0 - StructureSet::free_fraction(lo, hi, {0, 0, 0}, a)) * h * h * h;
      }
  EXPECT_NEAR(covered, 4.0 / 3.0 * std::numbers::pi * a * a * a, 2e-3 * covered);
  EXPECT_EQ(StructureSet::free_fraction({5, 5, 5}, {6, 6, 6}, {0, 0, 0}, a), 1.0);
  EXPECT_EQ(StructureSet::free_fraction({-0.1, -0.1, -0.1}, {0.1, 0.1, 0.1}, {0, 0, 0}, a), 0.0);
}

TEST(StructureSet, ValidationNamesTheStructure) {
  const core::Grid box({8, 8, 8}, {8.0, 8.0, 8.0});
  const auto periodic = particles::DomainBoundaries::all(particles::FaceBoundary::periodic());
  auto walls_x = periodic;
  walls_x.face[0] = {particles::FaceBoundary::specular(), particles::FaceBoundary::specular()};
  const auto fails = [&](const StructureSet& s, const particles::DomainBoundaries& bc, const char* what) {
    try {
      s.validate(box, bc);
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kConfig);
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no error for " << what;
  };
  Bead b;
  b.position = {4, 4, 4};
  b.radius = 1.0;
  StructureSet({b}, {}).validate(box, periodic);  // fine
  b.radius = 4.5;
  fails(StructureSet({b}, {}), periodic, "larger than the box");
  b.radius = 2.5;
  fails(StructureSet({b}, {}), periodic, "periodic image");
  b.radius = 1.0;
  Bead b2 = b;
  b2.position = {5.5, 4, 4};
  fails(StructureSet({b, b2}, {}), periodic, "overlaps structures[0]");
  Piston p;
  p.position = 9.0;
  fails(StructureSet({}, {p}), walls_x, "outside the box");
  p.position = 4.5;
  fails(StructureSet({b}, {p}), walls_x, "cuts structures[0]");
  fails(StructureSet({}, {p}), periodic, "walls at the x ends");
  b.position = {0.5, 4, 4};
  fails(StructureSet({b}, {}), walls_x, "cuts the wall");
}

#include "fluctus/particles/dsmc.hpp"

namespace {
// One particle and a structure in an engine without collisions.
struct Single {
  core::Grid grid{{8, 4, 4}, {8.0, 4.0, 4.0}};
  particles::DomainBoundaries bc = particles::DomainBoundaries::all(particles::FaceBoundary::periodic());
  std::unique_ptr<particles::Dsmc> dsmc;
  StructureSet set;
  explicit Single(StructureSet s) : set(std::move(s)) {
    bc.face[0] = {particles::FaceBoundary::specular(), particles::FaceBoundary::specular()};
    dsmc = std::make_unique<particles::Dsmc>(grid, bc, particles::DsmcParams{}, nullptr, core::Rng(1));
    dsmc->set_stream_hook(&set);
  }
};
}  // namespace

TEST(StructureSet, ParticleBouncesOffThePistonFromEitherSide) {
  for (const int side : {-1, 1}) {
    Piston p;
    p.position = 4.0;
    p.mass = 3.0;
    Single s(StructureSet({}, {p}));
    // 0.5 from the plane, moving towards it at 1: hits at t = 0.5 within a step of 1.
    s.dsmc->store().add({4.0 + side * 0.5, 2.0, 2.0}, {-side * 1.0, 0.0, 0.0}, 7);
    s.dsmc->step(1.0);
    const double m = 1.0, M = 3.0;
    const double v_after = -side * 1.0 + 2 * M * (0.0 + side * 1.0) / (M + m);  // v + 2M(V − v)/(M + m)
    const double V_after = 2 * m * (-side * 1.0) / (M + m);
    EXPECT_NEAR(s.dsmc->store().v(0)[0], v_after, 1e-15) << side;
    EXPECT_NEAR(s.set.pistons()[0].velocity, V_after, 1e-15) << side;
    // Both flew the rest of the step (0.5) with their new velocities.
    EXPECT_NEAR(s.set.pistons()[0].position, 4.0 + 0.5 * V_after, 1e-14) << side;
    EXPECT_NEAR(s.dsmc->store().x(0)[0], 4.0 + 0.5 * v_after, 1e-14) << side;
  }
}

TEST(StructureSet, ParticleBouncesOffTheBeadAcrossAPeriodicFace) {
  Bead b;
  b.position = {4.0, 0.3, 2.0};  // the bead straddles the periodic y faces
  b.radius = 1.0;
  b.mass = 5.0;
  Single s(StructureSet({b}, {}));
  // Head-on along y through the wrap: from y = 3.8 (image −0.2) moving +y, 1.5 − 1 = ... contact at gap 0.5.
  s.dsmc->store().add({4.0, 3.8, 2.0}, {0.0, 1.0, 0.0}, 3);
  s.dsmc->step(1.0);
  const double m = 1.0, M = 5.0;
  EXPECT_NEAR(s.dsmc->store().v(1)[0], 1.0 - 2 * M / (M + m), 1e-14);
  EXPECT_NEAR(s.set.beads()[0].velocity[1], 2 * m / (M + m), 1e-14);
  EXPECT_EQ(s.set.count_excluded(s.dsmc->store(), s.grid), 0u);
}
