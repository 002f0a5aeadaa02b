// Dynamic structure factor of the LLNS solvers (collocated and staggered) at equilibrium
// (docs/theory.md §P2.5, docs/theory.md §3): in a periodic 1D column the measured
// time correlations S_ab(k, t) = ⟨δÛ_a(t0 + t) δÛ_b(t0)*⟩ of (ρ, j_x, E)
// match the exact discrete prediction R(k)ⁿ C(k) at every checked lag within
// 4σ, and the Brillouin lines sit at ±c_s k with the Landau–Placzek half width
// Γk², the Rayleigh line with D_T k².
//
// The line parameters are measured without a nonlinear fit: projecting the
// measured correlation matrix M(n) on a left eigenvector ℓ of the step map R
// gives ℓ M(n) ℓ* = λⁿ ℓ C ℓ*, an exact single exponential, whose logarithm is
// fitted by a straight line in n (one DynamicStructureFactor per batch, so the
// batch estimates are independent; errors by the jackknife over batches). log(λ)/Δt is then the rate of
// the line; its imaginary part is the peak position in S(k, ω) and minus its
// real part the half width. They are compared with the discrete theory (the
// scheme's own rates) and with the continuum Landau–Placzek values; for the
// smallest k the two differ by at most half a σ, so the check against
// Landau–Placzek is a check of the physics. A solver run with η × 1.25 fails.
// The staggered scheme's j_x sits on the x-faces: it is transformed with the
// phase of its faces, which is where analysis::StaggeredTheory puts it.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/dynamic_structure_factor.hpp"
#include "fluctus/analysis/landau_placzek.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/analysis/staggered_theory.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"
#include "fluctus/llns/staggered_rk3.hpp"

using namespace fluctus;
using cd = std::complex<double>;

namespace {

constexpr std::uint32_t kSeed = 1215;
constexpr int kCells = 32;
constexpr int kModes = 3;      // m = 1, 2, 3: kΔx = 0.196, 0.393, 0.589
constexpr int kVar[3] = {llns::kRho, llns::kJx, llns::kEnergy};
constexpr const char* kName[3] = {"rho", "jx", "E"};
constexpr int kTheoryIndex[3] = {0, 1, 4};  // (ρ, j_x, E) in the theory's 5-vector
constexpr int kLagStride = 16;              // lags checked against the theory: every 16th

struct Line {
  double mean_re = 0, se_re = 0;  // Re log(λ)/Δt: −(half width)
  double mean_im = 0, se_im = 0;  // Im log(λ)/Δt: the peak position
};

struct Outcome {
  // Per mode: the three lines (Brillouin +, Brillouin −, Rayleigh) measured,
  // and the discrete theory's rates.
  std::array<std::array<Line, 3>, kModes> lines{};
  std::array<std::array<cd, 3>, kModes> theory_rate{};
  int lag_checks = 0, lag_failures = 0;
  double lag_max_z = 0, lag_z2 = 0;
};

analysis::LinearizedGas theory_gas(const llns::IdealGas& g) {
  analysis::LinearizedGas gas;
  gas.eta = g.eta(1.0);
  gas.kappa = g.kappa(1.0);
  return gas;
}

// The 3×3 (ρ, j_x, E) block of a 5×5 matrix (exact in 1D with k along x: the
// transverse momenta decouple).
Eigen::Matrix3cd block(const analysis::Matrix5c& m) {
  Eigen::Matrix3cd b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) b(i, j) = m(kTheoryIndex[i], kTheoryIndex[j]);
  return b;
}

// `eta_factor` ≠ 1 runs the solver with a wrong viscosity (the theory keeps the right one).
enum class Scheme { kCollocated, kStaggered };

