/// \file dynamic_structure_factor.hpp
/// \brief Dynamic structure factors: time correlations S_ab(k, t) =
/// ⟨δÛ_a(k, t0 + t) δÛ_b(k, t0)*⟩ of chosen Fourier modes, and their
/// spectra S_ab(k, ω), with batch-means errors, HDF5 output and checkpoints.
///
/// Conventions (the same as StructureFactor, see structure_factor.hpp):
/// δÛ_a(k, t) = (ΔV/√V) Σ_j (U_a,j(t) − mean) e^{−ik·x_j} with x_j the actual
/// position of value j (staggered values at the low face), so S_ab(k, 0) is
/// the static S_ab(k) of the same samples.
///
/// - Amplitudes: a direct sum over the rank's cells per mode (one complex
///   multiply-add per cell, mode and variable, with separable per-direction
///   phase tables), reduced over ranks: for the few modes a dynamic
///   structure factor follows this is cheaper than an FFT, needs no
///   redistribution, and leaves every amplitude on every rank.
/// - Correlation: accumulated on the fly from a ring buffer of the last
///   max_lag + 1 samples: C(t) for −L ≤ t ≤ L (t in samples) averages every
///   pair of samples t apart, C(t) = (1/(N − |t|)) Σ δÛ_a(t0 + t) δÛ_b(t0)*.
///   Negative lags are kept: C_ab(−t) = C_ba(t)*, which equals C_ab(t)* only
///   for a = b. Memory does not grow with the run (unless keep_series).
/// - Errors: batch means over blocks of `batch_size` consecutive samples (a
///   product belongs to the batch of its later sample); per lag, the
///   standard deviation of the batch means over √(batches).
/// - Spectrum: S_ab(k, ω_m) = Δt Σ_{t=−L}^{L} w(t) C_ab(t) e^{+iω_m tΔt} at
///   ω_m = 2π m/((2L + 1)Δt), m = −L..L, by a (2L + 1)-point FFT. Sign
///   convention: a mode δÛ ∝ e^{−iω0 t} peaks at ω = +ω0. The window w is
///   Hann, w(t) = ½(1 + cos(π t/(L + 1))), or rectangular (w = 1); both have
///   w(0) = 1, and with 2L + 1 points no lag aliases onto another, so the
///   discrete sum rule Σ_m S(k, ω_m) Δω/2π = C(0) = S(k, t = 0) holds exactly
///   (Δω = 2π/((2L + 1)Δt)) whatever the window. The window trades
///   resolution (Hann widens a peak to ~2Δω) for leakage from truncating
///   C(t) at ±L. Choose L so that C has decayed by t = L.
#pragma once

#include <array>
#include <complex>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fluctus::analysis {

/// \brief The lag window of the spectrum (see the file comment).
enum class SpectralWindow { kHann, kRectangular };

/// \brief What a DynamicStructureFactor records.
struct DynamicStructureFactorParams {
  /// \brief Mode numbers (m_x, m_y, m_z), k_d = 2π m_d/L_d; k ≠ 0, 0 along
  /// inactive directions; aliases are wrapped into (−n_d/2, n_d/2].
  std::vector<std::array<int, 3>> modes;
  std::vector<VariablePair> pairs;  ///< S_ab(k, t) = ⟨δÛ_a(t0 + t) δÛ_b(t0)*⟩
  int max_lag = 0;                  ///< L, in samples (≥ 0)
  double sample_interval = 1.0;     ///< Δt between samples (time units)
  /// \brief Samples per batch for the errors; 0: expected_samples / 20 (at least 1).
  std::int64_t batch_size = 0;
  std::int64_t expected_samples = 0;  ///< samples the run will take (for batch_size = 0)
  SpectralWindow window = SpectralWindow::kHann;
  /// \brief Also keep every amplitude δÛ_a(k, t) (memory grows with the run;
  /// written to files and checkpoints).
  bool keep_series = false;
};

/// \brief Records δÛ_a(k, t) of chosen modes every sample and accumulates
/// their time correlations. Construction, destruction, add_sample, write,
/// save and restore are collective over the decomposition's communicator;
/// results are replicated on every rank and the accessors are local.
class DynamicStructureFactor {
 public:
  /// \throws Error(kConfig) without modes or pairs, for k = 0, a nonzero mode
  /// number along an inactive direction, max_lag < 0 or sample_interval ≤ 0.
  DynamicStructureFactor(const core::Decomposition& decomposition, DynamicStructureFactorParams params);
  ~DynamicStructureFactor();
  DynamicStructureFactor(DynamicStructureFactor&&) noexcept;
  DynamicStructureFactor& operator=(DynamicStructureFactor&&) noexcept;
  DynamicStructureFactor(const DynamicStructureFactor&) = delete;
  DynamicStructureFactor& operator=(const DynamicStructureFactor&) = delete;

