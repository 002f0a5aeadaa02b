// Unit tests of streaming and the face boundaries: periodic wrap (also across
// several box lengths), specular reflection (exact mirror, energy conserved),
// the diffuse wall's re-emission distribution, and the boundary validation.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/dsmc.hpp"

namespace fluctus::particles {
namespace {

const core::Grid kBox({4, 4, 4}, {2.0, 3.0, 4.0}, {-1.0, 0.0, 1.0});

TEST(Stream, PeriodicWrapLandsOnTheOtherSide) {
  ParticleStore s(64);
  s.add({0.9, 2.9, 4.9}, {1.0, 0.5, -8.5}, 1);   // leaves x high, y high, z low (twice the box)
  s.add({-0.9, 0.1, 1.1}, {-1.0, -1.0, 0.0}, 2);  // leaves x low, y low
  const core::Rng rng(1);
  const StreamStats st = stream(s, kBox, DomainBoundaries::all(FaceBoundary::periodic()), 0.4, 1.0, rng, 0);
  EXPECT_NEAR(s.x(0)[0], 0.9 + 0.4 - 2.0, 1e-15);
  EXPECT_NEAR(s.x(1)[0], 2.9 + 0.2 - 3.0, 1e-15);
  EXPECT_NEAR(s.x(2)[0], 4.9 - 3.4 + 0.0, 1e-15);  // 4.9 - 3.4 = 1.5: inside, no wrap
  EXPECT_NEAR(s.x(0)[1], -0.9 - 0.4 + 2.0, 1e-15);
  EXPECT_NEAR(s.x(1)[1], 0.1 - 0.4 + 3.0, 1e-15);
  EXPECT_EQ(st.wraps, 4u);
  // Velocities never change at a periodic face.
  EXPECT_EQ(s.v(2)[0], -8.5);
  // Several box lengths in one step: z = 1.5 - 30 * 0.4 = -10.5 -> 1 + mod(-11.5, 4) = 1 + 0.5.
  s.v(2)[0] = -30.0;
  stream(s, kBox, DomainBoundaries::all(FaceBoundary::periodic()), 0.4, 1.0, rng, 1);
  EXPECT_NEAR(s.x(2)[0], 1.5, 1e-13);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int d = 0; d < 3; ++d) {
      EXPECT_GE(s.x(d)[i], kBox.origin(d));
      EXPECT_LT(s.x(d)[i], kBox.origin(d) + kBox.length(d));
    }
}

TEST(Stream, SpecularWallsMirrorAndConserveEnergy) {
  ParticleStore s(64);
  const core::Rng rng(3);
  for (std::uint64_t p = 0; p < 2000; ++p) {
    std::array<double, 3> x{}, v{};
    for (int d = 0; d < 3; ++d) {
      x[d] = kBox.origin(d) + kBox.length(d) * rng.uniform(core::RngPurpose::kTest, p, 0, 0, d);
      v[d] = 3.0 * rng.normal(core::RngPurpose::kTest, p, 0, 1, d);
    }
    s.add(x, v, p);
  }
  const ParticleTotals before = totals(s, 1.0);
  std::uint64_t hits = 0;
  for (std::uint32_t step = 0; step < 50; ++step)
    hits += stream(s, kBox, DomainBoundaries::all(FaceBoundary::specular()), 0.1, 1.0, rng, step).wall_hits;
  EXPECT_GT(hits, 1000u);
  // Reflections only flip signs: the kinetic energy is bitwise unchanged up to summation order.
  EXPECT_NEAR(totals(s, 1.0).kinetic_energy, before.kinetic_energy, 1e-12 * before.kinetic_energy);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int d = 0; d < 3; ++d) {
      ASSERT_GE(s.x(d)[i], kBox.origin(d));
      ASSERT_LT(s.x(d)[i], kBox.origin(d) + kBox.length(d));
    }
  // One particle by hand: x = 0.9 + 0.3 = 1.2 past the wall at 1 -> 0.8, vx -> -vx.
  ParticleStore one(64);
  one.add({0.9, 1.0, 2.0}, {3.0, 0.0, 0.0}, 9);
  stream(one, kBox, DomainBoundaries::all(FaceBoundary::specular()), 0.1, 1.0, rng, 0);
  EXPECT_NEAR(one.x(0)[0], 0.8, 1e-15);
  EXPECT_EQ(one.v(0)[0], -3.0);
}