Outcome run(Scheme scheme, double eta_factor) {
  const core::Grid grid({kCells, 1, 1}, {double(kCells), 100.0, 100.0});  // ΔV = 10⁴
  core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  llns::LlnsParams p;
  p.gas.hard_sphere = false;
  p.gas.eta0 = 0.3;    // Γ = ½[(4/3)η + (γ−1)κ/c_p] = 0.26, Γk/c_s = 0.04 at m = 1: the
  p.gas.kappa0 = 0.45;  // Landau–Placzek (leading order in k) lines hold to < 0.1%
  const analysis::LinearizedGas gas = theory_gas(p.gas);
  p.gas.eta0 *= eta_factor;
  std::unique_ptr<llns::Solver> solver_ptr;
  if (scheme == Scheme::kCollocated)
    solver_ptr = std::make_unique<llns::CollocatedRK3>(dec, p);
  else
    solver_ptr = std::make_unique<llns::StaggeredRK3>(dec, p);
  llns::Solver& solver = *solver_ptr;
  solver.set_seed(kSeed);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(kSeed));
  const double dt = 0.5 * solver.stable_dt(U, 1.0);

  analysis::SchemeParams tp;
  tp.dx = {grid.dx(0), grid.dx(1), grid.dx(2)};
  tp.active = {true, false, false};
  tp.dt = dt;
  std::unique_ptr<analysis::CollocatedTheory> collocated;
  std::unique_ptr<analysis::StaggeredTheory> staggered;
  if (scheme == Scheme::kCollocated)
    collocated = std::make_unique<analysis::CollocatedTheory>(gas, tp);
  else
    staggered = std::make_unique<analysis::StaggeredTheory>(gas, tp);
  const auto step_matrix = [&](const analysis::Wavevector& k) {
    return collocated ? collocated->step_matrix(k) : staggered->step_matrix(k);
  };
  const auto covariance = [&](const analysis::Wavevector& k) {
    return collocated ? collocated->conserved_covariance(k) : staggered->conserved_covariance(k);
  };

  // Sampling: every `every` steps; lags up to ~1.2 decay times of the m = 1 Brillouin line.
  const int every = 2;
  const double tau = every * dt;
  const int max_lag = static_cast<int>(std::ceil(1.2 / (analysis::brillouin_width(gas, 2 * M_PI / kCells) * tau)));
  const int batches = 40;
  const std::int64_t samples_per_batch = 6000;

  analysis::DynamicStructureFactorParams dp;
  for (int m = 1; m <= kModes; ++m) dp.modes.push_back({m, 0, 0});
  for (int a = 0; a < 3; ++a)
    for (int b = a; b < 3; ++b) dp.pairs.push_back({kName[a], kName[b]});
  dp.max_lag = max_lag;
  dp.sample_interval = tau;
  dp.expected_samples = samples_per_batch;

  // Per mode: the left eigenvectors of the (ρ, j_x, E) step map and the exact rates.
  Outcome out;
  std::array<Eigen::Matrix3cd, kModes> left{}, R{}, C{};
  for (int m = 0; m < kModes; ++m) {
    const analysis::Wavevector k{2 * M_PI * (m + 1) / kCells, 0, 0};
    R[m] = block(step_matrix(k));
    C[m] = block(covariance(k));
    Eigen::ComplexEigenSolver<Eigen::Matrix3cd> es(R[m]);
    const Eigen::Matrix3cd inv = es.eigenvectors().inverse();  // rows: left eigenvectors
    // Order: Brillouin + (largest Im log λ), Brillouin −, Rayleigh (real).
    std::array<int, 3> order{0, 1, 2};
    std::sort(order.begin(), order.end(), [&](int i, int j) {
      return std::log(es.eigenvalues()(i)).imag() > std::log(es.eigenvalues()(j)).imag();
    });
    std::array<int, 3> line_of{order[0], order[2], order[1]};
    for (int l = 0; l < 3; ++l) {
      left[m].row(l) = inv.row(line_of[l]);
      out.theory_rate[m][l] = std::log(es.eigenvalues()(line_of[l])) / dt;
    }
  }

  // Equilibrate (10 decay times of the slowest line), then the batches.
  std::int64_t step = 0;
  const std::int64_t warmup = static_cast<std::int64_t>(10.0 / (analysis::rayleigh_width(gas, 2 * M_PI / kCells) * dt));
  for (std::int64_t n = 0; n < warmup; ++n) solver.advance(U, dt, step++);
  // Per mode, line and lag: the batch estimates of f(n) = ℓ M(n) ℓ*.
  std::vector<std::array<std::vector<std::vector<cd>>, 3>> batch_f(kModes);
  for (auto& lines : batch_f)
    for (auto& f : lines) f.assign(max_lag + 1, {});
  // Per mode, checked lag, pair (a ≤ c): the batch estimates of S_ac(k, t).
  std::vector<std::vector<std::array<std::array<std::vector<cd>, 3>, 3>>> batch_lags(
      kModes, std::vector<std::array<std::array<std::vector<cd>, 3>, 3>>(max_lag / kLagStride + 1));
  for (int b = 0; b < batches; ++b) {
    analysis::DynamicStructureFactor dsf(dec, dp);
    for (std::int64_t s = 0; s < samples_per_batch; ++s) {
      for (int e = 0; e < every; ++e) solver.advance(U, dt, step++);
      dsf.add_sample({{"rho", U, kVar[0], solver.centering(kVar[0])},
                      {"jx", U, kVar[1], solver.centering(kVar[1])},
                      {"E", U, kVar[2], solver.centering(kVar[2])}});
    }
    auto measured = [&](int m, int lag) {  // M(lag)_ab = ⟨U_a(t0 + lag) U_b(t0)*⟩
      Eigen::Matrix3cd M;
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c)
          M(a, c) = a <= c ? dsf.correlation(dsf.pair_index(kName[a], kName[c]), m, lag)
                           : std::conj(dsf.correlation(dsf.pair_index(kName[c], kName[a]), m, -lag));
      return M;
    };
    for (int m = 0; m < kModes; ++m)
      for (int l = 0; l < 3; ++l)
        for (int n = 0; n <= max_lag; ++n)
          batch_f[m][l][n].push_back((left[m].row(l) * measured(m, n) * left[m].row(l).adjoint())(0, 0));
    // Every 16th lag of every pair and mode, per batch, for the check against R^n C below.
    for (int m = 0; m < kModes; ++m)
      for (int n = 0; n <= max_lag; n += kLagStride)
        for (int a = 0; a < 3; ++a)
          for (int c = a; c < 3; ++c) batch_lags[m][n / kLagStride][a][c].push_back(dsf.correlation(dsf.pair_index(kName[a], kName[c]), m, n));
  }
  // S(k, t) the theory predicts, R^n C, against the mean over the batches.
  for (int m = 0; m < kModes; ++m) {
    Eigen::Matrix3cd Rs = Eigen::Matrix3cd::Identity();
    for (int e = 0; e < every * kLagStride; ++e) Rs = Rs * R[m];
    Eigen::Matrix3cd Rn = Eigen::Matrix3cd::Identity();
    for (int n = 0; n <= max_lag; n += kLagStride, Rn = Rn * Rs) {
      const Eigen::Matrix3cd pred = Rn * C[m];
      for (int a = 0; a < 3; ++a)
        for (int c = a; c < 3; ++c) {
          const std::vector<cd>& v = batch_lags[m][n / kLagStride][a][c];
          cd mean = 0;
          for (const cd& x : v) mean += x;
          mean /= double(v.size());
          double vr = 0, vi = 0;
          for (const cd& x : v) vr += std::norm((x - mean).real()), vi += std::norm((x - mean).imag());
          const double norm = 1.0 / ((v.size() - 1.0) * v.size());
          for (int part = 0; part < 2; ++part) {
            const double meas = part == 0 ? mean.real() : mean.imag();
            const double th = part == 0 ? pred(a, c).real() : pred(a, c).imag();
            const double se = std::sqrt((part == 0 ? vr : vi) * norm);
            if (!(se > 1e-12 * std::abs(C[m](a, a)))) continue;  // Im at lag 0 of a diagonal pair: exactly 0
            const double z = std::abs(meas - th) / se;
            ++out.lag_checks;
            out.lag_z2 += z * z;
            out.lag_max_z = std::max(out.lag_max_z, z);
            if (z > 4) ++out.lag_failures;
            if (z > 2.5 && std::getenv("FLUCTUS_VERBOSE"))
              std::printf("    z = %.2f mode %d lag %d S_%s%s %s: %.6g vs %.6g (se %.3g)\n", z, m + 1, n, kName[a], kName[c],
                          part == 0 ? "re" : "im", meas, th, se);
          }
        }
    }
  }
  // The rate of each line: a least-squares line through log f(n) of the mean
  // over the batches (phase unwrapped, lags while |f| > f(0)/4), with a
  // jackknife error over the batches (the fit of a mean is less biased than the
  // mean of per-batch fits, whose log of a noisy tail is biased low).
  auto fit = [&](const std::vector<std::vector<cd>>& f, int skip) {
    auto mean = [&](int n) {
      cd s = 0;
      for (int b = 0; b < batches; ++b)
        if (b != skip) s += f[n][b];
      return s;
    };
    double sn = 0, sn2 = 0, sre = 0, sim = 0, snre = 0, snim = 0, prev = 0, unwrap = 0;
    int count = 0;
    const double f0 = std::abs(mean(0));
    for (int n = 0; n <= max_lag; ++n) {
      const cd v = mean(n);
      if (std::abs(v) < 0.25 * f0) break;
      double ph = std::arg(v) + unwrap;
      while (ph - prev > M_PI) ph -= 2 * M_PI, unwrap -= 2 * M_PI;
      while (ph - prev < -M_PI) ph += 2 * M_PI, unwrap += 2 * M_PI;
      prev = ph;
      const double lr = std::log(std::abs(v));
      sn += n, sn2 += double(n) * n, sre += lr, sim += ph, snre += n * lr, snim += n * ph;
      ++count;
    }
    const double den = count * sn2 - sn * sn;
    return cd((count * snre - sn * sre) / den, (count * snim - sn * sim) / den) / tau;
  };
  for (int m = 0; m < kModes; ++m)
    for (int l = 0; l < 3; ++l) {
      const cd all = fit(batch_f[m][l], -1);
      cd jk_mean = 0;
      std::vector<cd> jk(batches);
      for (int b = 0; b < batches; ++b) jk_mean += (jk[b] = fit(batch_f[m][l], b));
      jk_mean /= double(batches);
      double vr = 0, vi = 0;
      for (const cd& x : jk) vr += std::norm((x - jk_mean).real()), vi += std::norm((x - jk_mean).imag());
      Line& line = out.lines[m][l];
      line.mean_re = all.real();
      line.mean_im = all.imag();
      line.se_re = std::sqrt(vr * (batches - 1.0) / batches);
      line.se_im = std::sqrt(vi * (batches - 1.0) / batches);
    }
  std::printf("  dt = %.4g, %d batches of %lld samples every %d steps, lags 0..%d; lag checks (every %d-th, over the batches): %d, rms z %.2f, max z %.2f, %d beyond 4 sigma\n",
              dt, batches, static_cast<long long>(samples_per_batch), every, max_lag, kLagStride, out.lag_checks,
              std::sqrt(out.lag_z2 / std::max(1, out.lag_checks)), out.lag_max_z, out.lag_failures);
  return out;
}

