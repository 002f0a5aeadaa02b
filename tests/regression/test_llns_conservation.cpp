// Conservation regression test of the collocated LLNS solver with noise on:
// in a periodic box the totals of mass, momentum and energy (ΔV Σ U, from
// llns::conserved_totals) must stay constant to round-off over 10^4 steps,
// because every flux, stochastic ones included, enters in flux form
// (docs/theory.md §2). Tolerance 1e-13 relative over 10⁴ steps: to the total
// mass, to total mass × c_s for momentum, to the total energy.
//
// Measured (Release, 10⁴ steps): momentum drifts ≤ 2e-15, but mass and energy
// drift by −6.1e-13 (3D), −6.1e-13 (2D), −3.1e-13 (1D, 5000 steps), linearly
// in the number of steps (−6.1e-17 per step): see expect_conserved(). With
// that fixed (a patched copy of the solver) every drift is ≤ 1.8e-15.
//
// Boxes of 8³, 16² and 64 cells with ΔV = 1000 (reduced units, ρ0 = 1, T0 = 1,
// hard-sphere transport), so that the equilibrium fluctuations are a few
// percent (std δρ = √(ρm/ΔV) = 3.2%); equilibrium initial state; Δt = 0.5 of
// the solver's stable step. The criterion is shown to fail for a
// non-conservative (cell-wise) stochastic forcing of the physical size, and for
// a single perturbation of one cell's energy by 1e-10 of its value.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/gas.hpp"
#include "fluctus/llns/initial_state.hpp"

using namespace fluctus;

namespace {

constexpr double kTolerance = 1e-13;
constexpr double kCellVolume = 1000.0;
constexpr double kDx = 10.0;  // every direction, active or not: ΔV = 10³

/// Largest relative drift of the totals over a run, per conserved quantity.
struct Drift {
  double mass = 0, momentum = 0, energy = 0;
  [[nodiscard]] bool conserved(double tol = kTolerance) const { return mass < tol && momentum < tol && energy < tol; }
};

struct RunStats {
  Drift drift;
  double mass_per_step = 0;  ///< signed final mass drift / steps (relative)
  int steps = 0;
  double dt = 0;
  double rho_std = 0;         ///< standard deviation of ρ over cells at the end
  double rho_correlation = 0; ///< correlation of δρ at the end with δρ at the start
};

/// A hook applied after every step (step number, state, decomposition), for broken variants.
using Perturbation = std::function<void(std::int64_t, core::Field&, const core::Decomposition&)>;

RunStats run_box(std::array<int, 3> cells, int steps, const Perturbation& perturb = {}) {
  const core::Grid grid(cells, {cells[0] * kDx, cells[1] * kDx, cells[2] * kDx});
  const core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  llns::LlnsParams params;  // hard-sphere gas, noise on, Donev weights
  llns::CollocatedRK3 solver(dec, params);
  solver.set_seed(2024);
  core::Field U = solver.make_state();
  llns::ContinuumInit init;  // equilibrium, ρ0 = 1, T0 = 1
  llns::initialise_state(U, dec, params.gas, init, core::Rng(7));
  std::vector<double> rho0;
  U.copy_owned(llns::kRho, rho0);

  const std::array<double, 5> start = llns::conserved_totals(U, dec);
  const double mass_scale = start[llns::kRho];
  const double momentum_scale = start[llns::kRho] * params.gas.sound_speed(init.T0);
  const double energy_scale = start[llns::kEnergy];
  RunStats s;
  s.steps = steps;
  s.dt = solver.stable_dt(U, 0.5);
  auto measure = [&] {
    const std::array<double, 5> now = llns::conserved_totals(U, dec);
    s.drift.mass = std::max(s.drift.mass, std::abs(now[llns::kRho] - start[llns::kRho]) / mass_scale);
    for (int c = llns::kJx; c <= llns::kJz; ++c)
      s.drift.momentum = std::max(s.drift.momentum, std::abs(now[c] - start[c]) / momentum_scale);
    s.drift.energy = std::max(s.drift.energy, std::abs(now[llns::kEnergy] - start[llns::kEnergy]) / energy_scale);
  };
  for (int n = 0; n < steps; ++n) {
    solver.advance(U, s.dt, n);
    if (perturb) perturb(n, U, dec);
    if ((n + 1) % 100 == 0 || n + 1 == steps) measure();
  }

  s.mass_per_step = (llns::conserved_totals(U, dec)[llns::kRho] - start[llns::kRho]) / mass_scale / steps;
  std::vector<double> rho;
  U.copy_owned(llns::kRho, rho);
  const double m = static_cast<double>(rho.size());
  double mean = 0, mean0 = 0;
  for (std::size_t i = 0; i < rho.size(); ++i) mean += rho[i] / m, mean0 += rho0[i] / m;
  double var = 0, var0 = 0, cov = 0;
  for (std::size_t i = 0; i < rho.size(); ++i) {
    var += (rho[i] - mean) * (rho[i] - mean) / (m - 1);
    var0 += (rho0[i] - mean0) * (rho0[i] - mean0) / (m - 1);
    cov += (rho[i] - mean) * (rho0[i] - mean0) / (m - 1);
  }
  s.rho_std = std::sqrt(var);
  s.rho_correlation = cov / std::sqrt(var * var0);
  return s;
}

void report(const char* name, const RunStats& s) {
  std::printf("%s: %d steps of dt %.4g: max relative drift mass %.2e, momentum %.2e, energy %.2e; "
              "mass drift per step %+.2e; std rho %.4f (equilibrium %.4f), corr(rho_end, rho_0) %+.3f\n",
              name, s.steps, s.dt, s.drift.mass, s.drift.momentum, s.drift.energy, s.mass_per_step, s.rho_std,
              std::sqrt(1.0 / kCellVolume), s.rho_correlation);
}

/// The totals are conserved. A drift of mass and energy that grows linearly
/// with the number of steps at −2⁻⁵⁴ = −5.55e-17 per step is the signature of
/// the Shu–Osher combination (1/3)Uⁿ + (2/3)[…] in floating point: fl(1/3) +
/// fl(2/3) = 1 − 2⁻⁵⁴ exactly, so every step scales every cell (and so Σρ, ΣE)
/// by that factor. Writing the stage as Uⁿ + (2/3)([…] − Uⁿ) removes it (drift
/// then 1.8e-15 after 10⁴ steps in 3D, measured with a patched copy of the solver).
/// The tolerance is 1e-13 for 10⁴ steps and scales with the number of steps
/// (a Debug build runs fewer), so that a systematic drift per step is caught
/// at any length.
void expect_conserved(const RunStats& s) {
  const double tol = kTolerance * s.steps / 1e4;
  const char* hint = " (a mass drift per step near -5.55e-17 = -2^-54 is the RK3 coefficient rounding 1/3 + 2/3 != 1)";
  EXPECT_LT(s.drift.mass, tol) << "mass drift per step " << s.mass_per_step << hint;
  EXPECT_LT(s.drift.momentum, tol);
  EXPECT_LT(s.drift.energy, tol) << hint;
}

/// The run is alive: fluctuations stay at the equilibrium size and the state
/// has decorrelated from the initial one (so the totals are not trivially constant).
void expect_fluctuating(const RunStats& s, int cells) {
  // The sample std of ~`cells` nearly independent cells has relative error
  // 1/√(2 cells) (3.1% for 512 cells, 8.8% for 64): allow 4σ.
  const double expected = std::sqrt(1.0 / kCellVolume), sigma = 1 / std::sqrt(2.0 * cells);
  EXPECT_NEAR(s.rho_std / expected, 1.0, 4 * sigma);
  EXPECT_LT(std::abs(s.rho_correlation), 0.5);
}

/// Steps of the 3D run: 10^4 in an optimised build; a Debug build (≈20× slower) runs 10^3.
#ifdef NDEBUG
constexpr int kSteps = 10000;
#else
constexpr int kSteps = 1000;
#endif

}  // namespace

