// Periodic equilibrium of the staggered LLNS solver (llns::StaggeredRK3,
// docs/theory.md §4) in 1D, 2D and 3D: the measured static structure factors
// S_aa(k) of ρ, v_x, v_y, v_z, T match the exact discrete theory of the scheme
// (analysis::StaggeredTheory, derived from §4 independently of the solver) at
// every discrete k, the Nyquist corner included, within 4σ, and the
// cross-correlations S_ab (a ≠ b) match it within 4σ on every |k| shell (real
// part, ≈ 0) and per mode (imaginary part: O(Δt²) between a cell and a face
// variable, e.g. Im S_ρvx = −0.020 at the 1D Nyquist mode). The face velocities v_d = j_d/ρ_f are measured on their faces, with
// the phase of the face (core::Centering::face(d)); ρ and T at cell centres.
// Two broken variants fail the same check (docs/theory.md §P7): the noise variance
// ×1.1 (noise_scale √1.1), and the RK3 with a single noise per step at the
// same Δt (its O(Δt²) covariance error is resolved at half the stable step).
//
// σ is the batch-means standard error over 200 batches, each many
// decorrelation times of the slowest mode long (see test_llns_equilibrium.cpp,
// whose design and comparison this mirrors; llns_equilibrium_check.hpp holds
// the shared comparison). Constant transport coefficients, scaled from the
// hard-sphere values at T = 1, keep the slowest modes short.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fluctus/analysis/staggered_theory.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/initial_state.hpp"
#include "fluctus/llns/staggered_rk3.hpp"
#include "llns_equilibrium_check.hpp"

using namespace fluctus;

namespace {

struct Case {
  std::array<int, 3> cells;
  std::array<double, 3> length;
  double cfl = 0.5;               // fraction of the stable step
  std::int64_t steps = 0;         // sampled steps
  std::int64_t sample_every = 1;  // steps between snapshots
  std::int64_t batches = 200;
  std::uint32_t seed = 20261214;
  double transport_scale = 0.0;  // > 0: constant η, κ = scale × the hard-sphere values at T = 1
  double noise_scale = 1.0;
  bool single_noise = false;  // the broken RK3 weights (solver only; the theory keeps Donev's)
};

// Runs one equilibrium simulation and compares every mode and pair with the theory.
test::EquilibriumOutcome run(const Case& c) {
  const core::Grid grid(c.cells, c.length);
  core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  llns::LlnsParams p;  // hard-sphere gas, ρ = T = 1, Donev weights
  p.noise_scale = c.noise_scale;
  if (c.single_noise) p.weights = llns::RK3Weights::single_noise();
  if (c.transport_scale > 0) {
    p.gas.eta0 = c.transport_scale * p.gas.eta(1.0);
    p.gas.kappa0 = c.transport_scale * p.gas.kappa(1.0);
    p.gas.hard_sphere = false;
  }
  llns::StaggeredRK3 solver(dec, p);
  solver.set_seed(c.seed);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(c.seed));
  solver.fill_ghosts(U);
  const double dt = c.cfl * solver.stable_dt(U, 1.0);

  analysis::StructureFactorParams sp;
  sp.pairs = test::equilibrium_pairs();
  const std::int64_t snapshots = c.steps / c.sample_every;
  sp.batch_size = snapshots / c.batches;
  analysis::StructureFactor sk(dec, sp);

  core::Field cells = dec.make_field({"T", "vx", "vy", "vz"}, 0);  // T, v̄ per cell
  core::Field faces = dec.make_field({"vx", "vy", "vz"}, 0);       // v_d = j_d/ρ_f on the low d-faces
  std::array<core::Centering, 3> at;
  for (int d = 0; d < 3; ++d) at[d] = solver.centering(llns::kJx + d);
  EXPECT_EQ(at[0], core::Centering::face(0));
  // Equilibrate for 10% of the run, then sample (advance leaves the ghosts filled).
  std::int64_t step = 0;
  for (std::int64_t n = 0; n < c.steps / 10; ++n) solver.advance(U, dt, step++);
  double T_sum = 0.0;  // Σ over snapshots and owned cells of T
  const core::Box& box = dec.local_box();
  for (std::int64_t n = 0; n < c.steps; ++n) {
    solver.advance(U, dt, step++);
    if ((n + 1) % c.sample_every != 0) continue;
    solver.cell_fields(U, cells);
    solver.face_velocities(U, faces);
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j)
        for (int i = 0; i < box.n[0]; ++i) T_sum += cells(0, i, j, k);
    sk.add_snapshot({{"rho", U, llns::kRho},
                     {"vx", faces, 0, at[0]},
                     {"vy", faces, 1, at[1]},
                     {"vz", faces, 2, at[2]},
                     {"T", cells, 0}});
  }

  // The theory about the run's own equilibrium: the mean density M/V (conserved
  // exactly) and the time-averaged mean temperature. The initial state's random
  // totals put them ~0.1% off ρ = T = 1, which shifts every S alike (S_TT ∝ T²,
  // a common-mode bias of ~0.5σ per mode otherwise).
  const std::array<double, 5> totals = llns::conserved_totals(U, dec);
  const double volume = grid.length(0) * grid.length(1) * grid.length(2);
  const double cells_total = static_cast<double>(grid.cells(0)) * grid.cells(1) * grid.cells(2);
  analysis::LinearizedGas gas;
  gas.rho0 = totals[0] / volume;
  gas.T0 = dec.comm().sum(T_sum) / (cells_total * static_cast<double>(sk.snapshots()));
  gas.eta = p.gas.eta(gas.T0);
  gas.kappa = p.gas.kappa(gas.T0);
  std::printf("  mean state: rho - 1 = %.2e, T - 1 = %.2e\n", gas.rho0 - 1.0, gas.T0 - 1.0);
  analysis::SchemeParams tp;
  for (int d = 0; d < 3; ++d) {
    tp.dx[d] = grid.dx(d);
    tp.active[d] = grid.active(d);
  }
  tp.dt = dt;
  tp.weights = analysis::RK3Weights::donev();
  const analysis::StaggeredTheory theory(gas, tp);

  const test::EquilibriumOutcome out =
      test::compare_equilibrium(sk.estimate(), grid, dt, [&](const analysis::Wavevector& k) {
        analysis::Matrix5c C;
        if (theory.mode_kind(k) == analysis::ModeKind::kZeroMode) C.setConstant(std::nan(""));
        else C = theory.primitive_covariance(k);
        return C;
      }, /*cross_imaginary_per_mode=*/true);
  test::print_per_variable(out);
  return out;
}