struct Z {
  double re = 0, im = 0;
};

Z z_of(const Line& l, cd expected) {
  return {std::abs(l.mean_re - expected.real()) / l.se_re, std::abs(l.mean_im - expected.imag()) / l.se_im};
}

void expect_lines(Scheme scheme) {
  llns::IdealGas g;
  g.hard_sphere = false;
  g.eta0 = 0.3;
  g.kappa0 = 0.45;
  const analysis::LinearizedGas gas = theory_gas(g);
  const Outcome o = run(scheme, 1.0);
  const char* line_name[3] = {"Brillouin +", "Brillouin -", "Rayleigh"};
  double worst_discrete = 0;
  for (int m = 0; m < kModes; ++m) {
    const double k = 2 * M_PI * (m + 1) / kCells;
    const analysis::LandauPlaczekLines lp = analysis::landau_placzek_lines(gas, k);
    const std::array<cd, 3> lp_rate{cd(-lp.brillouin_width, lp.brillouin_shift), cd(-lp.brillouin_width, -lp.brillouin_shift),
                                    cd(-lp.rayleigh_width, 0.0)};
    for (int l = 0; l < 3; ++l) {
      const Line& line = o.lines[m][l];
      const Z zd = z_of(line, o.theory_rate[m][l]);
      const Z zl = z_of(line, lp_rate[l]);
      std::printf("  k dx = %.3f %-11s: width %.5f +- %.5f (discrete %.5f, LP %.5f; z %.2f, %.2f)  peak %+.5f +- %.5f (discrete %+.5f, LP %+.5f; z %.2f, %.2f)\n",
                  k, line_name[l], -line.mean_re, line.se_re, -o.theory_rate[m][l].real(), -lp_rate[l].real(), zd.re,
                  zl.re, line.mean_im, line.se_im, o.theory_rate[m][l].imag(), lp_rate[l].imag(), zd.im, zl.im);
      worst_discrete = std::max({worst_discrete, zd.re, l < 2 ? zd.im : 0.0});
      EXPECT_LT(zd.re, 4.0) << line_name[l] << " width at mode " << m + 1;
      if (l < 2) {
        EXPECT_LT(zd.im, 4.0) << line_name[l] << " peak at mode " << m + 1;
      }
      if (m == 0) {  // kΔx = 0.2: discrete and continuum rates differ by < 0.1σ here
        EXPECT_LT(zl.re, 4.0) << line_name[l] << " Landau-Placzek width";
        if (l < 2) {
          EXPECT_LT(zl.im, 4.0) << line_name[l] << " Landau-Placzek peak";
        }
      }
    }
  }
  std::printf("  worst z against the discrete rates: %.2f\n", worst_discrete);
  EXPECT_EQ(o.lag_failures, 0);
  EXPECT_GT(o.lag_checks, 100);
}

