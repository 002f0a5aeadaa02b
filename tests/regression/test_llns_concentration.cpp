// The passive concentration of the collocated LLNS solver (docs/theory.md §P6,
// docs/theory.md §2.2): the species mass ΔV Σ ρc is conserved to round-off
// (periodic box with noise; closed box with no-flux walls), and in a periodic
// equilibrium the measured S_cc(k) matches, at every discrete k within 4σ, the
// exact stationary covariance of the RK3 applied to the linearised equation
// for c, which decouples from the flow at rest: ∂t δc = χ Lap δc + ∇·(σ W),
// σ² = 2χ m c(1 − c)/ρ, so S_cc → m c(1 − c)/ρ as Δt → 0. A run with the
// noise ×1.1 fails the same check (docs/theory.md §P7).
//
// σ is the batch-means standard error of the StructureFactor over 200 batches,
// each several decorrelation times 1/(χ k_min²) of the slowest mode long.
//
// Giant fluctuations under an imposed gradient (docs/theory.md §P6), for both
// schemes (ctest label `long`), and the staggered scheme's couplings of δc to
// the flow that its prediction uses (docs/theory.md §2.2).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "fluctus/analysis/linear_stochastic_rk3.hpp"
#include "fluctus/analysis/staggered_theory.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"
#include "fluctus/llns/staggered_rk3.hpp"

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

// The solver of either scheme; the one place the tests below choose it.
std::unique_ptr<llns::Solver> make_solver(const core::Decomposition& dec, const llns::LlnsParams& p, bool staggered) {
  if (staggered) return std::make_unique<llns::StaggeredRK3>(dec, p);
  return std::make_unique<llns::CollocatedRK3>(dec, p);
}

struct Outcome {
  int checks = 0;
  int failures = 0;
  double max_z = 0;
  double rms_z = 0;
};

