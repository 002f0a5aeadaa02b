// Shear viscosity from Couette flow and thermal conductivity from Fourier
// flow between diffuse walls, against the hard-sphere Chapman–Enskog values
// of docs/theory.md §P1 with the DSMC discretisation corrections of §P3.1.
//
// Set-up (reduced units m = d = 1, k_B T_0 = 1, mean free path λ = 1 at the
// mean density n = 1/(sqrt(2) π)): a channel of width L = 20 λ in y (Kn =
// λ/L = 0.05) between diffuse walls, periodic in x and z (one cell each: the
// flow is one-dimensional and collision partners are chosen across the whole
// slab), 80 cells of Δy = λ/4, 40 particles per cell (3200 particles).
// Couette: walls at ∓u_w = ∓0.8 sqrt(k_B T_0/m) in x, both at T_0, Δt = 0.3 τ
// (τ = λ/⟨v⟩ the mean collision time at T_0). Fourier: walls at rest at
// k_B T = 0.6 and 1.4, Δt = 0.5 τ.
//
// The flux: the momentum (energy) carried across every plane y = k Δy,
// walls included, counted crossing by crossing by FaceTally; in a steady
// state it is the same through every plane, so the average over the 81
// planes is the shear stress P_xy (heat flux q_y). The gradient: a
// least-squares line through the cells more than 5 λ from either wall. The
// velocity slip, temperature jump and Knudsen layers stay outside the fit
// (the walls only drive the flow); 5 λ is needed: at Kn = 0.1 with 2.5 λ
// (Couette) or 2 λ (Fourier) excluded both coefficients came out 2.5% low
// (−3.8σ, −6.2σ), the Knudsen
// layers' profile defect reaching into the fit. Hard-sphere η and κ scale as
// sqrt(T), which makes both fits exact for a non-uniform T: Fourier fits
// T^{3/2} against y (q = −κ₁ sqrt(T) dT/dy = −(2/3) κ₁ dT^{3/2}/dy), Couette
// fits u against s = ∫ dy / sqrt(k_B T) (du/ds = −P_xy/η₁; viscous heating
// raises T by ~10% mid-channel); both are quoted at the fit region's mean T.
// The shear stress has no O(γ̇²) correction (it is odd in γ̇), the heat flux
// of a gas at rest at uniform pressure no Burnett one.
//
// The theory: η = 1.016 (5/16) sqrt(m k_B T/π)/d², κ = 1.025 (75/64)
// sqrt(k_B T/(π m))/d², times the discretisation factors of §P3.1
// (Hadjiconstantinou 2000; Alexander, Garcia & Alder 1998) evaluated per fit
// cell with its own λ = 1/(sqrt(2) π n d²) and τ = λ/⟨v⟩ and averaged: η
// ×1.0133 (Δx/λ = 1/4: +0.71%, Δt/τ = 0.3: +0.61%), κ ×1.0097 (local values;
// λ and τ vary with T). Reading τ as λ/sqrt(2 k_B T/m) instead would change
// the factors by 0.13% (η) and 0.16% (κ) — below the error bars.
//
// Statistics: after 2000 warm-up steps, batches of 2000 steps (64 Couette, 48
// Fourier); each batch gives one estimate (its own flux, profile and
// theory); the result is the batch mean and σ its standard error (a batch is
// ≥ 380 time units, ≥ 7 times the slowest relaxation time L²/(π² ν) ≈ 50).
// Pass: within 4σ and within 2% of the theory, with σ < 0.5% so that the 2%
// means something. Broken variant: NTC collision rate × 0.8
// (DsmcParams::collision_rate_scale; η and κ × 1.25) fails both checks.
// Measured (Release): η 0.9959 ± 0.0044 (−0.9σ), κ 1.0076 ± 0.0042 (+1.8σ)
// of the theory; broken 1.215 ± 0.011 (19.8σ) and 1.241 ± 0.013 (18.0σ).
// About 43 s (Couette) and 47 s (Fourier) of CPU per CTest test.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <vector>

#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/sampling.hpp"
#include "test_dsmc_support.hpp"

