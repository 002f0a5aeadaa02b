/// \file multi_tau_correlator.hpp
/// \brief The time autocorrelation C(t) of a scalar or vector time series (a
/// velocity autocorrelation function, VACF), its mean-square displacement and
/// running integral ∫C dt, by a multi-tau (logarithmic block) correlator, with
/// error bars from independent blocks of the run, HDF5 output and checkpoints.
///
/// The method (Ramírez, Sinha, Kremer & Likos, J. Chem. Phys. 133, 154103
/// (2010); docs/theory.md, "Time correlations: the multi-tau correlator"):
///
/// - Levels l = 0 .. S−1 each keep the last p values of the series averaged
///   over blocks of w_l = m^l samples (level 0: the samples themselves). Every
///   new level-l value is multiplied with the p − 1 before it: level 0 gives
///   the lags j = 0 .. p−1 (samples), level l ≥ 1 the lags j w_l for
///   j = p/m .. p−1 (the shorter ones are level l−1's). Every m level-l values
///   are averaged into one level-(l+1) value. Memory is O(p S d), the cost
///   O(p d m/(m − 1)) per sample, nothing is allocated per sample; the lags
///   0, 1, .., p−1, p, p+2, .., 2p−2, 2p, 2p+4, .. reach (p−1) m^{S−1} ≥ max_lag.
/// - C(t) = d⁻¹ Σ_i ⟨v_i(t0) v_i(t0 + t)⟩ over the d components; the
///   mean-square displacement (per component) MSD(t) = d⁻¹ Σ_i ⟨(x_i(t0 + t)
///   − x_i(t0))²⟩ of the trapezoidal integral x_i(t_n) = Δt Σ (v_i,k + v_i,k+1)/2
///   of the series, correlated on the same levels (block averages of x); the
///   running integral I(t) = ∫₀^t C dt by the trapezoidal rule on the lags
///   (I(∞) is a diffusion coefficient; MSD → 2 I(∞) t).
/// - At level l the estimate is the correlation of block averages, whose
///   expectation is C(t) + (w_l² − 1) Δt² C''(t)/12 + ... (the averaging's
///   smoothing; w_l ≤ t m/p keeps it small). A linear MSD is unaffected.
/// - Errors: the samples are cut into blocks of `block_length` samples (a
///   product belongs to the block of its later sample; block_length is a
///   multiple of the coarsest width m^{S−1}, so every level's products fall in
///   one block). Each complete block b gives its own estimates C_b(t), MSD_b(t)
///   and I_b(t); the standard error is s/√n over the n complete blocks (s the
///   sample standard deviation of the block estimates). Blocks much longer
///   than both the correlation time and the lag are independent (neighbours
///   share at most a fraction ~ t/block_length of their products); the
///   lag-one correlation of the block estimates is kept to check it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "fluctus/io/h5_file.hpp"

namespace fluctus::analysis {

/// \brief What a MultiTauCorrelator records.
struct MultiTauParams {
  int components = 1;          ///< d, the series' components (≥ 1)
  int points = 16;             ///< p, values (lags) per level (≥ 2, a multiple of `average`)
  int average = 2;             ///< m, level-l values averaged into one level-(l+1) value (≥ 2)
  std::int64_t max_lag = 256;  ///< longest lag wanted, in samples (≥ 1); the top lag is (p−1) m^{S−1} ≥ max_lag
  double sample_interval = 1;  ///< Δt between samples (time units, > 0)
  /// \brief Samples per error block: a multiple of m^{S−1} and at least twice
  /// the top lag (block_length_for chooses one).
  std::int64_t block_length = 0;
  /// \brief Multiplies every block average passed up a level. 1 is the
  /// correlator; any other value is a deliberately wrong block average, there
  /// only so that the tests can show that they catch one.
  double block_scale = 1.0;
};

/// \brief A multi-tau correlator of a d-component series (see the file comment).
/// Serial: in a parallel run every rank feeds the same (global) values.
class MultiTauCorrelator {
 public:
  /// \throws Error(kConfig) for parameters out of range (see MultiTauParams).
  explicit MultiTauCorrelator(const MultiTauParams& params);

  /// \brief The levels S needed for `max_lag` (with p, m of `params`).
  [[nodiscard]] static int levels_for(const MultiTauParams& params);
  /// \brief The largest block length that is a multiple of m^{S−1} and gives
  /// at least `blocks` blocks in `expected_samples`; at least the smallest
  /// valid one (2 × the top lag, rounded up), so short runs get fewer blocks.
  [[nodiscard]] static std::int64_t block_length_for(const MultiTauParams& params, std::int64_t expected_samples,
                                                     std::int64_t blocks);

  /// \brief Adds the next sample (d values). No allocation.
  void add(std::span<const double> values);
  /// \brief Adds the next sample of a scalar series (d = 1).
  void add(double value) { add(std::span<const double>(&value, 1)); }

