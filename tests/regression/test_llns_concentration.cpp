// The passive concentration of the collocated LLNS solver (PHYSICS.md §6,
// docs/theory.md §2.2): the species mass ΔV Σ ρc is conserved to round-off
// (periodic box with noise; closed box with no-flux walls), and in a periodic
// equilibrium the measured S_cc(k) matches, at every discrete k within 4σ, the
// exact stationary covariance of the RK3 applied to the linearised equation
// for c, which decouples from the flow at rest: ∂t δc = χ Lap δc + ∇·(σ W),
// σ² = 2χ m c(1 − c)/ρ, so S_cc → m c(1 − c)/ρ as Δt → 0. A run with the
// noise ×1.1 fails the same check (PHYSICS.md §7).
//
// σ is the batch-means standard error of the StructureFactor over 200 batches,
// each several decorrelation times 1/(χ k_min²) of the slowest mode long.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fluctus/analysis/linear_stochastic_rk3.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"

using namespace fluctus;

namespace {

constexpr std::uint32_t kSeed = 20261214;

llns::LlnsParams concentration_params(double chi) {
  llns::LlnsParams p;  // hard-sphere gas, ρ = T = 1, Donev weights
  p.concentration = true;
  p.chi = chi;
  return p;
}

// Relative drift of the species mass over `steps` noisy steps.
double species_drift(const core::Grid& grid, const std::array<bool, 3>& periodic, const llns::LlnsParams& p,
                     double c0, int steps) {
  core::Decomposition dec(grid, core::Comm::world(), periodic);
  llns::CollocatedRK3 solver(dec, p);
  solver.set_seed(kSeed);
  core::Field U = solver.make_state();
  EXPECT_EQ(U.num_components(), 6);
  llns::ContinuumInit init;
  init.concentration = c0;
  llns::initialise_state(U, dec, p.gas, init, core::Rng(kSeed));
  const double dt = 0.5 * solver.stable_dt(U, 1.0);
  const double m0 = llns::species_total(U, dec);
  double worst = 0;
  for (int n = 0; n < steps; ++n) {
    solver.advance(U, dt, n);
    worst = std::max(worst, std::abs(llns::species_total(U, dec) - m0) / m0);
  }
  return worst;
}

struct Outcome {
  int checks = 0;
  int failures = 0;
  double max_z = 0;
  double rms_z = 0;
};

// 1D periodic equilibrium at c = c0: S_cc(k) per mode against the RK3 theory.
Outcome equilibrium(double noise_scale) {
  const int n = 32;
  const core::Grid grid({n, 1, 1}, {32.0, 100.0, 100.0});
  core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  const double chi = 1.0, c0 = 0.5;
  llns::LlnsParams p = concentration_params(chi);
  p.noise_scale = noise_scale;
  llns::CollocatedRK3 solver(dec, p);
  solver.set_seed(kSeed);
  core::Field U = solver.make_state();
  llns::ContinuumInit init;
  init.concentration = c0;
  llns::initialise_state(U, dec, p.gas, init, core::Rng(kSeed));
  const double dt = 0.5 * solver.stable_dt(U, 1.0);

  const std::int64_t steps = 100000, every = 5, batches = 200;
  analysis::StructureFactorParams sp;
  sp.pairs.push_back({"c", "c"});
  sp.batch_size = steps / every / batches;
  analysis::StructureFactor sk(dec, sp);
  core::Field c = dec.make_field({"c"}, 0);
  const core::Box& box = dec.local_box();
  std::int64_t step = 0;
  for (std::int64_t s = 0; s < steps / 10; ++s) solver.advance(U, dt, step++);
  for (std::int64_t s = 0; s < steps; ++s) {
    solver.advance(U, dt, step++);
    if ((s + 1) % every != 0) continue;
    for (int i = 0; i < box.n[0]; ++i) c(0, i, 0, 0) = U(llns::kRhoC, i, 0, 0) / U(llns::kRho, i, 0, 0);
    sk.add_snapshot({{"c", c, 0}});
  }
  const analysis::StructureFactorEstimate est = sk.estimate();
  const double s_eq = p.gas.mass * c0 * (1 - c0) / 1.0;  // m c(1 − c)/ρ
  const double dx = grid.dx(0);
  Outcome out;
  double z2 = 0;
  for (std::size_t m = 0; m < est.num_modes(); ++m) {
    const double k = est.wavevector(m)[0];
    // Compact Laplacian symbol −k̃², k̃ = 2 sin(kΔx/2)/Δx; the face noise's
    // divergence has the symbol i k̃ (magnitude is what enters).
    const double kt = 2 * std::sin(0.5 * k * dx) / dx;
    Eigen::MatrixXcd L(1, 1), B(1, 1);
    L(0, 0) = -chi * kt * kt;
    B(0, 0) = std::sqrt(2 * chi * s_eq) * kt;
    const analysis::LinearStochasticRK3 rk(L, B, dt, analysis::RK3Weights::donev());
    const double theory = rk.stationary_covariance()(0, 0).real();
    const double measured = est.mean(0, m).real(), se = est.standard_error(0, m);
    const double z = std::abs(measured - theory) / se;
    ++out.checks;
    z2 += z * z;
    if (z > 4) ++out.failures;
    out.max_z = std::max(out.max_z, z);
    if (m == 0 || m + 1 == est.num_modes())
      std::printf("    mode %d: S_cc = %.5f +- %.5f, RK3 theory %.5f (continuum %.5f)\n", est.mode(m)[0], measured, se,
                  theory, s_eq);
  }
  out.rms_z = std::sqrt(z2 / std::max(out.checks, 1));
  std::printf("  noise x%.2f, dt = %.4g: %d modes, %lld snapshots in %lld batches: %d beyond 4 sigma, max z = %.2f, rms z = %.2f\n",
              noise_scale, dt, out.checks, static_cast<long long>(est.snapshots()),
              static_cast<long long>(est.batches()), out.failures, out.max_z, out.rms_z);
  return out;
}

}  // namespace

