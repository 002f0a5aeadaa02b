// Regression tests of the walls of the collocated LLNS solver (docs/theory.md §2.1).
//
// Equilibrium next to walls: a 1D column of 32 cells along x with walls at
// both ends (grid.periodic = {false, true, true}), ΔV = 10⁴ (fluctuations ~1%),
// constant transport (η = 0.5, κ = 1), ρ0 = T0 = 1, equilibrium initial
// state. The per-cell variances of ρ, v_x, v_y, T are measured in batches;
// per batch, each cell's variance is divided by the mean variance of the bulk
// cells 8..23 of the same batch (same Δt, so the finite-Δt error cancels), and
// the batch means of that ratio give its mean and σ. Pass: every cell's ratio
// is 1 within 4σ. The bulk itself is checked against docs/theory.md §P2.5 within
// 4σ + 2% (the O(Δt²) error of the scheme at this step). Broken variant: the
// wall noise without its √2 must fail the same check.
//
// Closed box: mass to round-off, and energy with adiabatic resting walls.
// Deterministic: Couette flow between walls at ±u_w reaches the linear
// profile with shear stress η 2u_w/L; Fourier flow between isothermal walls at
// T_lo, T_hi reaches the linear T profile with flux κ ΔT/L, both within 1%.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/boundary.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/gas.hpp"
#include "fluctus/llns/initial_state.hpp"

using namespace fluctus;

