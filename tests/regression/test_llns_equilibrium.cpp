// Periodic equilibrium of the collocated LLNS solver in 1D, 2D and 3D: the
// measured static structure factors S_aa(k) of ρ, v_x, v_y, v_z, T match the
// exact discrete theory of the implemented scheme (analysis::CollocatedTheory,
// an independent derivation from docs/theory.md §3) at every discrete k within
// 4σ, and the cross-correlations S_ab (a ≠ b) match it (≈ 0) within 4σ on
// every |k| shell; a run with the noise amplitude ×1.1 fails the same check
// (docs/theory.md §P7).
//
// σ is the batch-means standard error of the StructureFactor over 200
// batches, each at least five decorrelation times of the slowest mode long, so
// batch means are independent and z is close to normal (t with 199 degrees of
// freedom). The designs keep the expected number of false 4σ exceedances over
// all checks below ~0.1. The number of snapshots and batches is printed with
// every result. In 2D and 3D the transport coefficients are ten times the
// hard-sphere values at T = 1 (constant), so the slowest modes decorrelate in
// a few hundred steps; the 1D case uses the hard-sphere gas itself.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <tuple>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"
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
  double transport_scale = 0.0;  // > 0: constant η, κ = scale × the hard-sphere values at T = 1
  double noise_scale = 1.0;
};

using Outcome = test::EquilibriumOutcome;

// Runs one equilibrium simulation and compares every mode and pair with the theory.
Outcome run(const Case& c) {
  const core::Grid grid(c.cells, c.length);
  core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  llns::LlnsParams p;  // hard-sphere gas, ρ = T = 1, Donev weights
  p.noise_scale = c.noise_scale;
  if (c.transport_scale > 0) {
    p.gas.eta0 = c.transport_scale * p.gas.eta(1.0);
    p.gas.kappa0 = c.transport_scale * p.gas.kappa(1.0);
    p.gas.hard_sphere = false;
  }
  llns::CollocatedRK3 solver(dec, p);
  solver.set_seed(20261214);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(20261214));
  const double dt = c.cfl * solver.stable_dt(U, 1.0);

  // Pairs: the diagonal of the primitive variables and every cross pair.
  analysis::StructureFactorParams sp;
  sp.pairs = test::equilibrium_pairs();
  const std::int64_t snapshots = c.steps / c.sample_every;
  sp.batch_size = snapshots / c.batches;
  analysis::StructureFactor sk(dec, sp);

  core::Field prim = dec.make_field({"rho", "vx", "vy", "vz", "T"}, 0);
  const core::Box& box = dec.local_box();
  // Equilibrate for 10% of the run, then sample.
  std::int64_t step = 0;
  for (std::int64_t n = 0; n < c.steps / 10; ++n) solver.advance(U, dt, step++);
  for (std::int64_t n = 0; n < c.steps; ++n) {
    solver.advance(U, dt, step++);
    if ((n + 1) % c.sample_every != 0) continue;
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j)
        for (int i = 0; i < box.n[0]; ++i) {
          const double r = U(llns::kRho, i, j, k);
          double v2 = 0;
          for (int a = 0; a < 3; ++a) {
            const double v = U(llns::kJx + a, i, j, k) / r;
            prim(1 + a, i, j, k) = v;
            v2 += v * v;
          }
          prim(0, i, j, k) = r;
          prim(4, i, j, k) = (U(llns::kEnergy, i, j, k) / r - 0.5 * v2) / p.gas.cv();
        }
    sk.add_snapshot({{"rho", prim, 0}, {"vx", prim, 1}, {"vy", prim, 2}, {"vz", prim, 3}, {"T", prim, 4}});
  }

  analysis::LinearizedGas gas;
  gas.eta = p.gas.eta(1.0);
  gas.kappa = p.gas.kappa(1.0);
  analysis::SchemeParams tp;
  for (int d = 0; d < 3; ++d) {
    tp.dx[d] = grid.dx(d);
    tp.active[d] = grid.active(d);
  }
  tp.dt = dt;
  tp.weights = analysis::RK3Weights::donev();
  const analysis::CollocatedTheory theory(gas, tp);

  return test::compare_equilibrium(sk.estimate(), grid, dt, [&](const analysis::Wavevector& k) {
    // NaN where the mode has no stationary state (k = 0; ρρ of a frozen kΔx = π density mode).
    analysis::Matrix5c C;
    if (theory.mode_kind(k) == analysis::ModeKind::kZeroMode) C.setConstant(std::nan(""));
    else C = theory.primitive_covariance(k);
    return C;
  });
}

void expect_pass_and_broken_fail(Case c) {
  const Outcome good = run(c);
  EXPECT_EQ(good.failures, 0) << good.worst;
  EXPECT_GT(good.checks, 0);
  c.noise_scale = 1.1;  // noise ×1.1: every S shifts by 21%
  const Outcome broken = run(c);
  EXPECT_GT(broken.failures, 0) << "the broken variant passed: the check cannot fail";
}

}  // namespace

TEST(LlnsEquilibrium, OneDimensional) {
  // 32 cells of ΔV = 1 × 100 × 100 (fluctuations of 1%).
  expect_pass_and_broken_fail({.cells = {32, 1, 1}, .length = {32.0, 100.0, 100.0}, .cfl = 0.5,
                               .steps = 400000, .sample_every = 10});
}

TEST(LlnsEquilibrium, TwoDimensional) {
  // 16 × 16 cells of ΔV = 2 × 2 × 250.
  expect_pass_and_broken_fail({.cells = {16, 16, 1}, .length = {32.0, 32.0, 250.0}, .cfl = 0.5,
                               .steps = 100000, .sample_every = 5, .transport_scale = 10});
}

TEST(LlnsEquilibrium, ThreeDimensional) {
  // 6³ cells of ΔV = 10³.
  expect_pass_and_broken_fail({.cells = {6, 6, 6}, .length = {60.0, 60.0, 60.0}, .cfl = 0.5,
                               .steps = 120000, .sample_every = 5, .transport_scale = 10});
}
