// The multi-tau correlator (analysis::MultiTauCorrelator) on an exactly
// sampled Ornstein–Uhlenbeck process from the counter-based RNG:
//
//   3 independent components, σ = 1.3, τ = 1, sampled every Δt = 0.05 τ
//   (a = e^{−Δt/τ}), N = 2^21 samples (10^5 τ); p = 16 points, m = 2,
//   max_lag 400 samples (20 τ: 6 levels, 56 lags up to 480 samples);
//   128 error blocks of 16384 samples (≈ 34 × the top lag, 800 τ).
//
// - At every lag, C(t), the MSD and ∫₀^t C dt lie within 4σ (σ: the block
//   standard error) of their exact expectations for this process: C(t) =
//   σ² e^{−t/τ} on level 0, the same smoothed by the block averages on the
//   coarser levels (a bias (w² − 1)Δt² C''/12, checked below 1σ of the exact
//   σ² e^{−t/τ}), the MSD of the trapezoidal displacement, and the trapezoidal
//   integral of C (within 1σ of σ²τ(1 − e^{−t/τ}), D = σ²τ).
// - The error bars are right: on level 0 the block standard error of C(t)
//   matches Bartlett's variance of the estimator, (1/(N d)) Σ_k [C_k² +
//   C_{k+j} C_{k−j}], within 4/√(2(n_b − 1)) (the scatter of a standard
//   deviation from n_b = 128 blocks); naive errors that treat the products
//   as independent are ~4.5× too small and fail it.
// - Broken variants fail: block averages scaled by 0.98 (a wrong block
//   average), and Euler–Maruyama noise √(2Δt/τ) for the exact √(1 − a²)
//   (a stationary variance 5% high).
// - A correlator saved to a file and restored mid-run (mid-block, mid-average
//   on every level) ends bitwise equal to the uninterrupted one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "fluctus/analysis/multi_tau_correlator.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/io/h5_file.hpp"
#include "support/ou_series.hpp"
#include "support/temp_dir.hpp"

using fluctus::analysis::MultiTauCorrelator;
using fluctus::analysis::MultiTauParams;
using fluctus::core::Rng;
using fluctus::test::OuExpectation;
using fluctus::test::OuSeries;

namespace {

constexpr int kD = 3;
constexpr double kSigma = 1.3, kTau = 1.0, kDt = 0.05;
constexpr std::int64_t kN = std::int64_t{1} << 21, kBlocks = 128;
const double kA = std::exp(-kDt / kTau);

MultiTauParams params(double block_scale = 1.0) {
  MultiTauParams p;
  p.components = kD;
  p.points = 16;
  p.average = 2;
  p.max_lag = 400;
  p.sample_interval = kDt;
  p.block_length = MultiTauCorrelator::block_length_for(p, kN, kBlocks);
  p.block_scale = block_scale;
  return p;
}

struct Worst {
  double c = 0, msd = 0, integral = 0;  // max |z| over the lags
  int failing = 0;                       // lags (of any of the three) beyond 4σ
};

Worst compare(const MultiTauCorrelator& mt) {
  const OuExpectation ex{kSigma * kSigma, kA, kDt};
  Worst w;
  for (std::int64_t k = 0; k < mt.num_lags(); ++k) {
    const double zc = (mt.correlation(k) - ex.expected_c(mt, k)) / mt.correlation_error(k);
    const double zi = k == 0 ? 0 : (mt.integral(k) - ex.expected_integral(mt, k)) / mt.integral_error(k);
    const double zm = k == 0 ? 0 : (mt.msd(k) - ex.expected_msd(mt, k)) / mt.msd_error(k);
    w.c = std::max(w.c, std::abs(zc));
    w.msd = std::max(w.msd, std::abs(zm));
    w.integral = std::max(w.integral, std::abs(zi));
    w.failing += (std::abs(zc) > 4 || std::abs(zm) > 4 || std::abs(zi) > 4) ? 1 : 0;
  }
  return w;
}

void print(const char* what, const Worst& w) {
  std::printf("  %-48s max |z|: C %5.2f, MSD %5.2f, int C %5.2f; lags beyond 4 sigma: %d\n", what, w.c, w.msd,
              w.integral, w.failing);
}

}  // namespace