TEST(Stream, DiffuseWallReEmitsTheFluxWeightedMaxwellian) {
  // Particles sent into the low-x wall (T_w = 2, m = 0.5, u_w = (0, 0.7, -0.3)):
  // emitted vx is Rayleigh with sigma^2 = 4, mean sigma sqrt(pi/2) and
  // E[vx^2] = 2 sigma^2; tangential components N(u_w, sigma^2).
  // N = 20000; tolerances 5 standard errors.
  const double kT = 2.0, m = 0.5, sigma = std::sqrt(kT / m);
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::specular());
  bc.face[0][0] = FaceBoundary::diffuse(kT, {0.0, 0.7, -0.3});
  const core::Rng rng(11);
  ParticleStore s(64);
  const std::size_t n = 20000;
  for (std::uint64_t p = 0; p < n; ++p) s.add({-0.99, 1.5, 3.0}, {-1.0, 0.0, 0.0}, p);
  stream(s, kBox, bc, 0.02, m, rng, 5);  // every particle hits the wall after 0.01
  double mx = 0, mx2 = 0, my = 0, my2 = 0, mz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_GT(s.v(0)[i], 0.0);
    // It flew 0.01 after the hit: x = -1 + vx * 0.01 (and y moved with the new vy).
    ASSERT_NEAR(s.x(0)[i], -1.0 + 0.01 * s.v(0)[i], 1e-12);
    ASSERT_NEAR(s.x(1)[i], 1.5 + 0.01 * s.v(1)[i], 1e-12);
    mx += s.v(0)[i];
    mx2 += s.v(0)[i] * s.v(0)[i];
    my += s.v(1)[i];
    my2 += (s.v(1)[i] - 0.7) * (s.v(1)[i] - 0.7);
    mz += s.v(2)[i];
  }
  mx /= n, mx2 /= n, my /= n, my2 /= n, mz /= n;
  const double rayleigh_sd = sigma * std::sqrt(2.0 - std::numbers::pi / 2.0);
  EXPECT_NEAR(mx, sigma * std::sqrt(std::numbers::pi / 2.0), 5 * rayleigh_sd / std::sqrt(n));
  EXPECT_NEAR(mx2, 2 * sigma * sigma, 5 * 2 * sigma * sigma / std::sqrt(n));  // sd of vx^2 = 2 sigma^2
  EXPECT_NEAR(my, 0.7, 5 * sigma / std::sqrt(n));
  EXPECT_NEAR(mz, -0.3, 5 * sigma / std::sqrt(n));
  EXPECT_NEAR(my2, sigma * sigma, 5 * sigma * sigma * std::sqrt(2.0 / n));
  // A half-Maxwellian re-emission (a common bug: |N| instead of Rayleigh) has
  // mean sigma sqrt(2/pi) = 0.80 sigma, far outside the tolerance above.
  EXPECT_GT(std::fabs(sigma * std::sqrt(2.0 / std::numbers::pi) - mx), 50 * rayleigh_sd / std::sqrt(n));
}

TEST(Stream, BoundariesAreValidated) {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[1][0] = FaceBoundary::specular();
  EXPECT_THROW(bc.validate(), Error);
  bc.face[1][1] = FaceBoundary::diffuse(0.0);
  EXPECT_THROW(bc.validate(), Error);
  bc.face[1][1] = FaceBoundary::diffuse(1.0);
  EXPECT_NO_THROW(bc.validate());
}

}  // namespace
}  // namespace fluctus::particles