// 1D periodic equilibrium at c = c0: S_cc(k) per mode against the RK3 theory.
// Both schemes carry ρc at cells with the same compact Fick flux and face
// noise (docs/theory.md §2.2, §4), so the scalar theory is the same.
Outcome equilibrium(double noise_scale, bool staggered = false) {
  const int n = 32;
  const core::Grid grid({n, 1, 1}, {32.0, 100.0, 100.0});
  core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  const double chi = 1.0, c0 = 0.5;
  llns::LlnsParams p = concentration_params(chi);
  p.noise_scale = noise_scale;
  const std::unique_ptr<llns::Solver> solver_ptr = make_solver(dec, p, staggered);
  llns::Solver& solver = *solver_ptr;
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
  std::printf("  %s, noise x%.2f, dt = %.4g: %d modes, %lld snapshots in %lld batches: %d beyond 4 sigma, max z = %.2f, rms z = %.2f\n",
              staggered ? "staggered" : "collocated", noise_scale, dt, out.checks, static_cast<long long>(est.snapshots()),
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

TEST(LlnsConcentration, StaggeredEquilibriumStructureFactor) {
  const Outcome good = equilibrium(1.0, true);
  EXPECT_EQ(good.failures, 0);
  EXPECT_GT(good.checks, 10);
  const Outcome broken = equilibrium(1.1, true);
  EXPECT_GT(broken.failures, 0) << "the broken variant passed: the check cannot fail";
}

namespace {

// Giant fluctuations (docs/theory.md §P6, docs/theory.md §2.2 and §4). Slip walls in
// y hold c = c_lo, c_hi (the steady profile c̄ is linear, ∇c̄ = G = (c_hi −
// c_lo)/L_y), x periodic; S_cc of the y-summed c at k = (k_x, 0) ⟂ ∇c̄. With
// free-slip walls and Dirichlet c the linearised problem separates in the sine
// modes of v_y and δc, so each is a bulk mode of k_n² = k_x² + k_y,n² with
// sin²θ = k_x²/k_n² and S_n − S_eq = k_B T G² a_n sin²θ/(ρ χ (χ + ν) k_n⁴); the y
// sum projects onto the odd n with weights w_n (Σ w_n = 1). The prediction uses
// the discrete symbols k̃ = 2 sin(kΔx/2)/Δx and the discrete sine modes
// sin(nπ(j + ½)/N_y) of the odd ghosts of δc, w_n = 2/(N_y² sin²(nπ/2N_y)).
// Collocated: v_y shares the cells of δc, a_n = 1. Staggered: v_y lives on the
// y-faces (modes sin(nπ j_f/N_y), zero on the wall faces) and the advective
// flux c_f j_y advects c̄ with the mean of the two face velocities of a cell,
// a_n = cos²(nπ/2N_y); the MAC projection and the viscous symbol use the same
// k̃. For the staggered scheme the prediction checked is the exact linear
// theory of the RK3 step (analysis::StaggeredTheory's compressible (ρ, j, E)
// with δc appended, staggered_mode_excess()); the formula above is its Δt → 0,
// incompressible limit and is printed beside it.
struct GiantSetup {
  bool staggered = false;
  int nx = 64, ny = 64;
  double chi = 0.2;              // χ (length²/time)
  double nu = 0.5;               // ν = η = κ of the prediction (ρ = 1)
  double solver_nu_scale = 1.0;  // ≠ 1: the broken variant, the solver's η and κ × this, the prediction's not
  std::int64_t steps = 100000, every = 5;
  int batches = 20, max_mode = 8;
};

struct GiantMode {
  double k = 0, excess = 0, se = 0, predicted = 0, formula = 0, bulk = 0;
};

// S_cc − S_eq of the bulk mode (k_x, k_y) of the staggered scheme at Δt (Δx =
// Δy = 1, ρ0 = T0 = 1): the generator and noise of (ρ, j, E) from
// analysis::StaggeredTheory, and the linearised δc = (δ(ρc) − c̄ δρ)/ρ0 of the
// staggered fluxes about c̄ = c_lo + G y: the advective c_f j_y leaves
// −G (j_y,low + j_y,high)/2 (symbol −G cos(k_y/2)), the Fick flux ρ_f χ ∇c
// leaves χ G D(δρ_f) (symbol i χ G sin k_y) and χ times the compact Laplacian.
// δc gets no noise of its own: its noise is independent of the flow and adds
// S_eq, so the δc variance of this system is the excess alone.
double staggered_mode_excess(const analysis::StaggeredTheory& theory, double kx, double ky, double grad,
                             double chi) {
  const analysis::Wavevector k{kx, ky, 0.0};
  Eigen::MatrixXcd L = Eigen::MatrixXcd::Zero(6, 6);
  L.topLeftCorner(5, 5) = theory.generator(k);
  const Eigen::MatrixXcd B5 = theory.noise_matrix(k);
  Eigen::MatrixXcd B = Eigen::MatrixXcd::Zero(6, B5.cols());
  B.topRows(5) = B5;
  const double sx = std::sin(0.5 * kx), sy = std::sin(0.5 * ky);
  L(5, 5) = -chi * 4 * (sx * sx + sy * sy);
  L(5, llns::kJy) = -grad * std::cos(0.5 * ky);
  L(5, llns::kRho) = std::complex<double>(0.0, chi * grad * std::sin(ky));
  const analysis::LinearStochasticRK3 rk(L, B, theory.params().dt, theory.params().weights);
  return rk.stationary_covariance()(5, 5).real();
}

constexpr double kCLo = 0.1, kCHi = 0.9;  // the wall concentrations below and above

// Slip adiabatic walls in y holding c = kCLo below and kCHi above, x and z
// periodic, constant η = κ (length²/time at ρ = 1) and χ.
llns::LlnsParams gradient_params(double chi, double eta) {
  llns::LlnsParams p = concentration_params(chi);
  p.gas.hard_sphere = false;
  p.gas.eta0 = eta;
  p.gas.kappa0 = eta;
  for (int side = 0; side < 2; ++side) {
    p.boundaries[1][side].kind = llns::BoundaryKind::kSlipAdiabatic;
    p.boundaries[1][side].concentration = side ? kCHi : kCLo;
  }
  return p;
}

// Sets ρc = ρ c̄ with the exact steady profile c̄_j, linear through the wall
// values on the wall faces (the compact Fick flux is then the same χ∇c̄ on
// every face, wall faces included); returns c̄ per global row.
std::vector<double> set_linear_profile(core::Field& U, const core::Decomposition& dec) {
  const int ny = dec.grid().cells(1);
  std::vector<double> cbar(ny);
  for (int j = 0; j < ny; ++j) cbar[j] = kCLo + (kCHi - kCLo) * (j + 0.5) / ny;
  const core::Box& box = dec.local_box();
  for (int j = 0; j < box.n[1]; ++j)
    for (int i = 0; i < box.n[0]; ++i) U(llns::kRhoC, i, j, 0) = U(llns::kRho, i, j, 0) * cbar[box.lo[1] + j];
  return cbar;
}

std::vector<GiantMode> giant(const GiantSetup& setup) {
  const int nx = setup.nx, ny = setup.ny;
  const core::Grid grid({nx, ny, 1}, {double(nx), double(ny), 1000.0});
  core::Decomposition dec(grid, core::Comm::world(), {true, false, true});
  const llns::LlnsParams p = gradient_params(setup.chi, setup.nu * setup.solver_nu_scale);
  const std::unique_ptr<llns::Solver> solver_ptr = make_solver(dec, p, setup.staggered);
  llns::Solver& solver = *solver_ptr;
  solver.set_seed(kSeed);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(kSeed));
  const std::vector<double> cbar = set_linear_profile(U, dec);
  const double dt = 0.5 * solver.stable_dt(U, 1.0);
  const double dV = grid.cell_volume(), V = dV * nx * ny;
  const int max_mode = setup.max_mode, batches = setup.batches;
  const std::int64_t steps = setup.steps, every = setup.every;
  std::vector<double> sum(max_mode + 1, 0.0), bsum(max_mode + 1, 0.0), bsum2(max_mode + 1, 0.0);
  const std::int64_t per_batch = steps / every / batches;
  std::int64_t in_batch = 0, step = 0;
  for (std::int64_t s = 0; s < steps / 5; ++s) solver.advance(U, dt, step++);
  std::vector<double> colsum(nx);
  for (std::int64_t s = 0; s < steps; ++s) {
    solver.advance(U, dt, step++);
    if ((s + 1) % every != 0) continue;
    for (int i = 0; i < nx; ++i) {
      colsum[i] = 0;
      for (int j = 0; j < ny; ++j) colsum[i] += U(llns::kRhoC, i, j, 0) / U(llns::kRho, i, j, 0);
    }
    for (int m = 1; m <= max_mode; ++m) {
      double re = 0, im = 0;
      for (int i = 0; i < nx; ++i) {
        const double ph = 2 * M_PI * m * (i + 0.5) / nx;
        re += colsum[i] * std::cos(ph);
        im -= colsum[i] * std::sin(ph);
      }
      sum[m] += dV * dV / V * (re * re + im * im);
    }
    if (++in_batch == per_batch) {
      for (int m = 1; m <= max_mode; ++m) {
        const double b = sum[m] / static_cast<double>(per_batch);
        bsum[m] += b;
        bsum2[m] += b * b;
        sum[m] = 0;
      }
      in_batch = 0;
    }
  }
  double s_eq = 0;  // the y-sum of independent cells: the mean of m c̄(1 − c̄)/ρ, ρ = 1
  for (int j = 0; j < ny; ++j) s_eq += p.gas.mass * cbar[j] * (1 - cbar[j]) / ny;
  const double chi = setup.chi, nu = setup.nu, grad = (kCHi - kCLo) / ny, T = 1.0, rho = 1.0;
  const double amp = T * grad * grad / (rho * chi * (chi + nu));
  analysis::LinearizedGas gas;  // ρ0 = T0 = m = k_B = 1, as the solver's state
  gas.eta = nu;
  gas.kappa = nu;
  analysis::SchemeParams tp;
  tp.active = {true, true, false};
  tp.dt = dt;
  tp.weights = analysis::RK3Weights::donev();
  const analysis::StaggeredTheory theory(gas, tp);
  std::vector<GiantMode> out;
  for (int m = 1; m <= max_mode; ++m) {
    GiantMode g;
    const double mean = bsum[m] / batches, var = (bsum2[m] / batches - mean * mean) / (batches - 1);
    g.k = 2 * M_PI * m / nx;
    const double kx = 2 * std::sin(0.5 * g.k);
    double exact = 0;
    for (int n = 1; n <= ny; n += 2) {
      const double sn = std::sin(n * M_PI / (2.0 * ny)), ky = 2 * sn, k2 = kx * kx + ky * ky;
      const double w = 2.0 / (ny * ny * sn * sn);
      const double cn = setup.staggered ? std::cos(n * M_PI / (2.0 * ny)) : 1.0;
      g.formula += w * amp * cn * cn * (kx * kx / k2) / (k2 * k2);
      if (setup.staggered) exact += w * staggered_mode_excess(theory, g.k, n * M_PI / ny, grad, chi);
    }
    g.predicted = setup.staggered ? exact : g.formula;
    g.bulk = amp / (kx * kx * kx * kx);
    g.excess = mean - s_eq;
    g.se = std::sqrt(var);
    out.push_back(g);
    std::printf("  k = %.4f (kL = %.1f): S - S_eq = %.5g +- %.3g; prediction %.5g (z %.2f), bulk k^-4 law %.5g", g.k,
                g.k * ny, g.excess, g.se, g.predicted, (g.excess - g.predicted) / g.se, g.bulk);
    if (setup.staggered)
      std::printf("; incompressible dt -> 0 formula %.5g (%+.2g)", g.formula, g.formula / g.predicted - 1);
    std::printf("\n");
  }
  std::printf("  %s, S_eq = %.4f, dt = %.4g, %lld snapshots in %d batches%s\n",
              setup.staggered ? "staggered" : "collocated", s_eq, dt, static_cast<long long>(steps / every), batches,
              setup.solver_nu_scale != 1.0 ? " (BROKEN VARIANT: the solver's nu differs from the prediction's)" : "");
  return out;
}

// Weighted least-squares slope of ln y against ln k (σ of ln y: se/y) and its standard error.
std::pair<double, double> log_slope(const std::vector<GiantMode>& m, bool predicted) {
  double sw = 0, sx = 0, sy = 0;
  std::vector<double> x, y, w;
  for (const GiantMode& g : m) {
    x.push_back(std::log(g.k));
    y.push_back(std::log(predicted ? g.predicted : g.excess));
    const double sl = g.se / g.predicted;
    w.push_back(1 / (sl * sl));
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    sw += w[i];
    sx += w[i] * x[i];
    sy += w[i] * y[i];
  }
  const double xm = sx / sw, ym = sy / sw;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxx += w[i] * (x[i] - xm) * (x[i] - xm);
    sxy += w[i] * (x[i] - xm) * (y[i] - ym);
  }
  return {sxy / sxx, 1 / std::sqrt(sxx)};
}

// 64², χ = 0.2, ν = 0.5, c from 0.1 to 0.9 across L_y = 64, 20 batches. Short
// runs while developing: FLUCTUS_GIANT_STEPS (default 100000 measured steps).
// The broken variant: FLUCTUS_GIANT_SOLVER_NU = 2 runs the solver with η and
// κ doubled against the prediction for the nominal ν (the checks must fail).
void check_giant(bool staggered) {
  GiantSetup setup;
  setup.staggered = staggered;
  if (const char* env = std::getenv("FLUCTUS_GIANT_STEPS")) setup.steps = std::atoll(env);
  if (const char* env = std::getenv("FLUCTUS_GIANT_SOLVER_NU")) setup.solver_nu_scale = std::atof(env);
  const std::vector<GiantMode> all = giant(setup);
  // The checked range: modes 2-4 (kL = 13-25, the excess 0.2-3 S_eq and > 3σ);
  // mode 1 (kL = 6) relaxes in about a batch, modes ≥ 5 are below 0.1 S_eq.
  const std::vector<GiantMode> used(all.begin() + 1, all.begin() + 4);
  double sw = 0, sr = 0;
  for (const GiantMode& g : used) {
    const double r = g.excess / g.predicted, sr_ = g.se / g.predicted;
    sw += 1 / (sr_ * sr_);
    sr += r / (sr_ * sr_);
  }
  const double A = sr / sw, sA = 1 / std::sqrt(sw);
  const auto [slope, s_slope] = log_slope(used, false);
  const auto [slope_th, unused] = log_slope(used, true);
  (void)unused;
  std::printf("  amplitude (S - S_eq)/prediction = %.3f +- %.3f; slope of ln(S - S_eq) vs ln k = %.2f +- %.2f "
              "(prediction %.2f, bulk -4)\n", A, sA, slope, s_slope, slope_th);
  EXPECT_LT(std::abs(A - 1), 4 * sA);
  EXPECT_LT(std::abs(A - 1), 0.2);
  EXPECT_GT(A / sA, 4) << "no giant fluctuations: S = S_eq would pass";
  EXPECT_LT(std::abs(slope - slope_th), 4 * s_slope);
  EXPECT_LT(std::abs(slope + 4), 4 * s_slope);
}

// The two couplings of δc to the flow that staggered_mode_excess() puts in L,
// measured on llns::StaggeredRK3 itself (noise off, 4 × 32 cells, the walls of
// gradient_params()): a y-face sine mode of j_y, ε sin(nπ j_f/N_y), or a cell
// cosine mode of ρ (even ghosts), ε cos(nπ(j + ½)/N_y), on top of c̄, one RK3
// step of Δt = 10⁻⁵; returns the projection of δc/Δt on the cell sine mode
// sin(nπ(j + ½)/N_y) over G ε. The linear theory says −cos(nπ/2N_y) (velocity)
// and −χ sin(nπ/N_y) (density), up to O(Δt) and O(ε).
double staggered_coupling(int n, bool density) {
  const int nx = 4, ny = 32;
  const core::Grid grid({nx, ny, 1}, {double(nx), double(ny), 1000.0});
  core::Decomposition dec(grid, core::Comm::world(), {true, false, true});
  llns::LlnsParams p = gradient_params(0.2, 0.5);
  p.noise = false;
  llns::StaggeredRK3 solver(dec, p);
  core::Field U = solver.make_state();
  llns::ContinuumInit init;
  init.kind = "uniform";
  llns::initialise_state(U, dec, p.gas, init, core::Rng(kSeed));
  const double eps = 1e-4, dt = 1e-5, grad = (kCHi - kCLo) / ny;
  const core::Box& box = dec.local_box();
  for (int j = 0; j < box.n[1]; ++j)
    for (int i = 0; i < box.n[0]; ++i) {
      const int J = box.lo[1] + j;
      if (density) {
        U(llns::kRho, i, j, 0) += eps * std::cos(n * M_PI * (J + 0.5) / ny);
        U(llns::kEnergy, i, j, 0) = U(llns::kRho, i, j, 0) * p.gas.cv();  // T = 1
      } else {
        U(llns::kJy, i, j, 0) = eps * std::sin(n * M_PI * J / ny);  // the low y-face of cell J
      }
    }
  const std::vector<double> cbar = set_linear_profile(U, dec);
  solver.advance(U, dt, 0);
  double num = 0, den = 0;
  for (int j = 0; j < box.n[1]; ++j)
    for (int i = 0; i < box.n[0]; ++i) {
      const int J = box.lo[1] + j;
      const double sn = std::sin(n * M_PI * (J + 0.5) / ny);
      num += (U(llns::kRhoC, i, j, 0) / U(llns::kRho, i, j, 0) - cbar[J]) * sn;
      den += sn * sn;
    }
  return num / den / (dt * grad * eps);
}

}  // namespace