// The good run, then the two broken variants with fewer steps (they fail by
// far more than 4σ): noise variance ×1.1 at the same Δt; single-noise RK3 at
// `single_cfl` of the stable step, against the Donev-weights theory at that Δt
// (the weights' difference in C grows with Δt; at half the stable step it is
// 1–4% in 2D and 3D, barely resolved).
void expect_pass_and_broken_fail(Case c, double broken_fraction, double single_cfl, double single_fraction) {
  if (const char* env = std::getenv("FLUCTUS_SEED")) c.seed = static_cast<std::uint32_t>(std::atol(env));
  std::printf(" staggered, %d x %d x %d cells, seed %u:\n", c.cells[0], c.cells[1], c.cells[2], c.seed);
  const test::EquilibriumOutcome good = run(c);
  EXPECT_EQ(good.failures, 0) << good.worst;
  EXPECT_GT(good.checks, 0);
  if (std::getenv("FLUCTUS_GOOD_ONLY")) return;
  Case loud = c;
  loud.noise_scale = std::sqrt(1.1);  // every S shifts by 10%
  loud.steps = static_cast<std::int64_t>(c.steps * broken_fraction);
  loud.batches = static_cast<std::int64_t>(c.batches * broken_fraction);  // batches as long as the good run's
  std::printf(" broken: noise variance x1.1, %lld steps\n", static_cast<long long>(loud.steps));
  const test::EquilibriumOutcome broken = run(loud);
  EXPECT_GT(broken.failures, 0) << "noise x sqrt(1.1) passed: the check cannot fail";
  Case single = c;
  single.single_noise = true;
  single.cfl = single_cfl;
  single.steps = static_cast<std::int64_t>(c.steps * single_fraction);
  single.batches = static_cast<std::int64_t>(c.batches * single_fraction);
  std::printf(" broken: single-noise RK3 weights at %.2f of the stable dt, %lld steps\n", single_cfl,
              static_cast<long long>(single.steps));
  const test::EquilibriumOutcome one = run(single);
  EXPECT_GT(one.failures, 0) << "single-noise RK3 passed: the check cannot resolve the weights";
}

}  // namespace

TEST(LlnsStaggeredEquilibrium, OneDimensional) {
  // 32 cells of ΔV = 1 × 100 × 100 (fluctuations of 1%).
  expect_pass_and_broken_fail({.cells = {32, 1, 1}, .length = {32.0, 100.0, 100.0}, .cfl = 0.5,
                               .steps = 400000, .sample_every = 10},
                              0.25, 0.9, 0.25);
}

TEST(LlnsStaggeredEquilibrium, TwoDimensional) {
  // 16 × 16 cells of ΔV = 2 × 2 × 250.
  expect_pass_and_broken_fail({.cells = {16, 16, 1}, .length = {32.0, 32.0, 250.0}, .cfl = 0.5,
                               .steps = 100000, .sample_every = 5, .transport_scale = 10},
                              0.25, 0.9, 0.5);
}

TEST(LlnsStaggeredEquilibrium, ThreeDimensional) {
  // 6³ cells of ΔV = 10³.
  expect_pass_and_broken_fail({.cells = {6, 6, 6}, .length = {60.0, 60.0, 60.0}, .cfl = 0.5,
                               .steps = 120000, .sample_every = 5, .transport_scale = 10},
                              0.25, 0.9, 0.25);
}