namespace {

constexpr int kCells = 32;
constexpr double kDx = 1.0;
constexpr double kArea = 1e4;  // transverse area: ΔV = 10⁴
constexpr double kEta = 0.5, kKappa = 1.0;
constexpr int kVars = 4;  // ρ, v_x, v_y, T
const char* const kVarNames[kVars] = {"rho", "vx", "vy", "T"};

#ifdef NDEBUG
constexpr int kBatches = 40, kBatchSteps = 10000;
#else
constexpr int kBatches = 4, kBatchSteps = 1000;  // Debug: a smoke run, criteria not applied
#endif
constexpr int kSampleEvery = 2;

llns::IdealGas constant_gas() {
  llns::IdealGas g;
  g.hard_sphere = false;
  g.eta0 = kEta;
  g.kappa0 = kKappa;
  return g;
}

llns::Boundaries walls_x(llns::BoundaryKind kind) {
  llns::Boundaries b{};
  b[0][0].kind = b[0][1].kind = kind;
  return b;
}

/// Per cell and variable: the mean over batches of var_cell/var_bulk and its σ.
struct Variances {
  std::array<std::vector<double>, kVars> ratio, sigma;
  std::array<double, kVars> bulk{}, bulk_sigma{};  ///< bulk variance (absolute) and σ
  int batches = 0, samples = 0;
  double dt = 0, seconds = 0;
};

Variances run_equilibrium(llns::BoundaryKind kind, bool correction, std::uint32_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  const double side = std::sqrt(kArea);
  const core::Grid grid({kCells, 1, 1}, {kCells * kDx, side, side});
  const core::Decomposition dec(grid, core::Comm::world(), {false, true, true});
  llns::LlnsParams p;
  p.gas = constant_gas();
  p.boundaries = walls_x(kind);
  p.wall_noise_correction = correction;
  llns::CollocatedRK3 solver(dec, p);
  solver.set_seed(seed);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(seed + 1));
  Variances out;
  out.dt = solver.stable_dt(U, 0.25);
  const double cv = p.gas.cv();
  std::int64_t step = 0;
  for (int n = 0; n < kBatchSteps / 5; ++n) solver.advance(U, out.dt, step++);  // warm-up
  std::array<std::vector<std::vector<double>>, kVars> batch_ratio;
  std::array<std::vector<double>, kVars> batch_bulk;
  for (int b = 0; b < kBatches; ++b) {
    std::array<std::vector<double>, kVars> s1, s2;
    for (int v = 0; v < kVars; ++v) s1[v].assign(kCells, 0.0), s2[v].assign(kCells, 0.0);
    int ns = 0;
    for (int n = 0; n < kBatchSteps; ++n) {
      solver.advance(U, out.dt, step++);
      if (n % kSampleEvery) continue;
      ++ns;
      for (int i = 0; i < kCells; ++i) {
        const double r = U(llns::kRho, i, 0, 0), vx = U(llns::kJx, i, 0, 0) / r, vy = U(llns::kJy, i, 0, 0) / r,
                     vz = U(llns::kJz, i, 0, 0) / r;
        const double T = (U(llns::kEnergy, i, 0, 0) / r - 0.5 * (vx * vx + vy * vy + vz * vz)) / cv;
        const double x[kVars] = {r, vx, vy, T};
        for (int v = 0; v < kVars; ++v) s1[v][i] += x[v], s2[v][i] += x[v] * x[v];
      }
    }
    for (int v = 0; v < kVars; ++v) {
      std::vector<double> var(kCells);
      double bulk = 0;
      for (int i = 0; i < kCells; ++i) {
        const double m = s1[v][i] / ns;
        var[i] = s2[v][i] / ns - m * m;
        if (i >= 8 && i < 24) bulk += var[i] / 16;
      }
      for (double& x : var) x /= bulk;
      batch_ratio[v].push_back(var);
      batch_bulk[v].push_back(bulk);
    }
    out.samples += ns;
  }
  out.batches = kBatches;
  auto mean_sigma = [](const std::vector<double>& x, double& mean, double& sigma) {
    const double n = static_cast<double>(x.size());
    mean = 0;
    for (double a : x) mean += a / n;
    double var = 0;
    for (double a : x) var += (a - mean) * (a - mean) / (n - 1);
    sigma = std::sqrt(var / n);
  };
  for (int v = 0; v < kVars; ++v) {
    out.ratio[v].assign(kCells, 0.0);
    out.sigma[v].assign(kCells, 0.0);
    for (int i = 0; i < kCells; ++i) {
      std::vector<double> x;
      for (int b = 0; b < kBatches; ++b) x.push_back(batch_ratio[v][static_cast<std::size_t>(b)][i]);
      mean_sigma(x, out.ratio[v][i], out.sigma[v][i]);
    }
    mean_sigma(batch_bulk[v], out.bulk[v], out.bulk_sigma[v]);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

/// Largest |ratio − 1|/σ over cells of variable v (and where).
double worst_deviation(const Variances& s, int v, int& where) {
  double worst = 0;
  for (int i = 0; i < kCells; ++i) {
    const double z = std::abs(s.ratio[v][i] - 1) / s.sigma[v][i];
    if (z > worst) worst = z, where = i;
  }
  return worst;
}

void report(const char* name, const Variances& s) {
  std::printf("%s: %d batches x %d steps of dt %.4g (%d samples), %.1f s\n", name, s.batches, kBatchSteps, s.dt,
              s.samples, s.seconds);
  const double dV = kDx * kArea;
  const double theory[kVars] = {1.0 / dV, 1.0 / dV, 1.0 / dV, 1.0 / (1.5 * dV)};  // open-system values
  for (int v = 0; v < kVars; ++v) {
    int where = 0;
    const double z = worst_deviation(s, v, where);
    std::printf("  %-3s bulk var/theory %.4f +- %.4f | wall cells var/bulk %.4f +- %.4f, %.4f +- %.4f | "
                "next %.4f, %.4f | worst cell %d at %.1f sigma\n",
                kVarNames[v], s.bulk[v] / theory[v], s.bulk_sigma[v] / theory[v], s.ratio[v][0], s.sigma[v][0],
                s.ratio[v][kCells - 1], s.sigma[v][kCells - 1], s.ratio[v][1], s.ratio[v][kCells - 2], where, z);
  }
}

/// Every cell matches the bulk within 4σ, and the bulk matches docs/theory.md §P2.5.
[[maybe_unused]] bool matches_bulk(const Variances& s) {
  bool ok = true;
  for (int v = 0; v < kVars; ++v) {
    int where = 0;
    if (worst_deviation(s, v, where) >= 4.0) ok = false;
  }
  return ok;
}

/// The bulk variances of docs/theory.md §P2.5 with the conserved totals of the
/// closed column: a conserved total removes one of the kCells modes, so the
/// per-cell variance is (1 − 1/N) of the open value (mass always; j_y with
/// slip walls; energy, and so nearly T, with adiabatic walls).
void expect_equilibrium(const Variances& s, bool slip, bool adiabatic) {
#ifdef NDEBUG
  const double dV = kDx * kArea, c = 1.0 - 1.0 / kCells;
  const double theory[kVars] = {c / dV, 1.0 / dV, (slip ? c : 1.0) / dV, (adiabatic ? c : 1.0) / (1.5 * dV)};
  for (int v = 0; v < kVars; ++v) {
    int where = 0;
    EXPECT_LT(worst_deviation(s, v, where), 4.0) << kVarNames[v] << " in cell " << where;
    // A sanity bound, not the test: the +0.02 allows the scheme's finite-Δt
    // correction to the continuum variance (≲ 1% at this dt in the periodic
    // exact theory); the statistical check is wall cells against the bulk above.
    EXPECT_NEAR(s.bulk[v] / theory[v], 1.0, 4 * s.bulk_sigma[v] / theory[v] + 0.02) << kVarNames[v];
  }
#else
  (void)s, (void)slip, (void)adiabatic;
#endif
}

}  // namespace

TEST(LlnsWalls, EquilibriumNoSlipIsothermal) {
  const Variances s = run_equilibrium(llns::BoundaryKind::kNoSlipIsothermal, true, 11);
  report("no-slip isothermal", s);
  expect_equilibrium(s, false, false);
}

TEST(LlnsWalls, EquilibriumNoSlipAdiabatic) {
  const Variances s = run_equilibrium(llns::BoundaryKind::kNoSlipAdiabatic, true, 12);
  report("no-slip adiabatic", s);
  expect_equilibrium(s, false, true);
}

TEST(LlnsWalls, EquilibriumSlipAdiabatic) {
  const Variances s = run_equilibrium(llns::BoundaryKind::kSlipAdiabatic, true, 13);
  report("slip adiabatic", s);
  expect_equilibrium(s, true, true);
}

TEST(LlnsWalls, BrokenWallNoiseFails) {
  const Variances s = run_equilibrium(llns::BoundaryKind::kNoSlipIsothermal, false, 11);
  report("broken: no-slip isothermal without the wall sqrt2", s);
#ifdef NDEBUG
  EXPECT_FALSE(matches_bulk(s));
#endif
}

namespace {

/// A deterministic or noisy column between walls, for the closed-box and flow tests.
struct Column {
  core::Grid grid;
  core::Decomposition dec;
  llns::LlnsParams params;
  llns::CollocatedRK3 solver;
  core::Field U;
  Column(int cells, double dx, const llns::LlnsParams& p)
      : grid({cells, 1, 1}, {cells * dx, std::sqrt(kArea), std::sqrt(kArea)}),
        dec(grid, core::Comm::world(), {false, true, true}),
        params(p),
        solver(dec, p),
        U(solver.make_state()) {}
  [[nodiscard]] double T(int i) const {
    const double r = U(llns::kRho, i, 0, 0);
    const double j2 = U(llns::kJx, i, 0, 0) * U(llns::kJx, i, 0, 0) + U(llns::kJy, i, 0, 0) * U(llns::kJy, i, 0, 0) +
                      U(llns::kJz, i, 0, 0) * U(llns::kJz, i, 0, 0);
    return (U(llns::kEnergy, i, 0, 0) / r - 0.5 * j2 / (r * r)) / params.gas.cv();
  }
};

/// Largest relative drift of total mass and energy over `steps` noisy steps.
std::array<double, 2> closed_box_drift(llns::BoundaryKind kind, int steps) {
  llns::LlnsParams p;  // hard-sphere gas, noise on
  p.boundaries = walls_x(kind);
  Column c(kCells, 10.0, p);
  c.solver.set_seed(3);
  llns::initialise_state(c.U, c.dec, p.gas, llns::ContinuumInit{}, core::Rng(4));
  const auto start = llns::conserved_totals(c.U, c.dec);
  const double dt = c.solver.stable_dt(c.U, 0.5);
  std::array<double, 2> drift{};
  for (int n = 0; n < steps; ++n) {
    c.solver.advance(c.U, dt, n);
    const auto now = llns::conserved_totals(c.U, c.dec);
    drift[0] = std::max(drift[0], std::abs(now[llns::kRho] / start[llns::kRho] - 1));
    drift[1] = std::max(drift[1], std::abs(now[llns::kEnergy] / start[llns::kEnergy] - 1));
  }
  return drift;
}

}  // namespace

// Mass is conserved to round-off in a closed box (no mass flux through a wall
// face by construction); energy too with adiabatic resting walls; with
// isothermal walls energy is exchanged with the walls (the criterion fails).
TEST(LlnsWalls, ClosedBoxConservation) {
  const int steps = 2000;
  const auto a = closed_box_drift(llns::BoundaryKind::kNoSlipAdiabatic, steps);
  const auto s = closed_box_drift(llns::BoundaryKind::kSlipAdiabatic, steps);
  const auto i = closed_box_drift(llns::BoundaryKind::kNoSlipIsothermal, steps);
  std::printf("closed box, %d noisy steps: drift mass/energy: no-slip adiabatic %.2e/%.2e, slip adiabatic "
              "%.2e/%.2e, no-slip isothermal %.2e/%.2e\n",
              steps, a[0], a[1], s[0], s[1], i[0], i[1]);
  EXPECT_LT(a[0], 1e-13);
  EXPECT_LT(a[1], 1e-13);
  EXPECT_LT(s[0], 1e-13);
  EXPECT_LT(s[1], 1e-13);
  EXPECT_LT(i[0], 1e-13);
  EXPECT_GT(i[1], 1e-13);  // the broken variant: an isothermal wall is not closed for energy
}

// Couette flow: walls at x = 0, L moving at ∓u_w along y, deterministic,
// constant transport; the steady v_y(x) is linear through the cell centres,
// v_y = u_w (2x/L − 1), and the wall shear stress (the j_y flux through the
// wall faces, from the flux register) is −η 2u_w/L; both within 1%. η × 1.1
// in the theory must fail the stress check.
TEST(LlnsWalls, CouetteFlow) {
  const int n = 16;
  const double dx = 1.0, L = n * dx, uw = 0.01;
  llns::LlnsParams p;
  p.gas = constant_gas();
  p.noise = false;
  p.boundaries = walls_x(llns::BoundaryKind::kNoSlipIsothermal);
  p.boundaries[0][0].velocity = {0, -uw, 0};
  p.boundaries[0][1].velocity = {0, uw, 0};
  Column c(n, dx, p);
  llns::ContinuumInit init;
  init.kind = "uniform";
  llns::initialise_state(c.U, c.dec, p.gas, init, core::Rng(1));
  c.solver.flux_register().set_faces(core::FaceSet::single(c.dec.grid(), {0, {0, 0, 0}}));
  const double dt = c.solver.stable_dt(c.U, 0.5);
  const int steps = static_cast<int>(8 * L * L / kEta / dt);  // 8 viscous times L²/ν
  for (int s = 0; s < steps; ++s) c.solver.advance(c.U, dt, s);
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const double x = (i + 0.5) * dx, v = c.U(llns::kJy, i, 0, 0) / c.U(llns::kRho, i, 0, 0);
    worst = std::max(worst, std::abs(v - uw * (2 * x / L - 1)) / uw);
  }
  const double stress = c.solver.flux_register().flux(0, llns::kJy) / dt;  // momentum flux through the low wall
  const double theory = -kEta * 2 * uw / L;
  std::printf("Couette: %d steps of dt %.3g: max |v_y - linear|/u_w = %.2e; wall j_y flux %.6e vs -eta 2u_w/L = %.6e "
              "(ratio %.5f)\n",
              steps, dt, worst, stress, theory, stress / theory);
  EXPECT_LT(worst, 0.01);
  EXPECT_NEAR(stress / theory, 1.0, 0.01);
  EXPECT_GT(std::abs(stress / (1.1 * theory) - 1.0), 0.01);  // η × 1.1 fails
}

