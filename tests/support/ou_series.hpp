/// \file ou_series.hpp
/// \brief An Ornstein–Uhlenbeck series from the counter-based RNG, sampled
/// exactly (an AR(1) process), and the exact expectations of what a
/// MultiTauCorrelator measures from it.
///
/// Sampled every Δt, the OU process dv = −v dt/τ + σ√(2/τ) dW is exactly
/// v_{n+1} = a v_n + σ√(1 − a²) ξ_n, a = e^{−Δt/τ}, with v_0 ~ N(0, σ²):
/// C(nΔt) = σ² a^{|n|} = σ² e^{−|t|/τ} at every sample.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "fluctus/analysis/multi_tau_correlator.hpp"
#include "fluctus/core/rng.hpp"

namespace fluctus::test {

/// \brief d independent OU components, drawn in chunks of `chunk` samples
/// (component c, chunk s: normals (kTest, id c, step s, index i)).
class OuSeries {
 public:
  OuSeries(const core::Rng& rng, int components, double sigma, double a, double noise_factor = 1.0)
      : rng_(rng), d_(components), sigma_(sigma), a_(a), b_(noise_factor * sigma * std::sqrt(1 - a * a)) {}

  /// \brief Feeds `n` more samples (components interleaved) to `f(const double* v)`.
  template <class F>
  void generate(std::int64_t n, F&& f) {
    std::vector<double> v(static_cast<std::size_t>(d_));
    while (n > 0) {
      if (pos_ == kChunk) refill();
      for (int c = 0; c < d_; ++c) {
        const double xi = buf_[static_cast<std::size_t>(c) * kChunk + static_cast<std::size_t>(pos_)];
        x_[static_cast<std::size_t>(c)] =
            started_ ? a_ * x_[static_cast<std::size_t>(c)] + b_ * xi : sigma_ * xi;  // v_0 from the stationary law
        v[static_cast<std::size_t>(c)] = x_[static_cast<std::size_t>(c)];
      }
      started_ = true;
      ++pos_;
      --n;
      f(v.data());
    }
  }

 private:
  static constexpr std::int64_t kChunk = 4096;
  void refill() {
    buf_.resize(static_cast<std::size_t>(d_ * kChunk));
    for (int c = 0; c < d_; ++c)
      rng_.fill_normal(core::RngPurpose::kTest, static_cast<std::uint64_t>(c), 1, kChunk,
                       static_cast<std::uint32_t>(chunk_), 0, buf_.data() + static_cast<std::size_t>(c) * kChunk, 1);
    ++chunk_;
    pos_ = 0;
  }
  const core::Rng& rng_;
  int d_;
  double sigma_, a_, b_;
  std::vector<double> x_ = std::vector<double>(static_cast<std::size_t>(d_), 0.0), buf_;
  std::int64_t pos_ = kChunk, chunk_ = 0;
  bool started_ = false;
};

/// \brief Exact expectations of the correlator's estimates for the AR(1)
/// series of variance σ² and coefficient a sampled every Δt (per component).
struct OuExpectation {
  double sigma2, a, dt;

  /// C at a lag of n samples.
  [[nodiscard]] double c(std::int64_t n) const { return sigma2 * std::pow(a, double(n < 0 ? -n : n)); }
  /// ⟨(x(t0 + nΔt) − x(t0))²⟩ of the trapezoidal displacement over n ≥ 0 samples:
  /// Δt² Σ_{i,j} w_i w_j C(i − j), w = (½, 1, .., 1, ½) on n + 1 points.
  [[nodiscard]] double msd_points(std::int64_t n) const {
    if (n == 0) return 0;
    const double N = double(n + 1);
    // F = Σ_{i,j<N} C(i−j) = N C0 + 2σ² Σ_{d=1}^{N−1} (N − d) a^d; R = Σ_{j≤n} C_j.
    const double F = N * sigma2 + 2 * sigma2 * a * (N * (1 - a) - (1 - std::pow(a, N))) / ((1 - a) * (1 - a));
    const double R = sigma2 * (1 - std::pow(a, N)) / (1 - a);
    return dt * dt * (F - 2 * R + 0.5 * (sigma2 + c(n)));
  }
  /// The expectation at lag `lag` (samples) on a level of block width w:
  /// the correlation of block averages, (1/w²) Σ_{|e|<w} (w − |e|) f(lag + e).
  template <class F>
  [[nodiscard]] static double smoothed(F&& f, std::int64_t lag, std::int64_t w) {
    double s = 0;
    for (std::int64_t e = -(w - 1); e <= w - 1; ++e) s += double(w - (e < 0 ? -e : e)) * f(lag + e);
    return s / double(w * w);
  }
  /// Block width of lag index k of a correlator with p points and averaging m.
  [[nodiscard]] static std::int64_t width(const analysis::MultiTauCorrelator& mt, std::int64_t k) {
    const int p = mt.params().points, m = mt.params().average;
    if (k < p) return 1;
    std::int64_t w = m;
    for (std::int64_t l = (k - p) / (p - p / m); l > 0; --l) w *= m;
    return w;
  }
  [[nodiscard]] double expected_c(const analysis::MultiTauCorrelator& mt, std::int64_t k) const {
    return smoothed([&](std::int64_t n) { return c(n); }, mt.lag(k), width(mt, k));
  }
  [[nodiscard]] double expected_msd(const analysis::MultiTauCorrelator& mt, std::int64_t k) const {
    return smoothed([&](std::int64_t n) { return msd_points(n < 0 ? -n : n); }, mt.lag(k), width(mt, k));
  }
  /// The trapezoidal integral of expected_c over the lags 0..k.
  [[nodiscard]] double expected_integral(const analysis::MultiTauCorrelator& mt, std::int64_t k) const {
    double s = 0;
    for (std::int64_t i = 1; i <= k; ++i)
      s += 0.5 * (mt.time(i) - mt.time(i - 1)) * (expected_c(mt, i - 1) + expected_c(mt, i));
    return s;
  }
};

}  // namespace fluctus::test