TEST(LlnsConservation, Box3D) {
  const RunStats s = run_box({8, 8, 8}, kSteps);
  report("3D 8x8x8", s);
  expect_conserved(s);
  expect_fluctuating(s, 512);
}

TEST(LlnsConservation, FlatBox2D) {
  const RunStats s = run_box({16, 16, 1}, kSteps);
  report("2D 16x16x1", s);
  expect_conserved(s);
  expect_fluctuating(s, 256);
}

TEST(LlnsConservation, Line1D) {
  const RunStats s = run_box({64, 1, 1}, kSteps / 2);
  report("1D 64x1x1", s);
  expect_conserved(s);
  expect_fluctuating(s, 64);
}

// Broken variants: the same criterion must fail.
TEST(LlnsConservation, BrokenVariantsFail) {
  // (a) A cell-wise (not flux-form) stochastic forcing of momentum and energy,
  // of the size of one step's stochastic flux divergence, √(2ηT Δt/ΔV)/Δx.
  const core::Rng rng(99);
  const Perturbation cellwise = [&](std::int64_t step, core::Field& U, const core::Decomposition& dec) {
    const core::Box& b = dec.local_box();
    const double amp = std::sqrt(2 * 0.18 * 1.3 / kCellVolume) / kDx;
    for (int k = 0; k < b.n[2]; ++k)
      for (int j = 0; j < b.n[1]; ++j)
        for (int i = 0; i < b.n[0]; ++i) {
          const auto id = static_cast<std::uint64_t>(dec.grid().cell_id(b.lo[0] + i, b.lo[1] + j, b.lo[2] + k));
          for (int c = llns::kJx; c <= llns::kEnergy; ++c)
            U(c, i, j, k) += amp * rng.normal(core::RngPurpose::kTest, id, static_cast<std::uint32_t>(step), 0,
                                              static_cast<std::uint32_t>(c));
        }
  };
  const RunStats a = run_box({8, 8, 8}, 100, cellwise);
  report("broken: cell-wise noise", a);
  EXPECT_FALSE(a.drift.conserved());
  EXPECT_GT(a.drift.momentum, kTolerance);
  EXPECT_GT(a.drift.energy, kTolerance);

  // (b) One cell's energy changed once by 1e-10 of its value (a flux lost at
  // one face, once): a change of 2e-13 of the total energy.
  const Perturbation once = [](std::int64_t step, core::Field& U, const core::Decomposition& dec) {
    if (step == 50 && dec.local_box().contains(3, 4, 5)) U.at_global(llns::kEnergy, 3, 4, 5) *= 1 + 1e-10;
  };
  const RunStats b = run_box({8, 8, 8}, 100, once);
  report("broken: one cell's energy x(1+1e-10) once", b);
  EXPECT_FALSE(b.drift.conserved());
  EXPECT_GT(b.drift.energy, kTolerance);
}