TEST(LlnsConcentration, SpeciesMassConservedPeriodic) {
  const core::Grid grid({16, 16, 1}, {16.0, 16.0, 100.0});
  const double drift = species_drift(grid, {true, true, true}, concentration_params(0.5), 0.3, 300);
  std::printf("  periodic 16x16, 300 noisy steps: max relative drift of the species mass %.3g\n", drift);
  EXPECT_LT(drift, 1e-13);
}

TEST(LlnsConcentration, SpeciesMassConservedNoFluxWalls) {
  const core::Grid grid({12, 12, 1}, {12.0, 12.0, 100.0});
  llns::LlnsParams p = concentration_params(0.5);
  for (int side = 0; side < 2; ++side) p.boundaries[1][side].kind = llns::BoundaryKind::kNoSlipAdiabatic;
  const double drift = species_drift(grid, {true, false, true}, p, 0.3, 300);
  std::printf("  no-flux walls in y, 300 noisy steps: max relative drift of the species mass %.3g\n", drift);
  EXPECT_LT(drift, 1e-13);
  // A Dirichlet wall exchanges species with the fluid: the same check must fail.
  p.boundaries[1][0].concentration = 0.0;
  const double open = species_drift(grid, {true, false, true}, p, 0.3, 300);
  std::printf("  with c = 0 held on the low wall: drift %.3g\n", open);
  EXPECT_GT(open, 1e-6);
}

TEST(LlnsConcentration, EquilibriumStructureFactor) {
  const Outcome good = equilibrium(1.0);
  EXPECT_EQ(good.failures, 0);
  EXPECT_GT(good.checks, 10);
  const Outcome broken = equilibrium(1.1);  // S_cc × 1.21
  EXPECT_GT(broken.failures, 0) << "the broken variant passed: the check cannot fail";
}
