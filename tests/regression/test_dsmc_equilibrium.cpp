// Relaxation to the Maxwellian (Garcia's dsmceq): a periodic box of hard-sphere
// DSMC particles all with speed sqrt(3) in random directions relaxes in a few
// collision times to the Maxwell-Boltzmann distribution. After 10 mean
// collision times the Kolmogorov-Smirnov test of v_x, v_y, v_z (N = 20000 each)
// against N(u, k_B T/m), with k_B T the conserved peculiar temperature, must
// give p > 1e-3. With collisions off the velocities stay uniform on the sphere
// (v_x uniform on [-sqrt 3, sqrt 3], KS distance ~0.04) and the test fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "test_dsmc_support.hpp"

namespace fluctus::particles {
namespace {

// Kolmogorov's limiting distribution with Stephens' finite-N correction
// (Numerical Recipes 3rd ed. §14.3): p = Q_KS((sqrt N + 0.12 + 0.11/sqrt N) D).
double ks_p_value(std::vector<double> x, double mean, double sd) {
  std::sort(x.begin(), x.end());
  const double n = static_cast<double>(x.size());
  double d = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = 0.5 * std::erfc(-(x[i] - mean) / (sd * std::sqrt(2.0)));
    d = std::max({d, f - i / n, (i + 1) / n - f});
  }
  const double lam = (std::sqrt(n) + 0.12 + 0.11 / std::sqrt(n)) * d;
  if (lam < 0.2) return 1.0;
  double q = 0;
  for (int k = 1; k <= 100; ++k) q += 2.0 * ((k % 2) ? 1.0 : -1.0) * std::exp(-2.0 * k * k * lam * lam);
  return std::clamp(q, 0.0, 1.0);
}

std::array<double, 3> relax(bool collisions) {
  const test::Gas gas;
  const core::Grid cells({10, 10, 10}, {10.0, 10.0, 10.0});
  DsmcParams p;
  p.n_eff = gas.n_eff();
  const core::Rng rng(20240611);
  std::unique_ptr<CollisionModel> model;
  if (collisions) model = std::make_unique<NtcHardSphere>(p, cells);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p, std::move(model), rng);
  MaxwellianInit init;
  init.particles_per_cell = gas.particles_per_cell;
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  // Same speed sqrt(3) (k_B T = 1), isotropic direction keyed by the particle id.
  ParticleStore& s = dsmc.store();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double c = 2 * rng.uniform(core::RngPurpose::kTest, s.id()[i], 0, 0, 0) - 1;
    const double phi = 2 * std::numbers::pi * rng.uniform(core::RngPurpose::kTest, s.id()[i], 0, 0, 1);
    const double r = std::sqrt(3.0), sn = std::sqrt(1 - c * c);
    s.v(0)[i] = r * sn * std::cos(phi);
    s.v(1)[i] = r * sn * std::sin(phi);
    s.v(2)[i] = r * c;
  }
  const double dt = 0.2 * gas.tau();
  for (int step = 0; step < 50; ++step) dsmc.step(dt);  // 10 collision times
  const double kT = test::temperature(s);
  const ParticleTotals t = totals(s, 1.0);
  std::array<double, 3> pv{};
  for (int d = 0; d < 3; ++d) {
    const std::vector<double> v(s.v(d), s.v(d) + s.size());
    pv[d] = ks_p_value(v, t.momentum[d] / s.size(), std::sqrt(kT));
  }
  std::printf("collisions %s: %llu collisions, kT = %.6f, KS p-values %.4g %.4g %.4g\n",
              collisions ? "on" : "off",
              static_cast<unsigned long long>(dsmc.collision_totals().collisions), kT, pv[0], pv[1], pv[2]);
  return pv;
}

TEST(DsmcEquilibrium, RelaxesToTheMaxwellian) {
  const auto p = relax(true);
  for (double x : p) EXPECT_GT(x, 1e-3);
}

TEST(DsmcEquilibrium, WithoutCollisionsItDoesNot) {
  const auto p = relax(false);
  for (double x : p) EXPECT_LT(x, 1e-3);
}

}  // namespace
}  // namespace fluctus::particles