// Fourier flow: adiabatic-free, resting isothermal walls at T_lo = 0.95 and
// T_hi = 1.05; the steady T(x) is linear through the cell centres with the
// wall values at the walls, and the energy flux through the wall is −κ ΔT/L,
// both within 1% (of ΔT). κ × 1.1 must fail the flux check.
TEST(LlnsWalls, FourierHeatFlow) {
  const int n = 16;
  const double dx = 1.0, L = n * dx, Tlo = 0.95, Thi = 1.05;
  llns::LlnsParams p;
  p.gas = constant_gas();
  p.noise = false;
  p.boundaries = walls_x(llns::BoundaryKind::kNoSlipIsothermal);
  p.boundaries[0][0].temperature = Tlo;
  p.boundaries[0][1].temperature = Thi;
  Column c(n, dx, p);
  llns::ContinuumInit init;
  init.kind = "uniform";
  llns::initialise_state(c.U, c.dec, p.gas, init, core::Rng(1));
  c.solver.flux_register().set_faces(core::FaceSet::single(c.dec.grid(), {0, {0, 0, 0}}));
  const double dt = c.solver.stable_dt(c.U, 0.5);
  const double DT = kKappa / (p.gas.cp() * 1.0);
  const int steps = static_cast<int>(8 * L * L / DT / dt);
  for (int s = 0; s < steps; ++s) c.solver.advance(c.U, dt, s);
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const double x = (i + 0.5) * dx;
    worst = std::max(worst, std::abs(c.T(i) - (Tlo + (Thi - Tlo) * x / L)) / (Thi - Tlo));
  }
  const double flux = c.solver.flux_register().flux(0, llns::kEnergy) / dt;
  const double theory = -kKappa * (Thi - Tlo) / L;
  std::printf("Fourier: %d steps of dt %.3g: max |T - linear|/dT = %.2e; wall energy flux %.6e vs -kappa dT/L = %.6e "
              "(ratio %.5f)\n",
              steps, dt, worst, flux, theory, flux / theory);
  EXPECT_LT(worst, 0.01);
  EXPECT_NEAR(flux / theory, 1.0, 0.01);
  EXPECT_GT(std::abs(flux / (1.1 * theory) - 1.0), 0.01);  // κ × 1.1 fails
}