void expect_wrong_viscosity_fails(Scheme scheme) {
  const Outcome o = run(scheme, 1.25);
  // The Brillouin widths must be far from the (right-η) theory: the shift is
  // 0.19 of the width at every k, 5σ at m = 1 and 9–12σ at m = 2, 3.
  int far = 0;
  for (int m = 0; m < kModes; ++m) {
    const Z z = z_of(o.lines[m][0], o.theory_rate[m][0]);
    std::printf("  eta x 1.25: mode %d Brillouin width %.5f +- %.5f vs theory %.5f: z = %.1f\n", m + 1,
                -o.lines[m][0].mean_re, o.lines[m][0].se_re, -o.theory_rate[m][0].real(), z.re);
    if (z.re > 4) ++far;
  }
  EXPECT_GE(far, 2);
}

}  // namespace

TEST(LlnsDynamic, BrillouinAndRayleighLines) { expect_lines(Scheme::kCollocated); }
TEST(LlnsDynamic, WrongViscosityFails) { expect_wrong_viscosity_fails(Scheme::kCollocated); }
TEST(LlnsDynamic, StaggeredBrillouinAndRayleighLines) { expect_lines(Scheme::kStaggered); }
TEST(LlnsDynamic, StaggeredWrongViscosityFails) { expect_wrong_viscosity_fails(Scheme::kStaggered); }
