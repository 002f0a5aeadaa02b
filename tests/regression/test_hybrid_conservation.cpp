// Conservation of the fluctuating hybrid (docs/theory.md "The hybrid step"):
// a 4 x 4 DSMC patch (40 particles per cell, K = 2) in the middle of a
// 10 x 10 x 1 continuum of λ-sized cells, n = 0.225, k_B T = 1, Δt = 0.05
// (~0.1 mean collision times per substep). The invariant, particles +
// continuum cells outside the patch, is checked every step of the run:
// - periodic box: mass, momentum and energy;
// - closed box (slip adiabatic continuum walls, specular particle walls a
//   cell away from the reservoir): mass and energy (the walls take momentum).
// Pass: max |change| < 1e-13 of the total (momentum: of sqrt(2 M E), its
// scale). Broken variant: the same run without the reflux (the continuum keeps
// Φ_H, the particles took Φ_p) must drift far beyond that.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "support/hybrid_case.hpp"

namespace fluctus {
namespace {

std::string deck(bool periodic) {
  std::string d =
      "[run]\nsteps = 1\ndt = 0.05\nseed = 77\n"
      "[grid]\ncells = [10, 10, 1]\nlength = [10.0, 10.0, 1.0]\n";
  d += periodic ? "" : "periodic = [false, false, true]\n";
  d += "[continuum]\ndensity = 0.2250790790392765\ntemperature = 1.0\n";
  if (!periodic)
    d += "boundary_x_lo = \"slip_adiabatic\"\nboundary_x_hi = \"slip_adiabatic\"\n"
         "boundary_y_lo = \"slip_adiabatic\"\nboundary_y_hi = \"slip_adiabatic\"\n";
  d += "[particles]\ndensity = 0.2250790790392765\nparticles_per_cell = 40\n";
  if (!periodic)
    d += "boundary_x_lo = \"specular\"\nboundary_x_hi = \"specular\"\n"
         "boundary_y_lo = \"specular\"\nboundary_y_hi = \"specular\"\n";
  d += "[hybrid]\npatch_lo = [3, 3, 0]\npatch_n = [4, 4, 1]\nsubsteps = 2\n";
  return d;
}

struct Drift {
  double mass = 0, momentum = 0, energy = 0;
};

Drift run(bool periodic, bool reflux, int steps) {
  test::HybridCase c(deck(periodic), [&](sim::HybridDeck& d) { d.hybrid.reflux = reflux; });
  const coupling::Totals t0 = c.hybrid->totals();
  const double p_scale = std::sqrt(2.0 * t0.mass * t0.energy);
  Drift d;
  const auto start = std::chrono::steady_clock::now();
  for (int s = 0; s < steps; ++s) {
    c.run(s, s + 1);
    const coupling::Totals t = c.hybrid->totals();
    d.mass = std::max(d.mass, std::fabs(t.mass - t0.mass) / t0.mass);
    d.energy = std::max(d.energy, std::fabs(t.energy - t0.energy) / t0.energy);
    for (std::size_t a = 0; a < 3; ++a)
      d.momentum = std::max(d.momentum, std::fabs(t.momentum[a] - t0.momentum[a]) / p_scale);
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%s box%s, %d steps (%.1f s): max relative change of mass %.3e, momentum %.3e, energy %.3e\n",
              periodic ? "periodic" : "closed", reflux ? "" : " WITHOUT reflux (broken)", steps, secs, d.mass,
              d.momentum, d.energy);
  return d;
}

constexpr double kTol = 1e-13;

TEST(HybridConservation, PeriodicBox) {
  const Drift d = run(true, true, 5000);
  EXPECT_LT(d.mass, kTol);
  EXPECT_LT(d.momentum, kTol);
  EXPECT_LT(d.energy, kTol);
  const Drift broken = run(true, false, 200);
  EXPECT_GT(broken.mass, 1e3 * kTol);
  EXPECT_GT(broken.energy, 1e3 * kTol);
}

TEST(HybridConservation, ClosedBox) {
  const Drift d = run(false, true, 5000);
  EXPECT_LT(d.mass, kTol);
  EXPECT_LT(d.energy, kTol);
  const Drift broken = run(false, false, 200);
  EXPECT_GT(broken.mass, 1e3 * kTol);
}

}  // namespace
}  // namespace fluctus