  [[nodiscard]] const MultiTauParams& params() const { return p_; }
  [[nodiscard]] int levels() const { return levels_; }
  [[nodiscard]] std::int64_t samples() const { return samples_; }
  [[nodiscard]] std::int64_t blocks() const { return blocks_; }  ///< complete blocks
  [[nodiscard]] std::int64_t num_lags() const { return static_cast<std::int64_t>(lag_.size()); }
  /// \brief Lag k in samples (increasing in k; lag(0) = 0).
  [[nodiscard]] std::int64_t lag(std::int64_t k) const { return lag_[static_cast<std::size_t>(k)]; }
  /// \brief Lag k in time units (lag(k) Δt).
  [[nodiscard]] double time(std::int64_t k) const { return double(lag(k)) * p_.sample_interval; }

  /// \brief Products averaged into lag k so far.
  [[nodiscard]] std::int64_t count(std::int64_t k) const;
  /// \brief C(t_k) (series units²); NaN before the first product.
  [[nodiscard]] double correlation(std::int64_t k) const;
  /// \brief MSD(t_k) per component (series units² × time²).
  [[nodiscard]] double msd(std::int64_t k) const;
  /// \brief ∫₀^{t_k} C dt by the trapezoidal rule on the lags (series units² × time).
  [[nodiscard]] double integral(std::int64_t k) const;
  /// \brief Standard errors from the complete blocks (NaN below 2 blocks with lag k).
  [[nodiscard]] double correlation_error(std::int64_t k) const { return error(kC, k); }
  [[nodiscard]] double msd_error(std::int64_t k) const { return error(kMsd, k); }
  [[nodiscard]] double integral_error(std::int64_t k) const { return error(kIntegral, k); }
  /// \brief Lag-one correlation coefficient of the blocks' C_b(t_k) (≈ 0 for
  /// independent blocks; NaN below 3 blocks).
  [[nodiscard]] double block_correlation(std::int64_t k) const;
  /// \brief Complete blocks with lag k.
  [[nodiscard]] std::int64_t blocks_with(std::int64_t k) const { return bn_[static_cast<std::size_t>(k)]; }

  /// \brief Writes the results under `group` (collective; rank 0's values):
  ///
  ///     <group>/             attributes components, points, average, levels,
  ///                          samples, blocks, block_length, max_lag (int64),
  ///                          sample_interval (double), convention (string)
  ///     <group>/lag          lags in samples (int64); time: in time units
  ///     <group>/correlation, correlation_error, msd, msd_error, integral,
  ///                          integral_error, block_correlation (doubles), count (int64)
  void write(io::H5File& file, const std::string& group) const;
  /// \brief Saves everything needed to continue bit for bit (collective).
  void save(io::H5File& file, const std::string& group) const;
  /// \brief Restores what save() wrote.
  /// \throws Error(kIo) if the parameters differ or the data are malformed.
  void restore(const io::H5File& file, const std::string& group);

 private:
  enum Quantity { kC = 0, kMsd = 1, kIntegral = 2 };
  void push(int level, const double* v, const double* x);
  void close_block();
  [[nodiscard]] double error(Quantity q, std::int64_t k) const;
  [[nodiscard]] std::size_t first_lag_index(int level) const;
  /// Calls f(name, array) for every array of the state (save and restore).
  template <class Self, class F>
  static void state_arrays(Self& self, F&& f) {
    f("val", self.val_), f("pos", self.pos_), f("acc_val", self.acc_val_), f("acc_pos", self.acc_pos_);
    f("x", self.x_), f("last_v", self.last_v_), f("bc", self.bc_), f("bm", self.bm_), f("tc", self.tc_);
    f("tm", self.tm_), f("s1", self.s1_), f("s2", self.s2_), f("s11", self.s11_), f("first", self.first_);
    f("last", self.last_), f("head", self.head_), f("fill", self.fill_), f("acc_n", self.acc_n_);
    f("bcount", self.bcount_), f("tcount", self.tcount_), f("bn", self.bn_);
  }

  MultiTauParams p_;
  int levels_ = 0;
  std::vector<std::int64_t> lag_;  ///< per lag index
  // Per level: ring buffers of the last p values and positions (slot-major,
  // components fastest), the newest slot, the values stored, the running block sums.
  std::vector<double> val_, pos_;
  std::vector<std::int64_t> head_, fill_;
  std::vector<double> acc_val_, acc_pos_;
  std::vector<std::int64_t> acc_n_;
  std::vector<double> x_, last_v_;  ///< the running position and the previous sample
  std::vector<double> scratch_v_, scratch_x_;  ///< a level's new average (no allocation in add)
  std::int64_t samples_ = 0;
  // Per lag: sums of products over the open block, and over the closed blocks.
  std::vector<double> bc_, bm_, tc_, tm_;
  std::vector<std::int64_t> bcount_, tcount_;
  // Per lag and quantity (index q * lags + k): sums over complete blocks of the
  // block estimates shifted by the first block's, of their squares and of
  // neighbour products; the first and the latest estimate.
  std::vector<std::int64_t> bn_;
  std::vector<double> s1_, s2_, s11_, first_, last_;
  std::vector<double> block_est_;  ///< scratch: the closing block's estimates
  std::int64_t blocks_ = 0;
};

}  // namespace fluctus::analysis