// The staggered scheme's couplings of δc to v_y and ρ in the giant-fluctuation
// theory, against the solver (milliseconds).
TEST(LlnsConcentration, StaggeredGradientCoupling) {
  const int ny = 32;
  for (int n : {1, 8, 16, 24}) {
    const double v = staggered_coupling(n, false), v_th = -std::cos(n * M_PI / (2.0 * ny));
    const double r = staggered_coupling(n, true), r_th = -0.2 * std::sin(n * M_PI / ny);
    std::printf("  mode %2d: d(dc)/dt per G eps from v_y %.6f (theory %.6f), from rho %.6f (theory %.6f)\n", n, v, v_th,
                r, r_th);
    EXPECT_NEAR(v / v_th, 1.0, 2e-4);
    EXPECT_NEAR(r / r_th, 1.0, 2e-4);
  }
  // The collocated coupling (the cell value of v_y itself, a_n = 1) is 29% off at n = N_y/2.
  EXPECT_GT(std::abs(staggered_coupling(ny / 2, false) + 1.0), 0.2);
}

// About 2.5 min in Release (ctest label `long`).
TEST(LlnsConcentration, GiantFluctuations) { check_giant(false); }

// The staggered scheme against its exact linear theory (ctest label `long`).
TEST(LlnsConcentration, StaggeredGiantFluctuations) { check_giant(true); }