namespace fluctus::particles {
namespace {

constexpr double kPi = std::numbers::pi;

struct Channel {
  double width = 20.0;       // L (λ = 1)
  int cells = 80;            // Δy = L / cells
  double ppc = 40;           // particles per cell
  double dt_over_tau = 0.3;  // Δt / (λ/⟨v⟩) at k_B T_0 = 1
  double u_wall = 0.0;       // walls at ∓u_wall in x
  double kT_low = 1.0, kT_high = 1.0;
  double skip = 5.0;         // fit excludes cells within this distance of a wall (λ)
  int warm_up = 2000, batches = 40, per_batch = 2000;
  double collision_rate_scale = 1.0;
};

struct Result {
  double ratio, sigma;       // measured / theory and its standard error
  double coefficient;        // the measured η or κ₁ sqrt(T̄) (batch mean)
  double theory;             // the corrected theory at the fit region's mean T
  double correction;         // the discretisation factor
  double flux, gradient;     // batch means of P_xy (q_y) and du/dy (dT/dy)
  double kT_mean;
  double seconds;            // wall
  double cpu_seconds;        // this process
};

using test::dsmc_discretisation_factor;
using test::least_squares_slope;

double eta_ce(double kT) { return 1.016 * (5.0 / 16.0) * std::sqrt(kT / kPi); }
double kappa1_ce() { return 1.025 * (75.0 / 64.0) / std::sqrt(kPi); }  // κ / sqrt(k_B T)

Result run(const Channel& ch, bool couette) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  const double n = 1.0 / (std::sqrt(2.0) * kPi);  // λ = 1
  const double dy = ch.width / ch.cells;
  const core::Grid cells({1, ch.cells, 1}, {1.0, ch.width, 1.0});
  DsmcParams p;
  p.n_eff = n * dy / ch.ppc;  // cell volume dy × 1 × 1
  p.collision_rate_scale = ch.collision_rate_scale;
  const double dt = ch.dt_over_tau * 1.0 / std::sqrt(8.0 / kPi);
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[1] = {FaceBoundary::diffuse(ch.kT_low, {-ch.u_wall, 0, 0}),
                FaceBoundary::diffuse(ch.kT_high, {ch.u_wall, 0, 0})};
  const core::Rng rng(couette ? 4242 : 2424);
  Dsmc dsmc(cells, bc, p, std::make_unique<NtcHardSphere>(p, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = ch.ppc;
  init.k_B_T = 0.5 * (ch.kT_low + ch.kT_high);
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  // Start near the linear Couette profile (only shortens the warm-up).
  for (std::size_t i = 0; i < dsmc.store().size(); ++i)
    dsmc.store().v(0)[i] += 0.8 * ch.u_wall * (2.0 * dsmc.store().x(1)[i] / ch.width - 1.0);

  FaceTally tally(cells, p.mass * p.n_eff);  // physical mass per simulation particle
  for (int k = 0; k <= ch.cells; ++k) tally.select(core::FaceSet::plane(tally.grid(), 1, k));
  HydroSampler sampler(cells, p.mass, p.n_eff);
  const CellIndexer indexer(cells);

  const auto step = [&](bool tallied) {
    const auto s = static_cast<std::uint32_t>(dsmc.step_count());
    stream(dsmc.store(), cells, bc, dt, p.mass, rng, s, tallied ? &tally : nullptr);
    // Dsmc::step() with the tallied stream: sort, collide, count the step
    // (the count keys the next step's random numbers).
    dsmc.sort();
    dsmc.collide(dt);
    dsmc.set_step_count(s + 1);
  };
  for (int s = 0; s < ch.warm_up; ++s) step(false);
  std::vector<double> ratios, coeffs, theories, corrs, fluxes, grads, temps;
  for (int b = 0; b < ch.batches; ++b) {
    tally.reset();
    sampler.reset();
    for (int s = 0; s < ch.per_batch; ++s) {
      step(true);
      sampler.accumulate(dsmc.store());
    }
    const core::Field avg = sampler.average();
    // Flux per unit area (1 × 1) and time, averaged over the planes.
    double flux = 0;
    for (int k = 0; k <= ch.cells; ++k) {
      const FaceFlux f = tally.sum(core::FaceSet::plane(tally.grid(), 1, k));
      flux += (couette ? f.momentum[0] : f.energy) / (ch.cells + 1);
    }
    flux /= ch.per_batch * dt;
    std::vector<double> y, g;
    double kT_sum = 0, corr_sum = 0;
    // Couette: η = η₁ sqrt(T) with a uniform stress gives du/ds = −P_xy/η₁ in
    // s = ∫ dy / sqrt(k_B T) (s at cell centres from the cumulative sum), so u
    // is fitted against s — exact for the heated, non-uniform T.
    double s_coord = 0;
    for (int j = 0; j < ch.cells; ++j) {
      const double yc = (j + 0.5) * dy;
      const double rho = avg(0, 0, j, 0);
      const double u[3] = {avg(1, 0, j, 0) / rho, avg(2, 0, j, 0) / rho, avg(3, 0, j, 0) / rho};
      const double kT = (2.0 / 3.0) * (avg(4, 0, j, 0) / rho - 0.5 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]));
      const double ds = dy / std::sqrt(kT);
      s_coord += 0.5 * ds;
      if (yc > ch.skip && yc < ch.width - ch.skip) {
        y.push_back(couette ? s_coord : yc);
        g.push_back(couette ? u[0] : std::pow(kT, 1.5));
        kT_sum += kT;
        corr_sum += dsmc_discretisation_factor(couette, rho / p.mass, kT, dy, dt);
      }
      s_coord += 0.5 * ds;
    }
    const auto nf = static_cast<double>(y.size());
    const double kT_mean = kT_sum / nf;
    const double corr = corr_sum / nf;
    const double grad = least_squares_slope(y, g);
    // Both coefficients as their value at the fit region's mean temperature.
    double measured, theory;
    if (couette) {
      measured = -flux / grad * std::sqrt(kT_mean);
      theory = eta_ce(kT_mean) * corr;
    } else {
      measured = -1.5 * flux / grad * std::sqrt(kT_mean);
      theory = kappa1_ce() * std::sqrt(kT_mean) * corr;
    }
    ratios.push_back(measured / theory);
    coeffs.push_back(measured);
    theories.push_back(theory);
    corrs.push_back(corr);
    fluxes.push_back(flux);
    grads.push_back(grad);
    temps.push_back(kT_mean);
  }
  const auto mean = [](const std::vector<double>& x) {
    double m = 0;
    for (double v : x) m += v / static_cast<double>(x.size());
    return m;
  };
  Result r{};
  r.ratio = mean(ratios);
  double var = 0;
  for (double v : ratios) var += (v - r.ratio) * (v - r.ratio) / (ch.batches - 1);
  r.sigma = std::sqrt(var / ch.batches);
  r.coefficient = mean(coeffs);
  r.theory = mean(theories);
  r.correction = mean(corrs);
  r.flux = mean(fluxes);
  r.gradient = mean(grads);
  r.kT_mean = mean(temps);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  {
    double vf = 0, vg = 0;
    for (int b = 0; b < ch.batches; ++b) {
      vf += (fluxes[b] - r.flux) * (fluxes[b] - r.flux) / (ch.batches - 1);
      vg += (grads[b] - r.gradient) * (grads[b] - r.gradient) / (ch.batches - 1);
    }
    std::printf("%d batches of %d steps (after %d warm-up steps): per-batch relative sd of the flux %.4f, "
                "of the gradient %.4f\n",
                ch.batches, ch.per_batch, ch.warm_up, std::sqrt(vf) / std::fabs(r.flux),
                std::sqrt(vg) / std::fabs(r.gradient));
  }
  return r;
}

void print(const char* what, const Result& r, std::size_t particles_per_cell, int cells) {
  std::printf("%s: measured %.5f, theory %.5f (CE x discretisation factor %.5f) at k_B T = %.4f; "
              "ratio %.5f +- %.5f (%.1f sigma, %.2f%%); flux %.6f, gradient %.6f; %zu particles, %.1f s "
              "(%.1f s CPU)\n",
              what, r.coefficient, r.theory, r.correction, r.kT_mean, r.ratio, r.sigma,
              (r.ratio - 1.0) / r.sigma, 100.0 * (r.ratio - 1.0), r.flux, r.gradient,
              particles_per_cell * static_cast<std::size_t>(cells), r.seconds, r.cpu_seconds);
}

Channel couette() {
  Channel ch;
  ch.u_wall = 0.8;
  ch.batches = 64;
  return ch;
}

Channel fourier() {
  Channel ch;
  ch.kT_low = 0.6;
  ch.kT_high = 1.4;
  ch.dt_over_tau = 0.5;
  ch.batches = 48;
  return ch;
}

TEST(DsmcTransport, CouetteViscosity) {
  const Channel ch = couette();
  const Result r = run(ch, true);
  print("Couette viscosity", r, static_cast<std::size_t>(ch.ppc), ch.cells);
  EXPECT_LT(std::fabs(r.ratio - 1.0), 4.0 * r.sigma);
  EXPECT_LT(std::fabs(r.ratio - 1.0), 0.02);
  EXPECT_LT(r.sigma, 0.005);
}

TEST(DsmcTransport, CouetteCollisionRateTimes08Fails) {
  Channel ch = couette();
  ch.collision_rate_scale = 0.8;
  ch.batches = 8;  // the failure is large; fewer batches suffice
  const Result r = run(ch, true);
  print("Couette viscosity, collision rate x0.8 [broken]", r, static_cast<std::size_t>(ch.ppc), ch.cells);
  EXPECT_GT(std::fabs(r.ratio - 1.0), 4.0 * r.sigma);
  EXPECT_GT(std::fabs(r.ratio - 1.0), 0.02);
}

TEST(DsmcTransport, FourierConductivity) {
  const Channel ch = fourier();
  const Result r = run(ch, false);
  print("Fourier conductivity", r, static_cast<std::size_t>(ch.ppc), ch.cells);
  EXPECT_LT(std::fabs(r.ratio - 1.0), 4.0 * r.sigma);
  EXPECT_LT(std::fabs(r.ratio - 1.0), 0.02);
  EXPECT_LT(r.sigma, 0.005);
}

TEST(DsmcTransport, FourierCollisionRateTimes08Fails) {
  Channel ch = fourier();
  ch.collision_rate_scale = 0.8;
  ch.batches = 8;
  const Result r = run(ch, false);
  print("Fourier conductivity, collision rate x0.8 [broken]", r, static_cast<std::size_t>(ch.ppc), ch.cells);
  EXPECT_GT(std::fabs(r.ratio - 1.0), 4.0 * r.sigma);
  EXPECT_GT(std::fabs(r.ratio - 1.0), 0.02);
}

}  // namespace
}  // namespace fluctus::particles