TEST(MultiTauOu, ExactCorrelationMsdAndIntegralWithinFourSigma) {
  MultiTauCorrelator mt(params()), broken(params(0.98)), resumed(params());
  double naive_s2 = 0, naive_s4 = 0;  // Σ v², Σ v⁴ over components and samples (lag 0)
  OuSeries ou(Rng(2024), kD, kSigma, kA);
  auto feed = [&](std::int64_t n) {
    ou.generate(n, [&](const double* v) {
      const std::span<const double> s(v, kD);
      mt.add(s);
      broken.add(s);
      resumed.add(s);
      for (int c = 0; c < kD; ++c) naive_s2 += v[c] * v[c], naive_s4 += v[c] * v[c] * v[c] * v[c];
    });
  };
  const std::int64_t half = kN / 2 + 12345;  // mid-block, mid-average on every level
  feed(half);
  {
    const fluctus::test::TempDir dir("multi_tau_ou");
    const std::string path = dir.path() + "/state.h5";
    auto f = fluctus::io::H5File::create(path, fluctus::core::Comm::world());
    resumed.save(f, "/correlator");
    f.commit();
    resumed = MultiTauCorrelator(params());
    resumed.restore(fluctus::io::H5File::open(path, fluctus::core::Comm::world()), "/correlator");
  }
  feed(kN - half);
  for (std::int64_t k = 0; k < mt.num_lags(); ++k) {
    ASSERT_EQ(resumed.correlation(k), mt.correlation(k));
    ASSERT_EQ(resumed.correlation_error(k), mt.correlation_error(k));
    ASSERT_EQ(resumed.msd(k), mt.msd(k));
    ASSERT_EQ(resumed.integral_error(k), mt.integral_error(k));
  }
  ASSERT_EQ(mt.blocks(), kBlocks);
  const Worst good = compare(mt);
  print("exact OU", good);
  EXPECT_LT(good.c, 4.0);
  EXPECT_LT(good.msd, 4.0);
  EXPECT_LT(good.integral, 4.0);

  // The expectations are the exact OU functions within the noise: the block
  // averages' smoothing and the trapezoidal rule are below 1σ everywhere.
  const OuExpectation ex{kSigma * kSigma, kA, kDt};
  const double s2 = kSigma * kSigma;
  double bias_c = 0, bias_i = 0, bias_msd = 0;
  for (std::int64_t k = 1; k < mt.num_lags(); ++k) {
    const double t = mt.time(k);
    bias_c = std::max(bias_c, std::abs(ex.expected_c(mt, k) - s2 * std::exp(-t / kTau)) / mt.correlation_error(k));
    bias_i = std::max(bias_i, std::abs(ex.expected_integral(mt, k) - s2 * kTau * (1 - std::exp(-t / kTau))) /
                                  mt.integral_error(k));
    const double msd = 2 * s2 * kTau * (t - kTau * (1 - std::exp(-t / kTau)));
    bias_msd = std::max(bias_msd, std::abs(ex.expected_msd(mt, k) - msd) / mt.msd_error(k));
  }
  std::printf("  expectation - exact continuous OU, max in sigma: C %.3f, int C %.3f, MSD %.3f"
              " (the trapezoidal displacement of a sampled series: O(dt/tau) at short lags)\n",
              bias_c, bias_i, bias_msd);
  EXPECT_LT(bias_c, 1.0);
  EXPECT_LT(bias_i, 1.0);
  const std::int64_t top = mt.num_lags() - 1;
  std::printf("  D = int C dt at t = %.0f tau: %.5f +- %.5f (exact %.5f); MSD/2t there %.5f +- %.5f (exact %.5f)\n",
              mt.time(top) / kTau, mt.integral(top), mt.integral_error(top), s2 * kTau, mt.msd(top) / (2 * mt.time(top)),
              mt.msd_error(top) / (2 * mt.time(top)), s2 * kTau * (1 - kTau / mt.time(top)));

  // Error bars: Bartlett's variance of the level-0 estimates.
  const double tol = 4 / std::sqrt(2.0 * double(kBlocks - 1));
  double worst_ratio = 0;
  for (std::int64_t j = 0; j < 16; ++j) {
    double sum = 0;
    for (std::int64_t k = -4000; k <= 4000; ++k) sum += ex.c(k) * ex.c(k) + ex.c(k + j) * ex.c(k - j);
    const double bartlett = std::sqrt(sum / (double(kN - j) * kD));
    const double ratio = mt.correlation_error(j) / bartlett;
    worst_ratio = std::max(worst_ratio, std::abs(ratio - 1));
    EXPECT_NEAR(ratio, 1.0, tol) << "lag " << j;
  }
  const double n = double(kN) * kD, mean = naive_s2 / n;
  const double naive = std::sqrt((naive_s4 / n - mean * mean) / n);
  double bartlett0 = 0;
  for (std::int64_t k = -4000; k <= 4000; ++k) bartlett0 += 2 * ex.c(k) * ex.c(k);
  bartlett0 = std::sqrt(bartlett0 / n);
  std::printf("  block errors / Bartlett on level 0: worst |ratio - 1| = %.3f (tolerance %.3f); "
              "naive error at lag 0 / Bartlett = %.3f [broken]\n",
              worst_ratio, tol, naive / bartlett0);
  EXPECT_GT(std::abs(naive / bartlett0 - 1), tol);  // the naive estimate fails the same check

  // Broken: a wrong block average.
  const Worst bad = compare(broken);
  print("block averages x 0.98 [broken]", bad);
  EXPECT_GT(bad.failing, 0);
}

TEST(MultiTauOu, EulerMaruyamaNoiseFails) {
  MultiTauCorrelator mt(params());
  // √(2Δt/τ) σ in place of σ √(1 − a²): the stationary variance is 5% high.
  OuSeries ou(Rng(2024), kD, kSigma, kA, std::sqrt(2 * kDt / kTau) / std::sqrt(1 - kA * kA));
  ou.generate(kN, [&](const double* v) { mt.add(std::span<const double>(v, kD)); });
  const Worst bad = compare(mt);
  print("Euler-Maruyama noise [broken]", bad);
  EXPECT_GT(bad.failing, 0);
  EXPECT_GT(bad.c, 4.0);
}
