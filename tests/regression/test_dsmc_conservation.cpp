// Conservation in a closed box over 10^4 DSMC steps (cell = λ/2, Δt = 0.15
// mean collision times, 8 particles per cell, N = 1000, ~7.5e5 collisions):
// in a periodic box total momentum and energy, in a box of specular walls the
// energy, must stay constant to round-off. The tolerance is a fraction of the
// energy (momentum: of sqrt(2 m N E), the momentum scale), 2e-13, i.e.
// 2e-17 per step; the measured drift is ~5e-15. Variants that must fail the
// same check: diffuse walls at the gas temperature (energy exchanged with
// the walls), and the velocity of the particle with the largest |v_x| changed
// by 1 part in 10^9 halfway through (ΔE/E ~ 2e-9 v_x²/Σv² ~ 1e-11).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "test_dsmc_support.hpp"

namespace fluctus::particles {
namespace {

struct Drift {
  double energy, momentum;  // max relative change over the run
  std::uint64_t collisions;
};

Drift run(const DomainBoundaries& bc, bool perturb) {
  test::Gas gas;
  gas.particles_per_cell = 8;
  const core::Grid cells({5, 5, 5}, {5.0, 5.0, 5.0});
  DsmcParams p;
  p.n_eff = gas.n_eff();
  const core::Rng rng(31337);
  Dsmc dsmc(cells, bc, p, std::make_unique<NtcHardSphere>(p, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = gas.particles_per_cell;
  init.velocity = {0.3, -0.2, 0.1};
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  const ParticleTotals t0 = totals(dsmc.store(), p.mass);
  const double p_scale = std::sqrt(2.0 * p.mass * t0.count * t0.kinetic_energy);
  const double dt = 0.15 * gas.tau();
  Drift d{0, 0, 0};
  for (int s = 0; s < 10000; ++s) {
    dsmc.step(dt);
    if (perturb && s == 5000) {
      double* vx = dsmc.store().v(0);
      std::size_t fastest = 0;
      for (std::size_t i = 1; i < dsmc.store().size(); ++i)
        if (std::fabs(vx[i]) > std::fabs(vx[fastest])) fastest = i;
      vx[fastest] *= 1.0 + 1e-9;
    }
    if (s % 100 == 99) {
      const ParticleTotals t = totals(dsmc.store(), p.mass);
      d.energy = std::fmax(d.energy, std::fabs(t.kinetic_energy - t0.kinetic_energy) / t0.kinetic_energy);
      for (int k = 0; k < 3; ++k)
        d.momentum = std::fmax(d.momentum, std::fabs(t.momentum[k] - t0.momentum[k]) / p_scale);
    }
  }
  d.collisions = dsmc.collision_totals().collisions;
  return d;
}

constexpr double kTol = 2e-13;

TEST(DsmcConservation, PeriodicBoxConservesMomentumAndEnergy) {
  const Drift d = run(DomainBoundaries::all(FaceBoundary::periodic()), false);
  std::printf("periodic: %llu collisions, max |dE|/E = %.3g, max |dP|/P_scale = %.3g\n",
              static_cast<unsigned long long>(d.collisions), d.energy, d.momentum);
  EXPECT_GT(d.collisions, 500000u);
  EXPECT_LT(d.energy, kTol);
  EXPECT_LT(d.momentum, kTol);
}

TEST(DsmcConservation, SpecularBoxConservesEnergy) {
  const Drift d = run(DomainBoundaries::all(FaceBoundary::specular()), false);
  std::printf("specular: %llu collisions, max |dE|/E = %.3g\n",
              static_cast<unsigned long long>(d.collisions), d.energy);
  EXPECT_LT(d.energy, kTol);
  EXPECT_GT(d.momentum, 1e-3);  // walls take momentum: the momentum check can fail
}

TEST(DsmcConservation, BrokenVariantsFail) {
  const Drift diffuse = run(DomainBoundaries::all(FaceBoundary::diffuse(1.0)), false);
  const Drift kicked = run(DomainBoundaries::all(FaceBoundary::periodic()), true);
  std::printf("diffuse walls: max |dE|/E = %.3g; the fastest v_x x(1 + 1e-9): max |dE|/E = %.3g\n",
              diffuse.energy, kicked.energy);
  EXPECT_GT(diffuse.energy, kTol);
  EXPECT_GT(kicked.energy, kTol);
}

}  // namespace
}  // namespace fluctus::particles