  /// \brief Adds the sample at the next time t = samples()·Δt. Every variable
  /// a pair names must be among `variables`. \throws Error(kRuntime) as
  /// StructureFactor::add_snapshot.
  void add_sample(std::span<const ScalarVariable> variables);
  void add_sample(std::initializer_list<ScalarVariable> variables) {
    add_sample(std::span<const ScalarVariable>(variables.begin(), variables.size()));
  }

  [[nodiscard]] const std::vector<std::array<int, 3>>& modes() const;  ///< as wrapped
  /// \brief k of mode `mode` (1/length).
  [[nodiscard]] std::array<double, 3> wavevector(int mode) const;
  [[nodiscard]] const std::vector<VariablePair>& pairs() const;
  [[nodiscard]] const std::vector<std::string>& variables() const;
  [[nodiscard]] int pair_index(std::string_view a, std::string_view b) const;
  [[nodiscard]] int max_lag() const;
  [[nodiscard]] double sample_interval() const;
  [[nodiscard]] std::int64_t samples() const;
  [[nodiscard]] std::int64_t batch_size() const;
  [[nodiscard]] std::int64_t batches() const;  ///< complete batches

  /// \brief δÛ of variable `variable` (index into variables()) at mode
  /// `mode`, in the latest sample (variable units × length^{3/2}).
  [[nodiscard]] std::complex<double> amplitude(int variable, int mode) const;
  /// \brief Every amplitude of one variable and mode, oldest first (needs keep_series).
  [[nodiscard]] std::vector<std::complex<double>> series(int variable, int mode) const;

  /// \brief C_ab(k, t) at lag t ∈ [−L, L] samples; NaN before a pair t apart exists.
  [[nodiscard]] std::complex<double> correlation(int pair, int mode, int lag) const;
  /// \brief Batch-means standard error of Re C_ab(k, t) (NaN below 2 batches).
  [[nodiscard]] double correlation_standard_error(int pair, int mode, int lag) const;
  /// \brief Batch-means standard error of Im C_ab(k, t).
  [[nodiscard]] double correlation_standard_error_imag(int pair, int mode, int lag) const;
  /// \brief Lags t·Δt, t = −L..L (time units).
  [[nodiscard]] std::vector<double> times() const;
  /// \brief ω_m = 2π m/((2L + 1)Δt), m = −L..L (1/time).
  [[nodiscard]] std::vector<double> frequencies() const;
  /// \brief S_ab(k, ω_m) for m = −L..L (S's units × time).
  [[nodiscard]] std::vector<std::complex<double>> spectrum(int pair, int mode) const;

  /// \brief Writes under `group`:
  ///
  ///     <group>/             attributes samples, batches, batch_size, max_lag (int64),
  ///                          sample_interval, cell_volume, volume (doubles),
  ///                          window, pairs, convention (strings)
  ///     <group>/mode_x|y|z   int64; k_x|y|z doubles (per mode)
  ///     <group>/lag, time    lags t (int64) and tΔt, t = −L..L
  ///     <group>/omega        ω_m, m = −L..L
  ///     <group>/<a,b>/correlation_re, correlation_im, correlation_stderr_re,
  ///                   correlation_stderr_im   shape (modes, 2L + 1), flattened
  ///     <group>/<a,b>/spectrum_re, spectrum_im   shape (modes, 2L + 1), flattened
  ///     <group>/series/<var>_re, <var>_im       shape (samples, modes) (keep_series)
  ///
  /// Every flattened dataset carries its shape as the int64 attribute `shape`.
  void write(io::H5File& file, const std::string& group) const;
  /// \brief Saves everything needed to continue bit for bit after a restart.
  void save(io::H5File& file, const std::string& group) const;
  /// \brief Restores what save() wrote (any rank count).
  /// \throws Error(kIo) if the grid, modes, pairs, lags or batch size differ.
  void restore(const io::H5File& file, const std::string& group);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fluctus::analysis
