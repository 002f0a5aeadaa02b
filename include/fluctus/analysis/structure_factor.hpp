/// \file structure_factor.hpp
/// \brief Static structure factors S_ab(k) = ⟨δÛ_a(k) δÛ_b(k)*⟩ of snapshot
/// fields, by FFT (FFTW; fftw3-mpi when the field is distributed), with
/// batch-means standard errors, |k|-shell averages, HDF5 output and checkpoints.
///
/// Conventions (docs/theory.md §P2.5):
///
/// - δÛ_a(k) = (ΔV/√V) Σ_j δU_a,j e^{−ik·x_j}, with ΔV = Grid::cell_volume(),
///   V = Grid::volume() and δU = U − (spatial mean of the snapshot). White
///   noise of per-cell variance σ²/ΔV has S = σ² at every k. k = 0 is
///   excluded (it would only measure the fluctuation of the mean).
/// - x_j is the actual position of value j: the cell centre, shifted by
///   −Δx_d/2 along every d where the variable's stagger is 1 (core::Centering).
///   Positions are measured from the centre of cell 0; a common origin shift
///   multiplies every δÛ(k) by the same phase and cancels in S_ab. So a
///   staggered variable's transform carries e^{+ik_dΔx_d/2} relative to a
///   cell-centred one, and a cell–face cross-correlation is real where the
///   physics says it is.
/// - Modes: k_d = 2π m_d / L_d with integer mode numbers m_d ∈ (−n_d/2, n_d/2]
///   (the Nyquist mode of an even n_d is +n_d/2). Inactive directions (one
///   cell) have m_d = 0 only. The transform runs over the active directions;
///   only the half spectrum m_F ∈ [0, n_F/2] of the fastest active direction F
///   (x, unless x is inactive) is stored, the rest follows from
///   S_ab(−k) = S_ab(k)* (the fields are real). The "canonical order" of modes
///   is the row-major order of FFTW's r2c output over the active directions,
///   slowest (z) first, with index i_d = m_d mod n_d.
/// - Standard errors are batch means: consecutive snapshots are grouped in
///   batches of `batch_size`; the standard error is the standard deviation
///   of the batch means over √(number of batches) (NaN below 2 batches).
///   The batches must be longer than the correlation time of the snapshots
///   for the error to be right; 20 or more batches keep the error of the
///   error below ~16%. The mean is over every snapshot, a trailing partial
///   batch included; the error uses complete batches only.
/// - |k| shells: bin b ≥ 1 holds the modes with (b − ½)Δk ≤ |k| < (b + ½)Δk,
///   Δk = min over active d of 2π/L_d; the shell average weighs each stored
///   mode by the number of modes of the full spectrum it stands for (1 or 2),
///   so it is the average over the whole |k| shell. Only the real part is
///   averaged (the imaginary part of a full shell average is 0 identically).
///
/// Distributed fields: see structure_factor.cpp for the slab redistribution.
#pragma once

#include <array>
#include <complex>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fluctus::analysis {

/// \brief One named scalar variable of a snapshot: component `component` of
/// `field`. The owned values [0, n) of the rank's box along every direction
/// are used (the top face of a staggered field on a walled direction is not);
/// the value at local index i sits at `centering` (by default the field's own).
/// A view holds pointers only: the field must outlive the call it is passed to.
struct ScalarVariable {
  /// \brief The variable `name` at the field's own centering.
  ScalarVariable(std::string_view name, const core::Field& field, int component)
      : name(name), field(&field), component(component), centering(field.layout().centering) {}
  /// \brief The variable `name` with values at `centering` (e.g. face values a
  /// solver keeps in a cell-shaped scratch field).
  ScalarVariable(std::string_view name, const core::Field& field, int component,
                 core::Centering centering)
      : name(name), field(&field), component(component), centering(centering) {}

  std::string_view name;
  const core::Field* field;
  int component;
  core::Centering centering;
};

/// \brief A pair of variable names (a, b): the structure factor ⟨δÛ_a δÛ_b*⟩.
struct VariablePair {
  std::string a;
  std::string b;
  friend bool operator==(const VariablePair&, const VariablePair&) = default;
  /// \brief "a,b": the pair's group name in output files.
  [[nodiscard]] std::string name() const { return a + "," + b; }
};

/// \brief Writes the pairs as the string-array attributes `pairs_a` and `pairs_b` of `group`.
void write_pair_attributes(io::H5File& file, const std::string& group, const std::vector<VariablePair>& pairs);
/// \brief True if `group`'s `pairs_a`, `pairs_b` attributes name exactly `pairs`, in order.
[[nodiscard]] bool same_pair_attributes(const io::H5File& file, const std::string& group,
                                        const std::vector<VariablePair>& pairs);

/// \brief How FFTW plans. kEstimate (the default) picks a plan by heuristics
/// in microseconds and always the same one, so results are reproducible to
/// the bit across runs and after a restart. kMeasure times candidate plans
/// (seconds for 64³, once) and is usually faster per transform, but the plan
/// it picks can differ from run to run, and with it the last bits of S(k).
enum class FftPlanning { kEstimate, kMeasure };

/// \brief What a StructureFactor accumulates.
struct StructureFactorParams {
  std::vector<VariablePair> pairs;  ///< e.g. {{"rho","rho"}, {"vx","vx"}, {"rho","vx"}}
  /// \brief Snapshots per batch for the standard errors; 0: expected_snapshots / 20
  /// (at least 1), which gives at least 20 batches.
  std::int64_t batch_size = 0;
  std::int64_t expected_snapshots = 0;  ///< snapshots the run will take (for batch_size = 0)
  FftPlanning planning = FftPlanning::kEstimate;
};

/// \brief A |k| shell of the structure factor.
struct KShell {
  int bin = 0;              ///< b: the shell holds (b − ½)Δk ≤ |k| < (b + ½)Δk
  double k_lo = 0.0;        ///< (b − ½)Δk (1/length)
  double k_hi = 0.0;        ///< (b + ½)Δk (1/length)
  double k_mean = 0.0;      ///< mean |k| of the shell's modes (1/length)
  std::int64_t count = 0;   ///< modes of the full spectrum in the shell
};

/// \brief The estimates of a StructureFactor at one moment, replicated on
/// every rank (StructureFactor::estimate()): mean and standard error per
/// mode and pair, in canonical order with k = 0 left out, and shell averages.
class StructureFactorEstimate {
 public:
  [[nodiscard]] const std::vector<VariablePair>& pairs() const { return pairs_; }
  /// \brief Index of the pair (a, b); throws if it was not accumulated.
  [[nodiscard]] int pair_index(std::string_view a, std::string_view b) const;
  [[nodiscard]] std::int64_t snapshots() const { return snapshots_; }
  [[nodiscard]] std::int64_t batches() const { return batches_; }
  [[nodiscard]] std::int64_t batch_size() const { return batch_size_; }

  /// \brief Stored modes (half spectrum, canonical order, k = 0 left out).
  [[nodiscard]] std::size_t num_modes() const { return modes_.size(); }
  /// \brief Mode numbers (m_x, m_y, m_z) of stored mode i.
  [[nodiscard]] const std::array<int, 3>& mode(std::size_t i) const { return modes_[i]; }
  /// \brief Wavevector k of stored mode i (1/length).
  [[nodiscard]] std::array<double, 3> wavevector(std::size_t i) const;
  /// \brief Number of full-spectrum modes stored mode i stands for (1 or 2: k and −k).
  [[nodiscard]] int multiplicity(std::size_t i) const { return multiplicity_[i]; }
  /// \brief Mean S_ab of stored mode i (S's units: variable_a × variable_b × volume).
  [[nodiscard]] std::complex<double> mean(int pair, std::size_t i) const {
    return {values_[slot(pair, i)], values_[slot(pair, i) + 1]};
  }
  /// \brief Standard error of Re S_ab of stored mode i (NaN below 2 batches).
  [[nodiscard]] double standard_error(int pair, std::size_t i) const { return values_[slot(pair, i) + 2]; }
  /// \brief Standard error of Im S_ab of stored mode i.
  [[nodiscard]] double standard_error_imag(int pair, std::size_t i) const {
    return values_[slot(pair, i) + 3];
  }

  /// \brief Index of any mode (any integers; aliases are wrapped) among the
  /// stored ones, and whether S at `mode` is the complex conjugate of the
  /// stored value (mode in the other half). Throws for k = 0 or a nonzero
  /// mode number along an inactive direction.
  [[nodiscard]] std::pair<std::size_t, bool> find(const std::array<int, 3>& mode) const;
  /// \brief Re S_ab at any mode ≠ 0.
  [[nodiscard]] double mean(int pair, const std::array<int, 3>& mode) const;
  /// \brief Im S_ab at any mode ≠ 0.
  [[nodiscard]] double mean_imag(int pair, const std::array<int, 3>& mode) const;
  /// \brief Standard error of Re S_ab at any mode ≠ 0.
  [[nodiscard]] double standard_error(int pair, const std::array<int, 3>& mode) const;
  /// \brief Standard error of Im S_ab at any mode ≠ 0.
  [[nodiscard]] double standard_error_imag(int pair, const std::array<int, 3>& mode) const;

  /// \brief The non-empty |k| shells, ascending.
  [[nodiscard]] const std::vector<KShell>& shells() const { return shells_; }
  /// \brief Average of Re S_ab over shell s (all modes of the full spectrum in it).
  [[nodiscard]] double shell_mean(int pair, std::size_t s) const {
    return shell_values_[2 * (static_cast<std::size_t>(pair) * shells_.size() + s)];
  }
  /// \brief Batch-means standard error of shell_mean.
  [[nodiscard]] double shell_standard_error(int pair, std::size_t s) const {
    return shell_values_[2 * (static_cast<std::size_t>(pair) * shells_.size() + s) + 1];
  }

 private:
  friend class StructureFactor;
  [[nodiscard]] std::size_t slot(int pair, std::size_t i) const {
    return 4 * (i * pairs_.size() + static_cast<std::size_t>(pair));
  }

  std::array<int, 3> cells_{1, 1, 1};
  std::array<double, 3> length_{1, 1, 1};
  std::vector<VariablePair> pairs_;
  std::int64_t snapshots_ = 0, batches_ = 0, batch_size_ = 1;
  std::vector<std::array<int, 3>> modes_;
  std::vector<int> multiplicity_;
  std::vector<double> values_;  // per mode, per pair: mean re, mean im, se re, se im
  std::vector<KShell> shells_;
  std::vector<double> shell_values_;  // per pair, per shell: mean, se
};

/// \brief Accumulates static structure factors S_ab(k) over snapshots of
/// distributed fields. Plans and buffers are made once, in the constructor
/// (collective); add_snapshot allocates nothing after the first call per
/// centering. Every member function is collective over the decomposition's
/// communicator unless it says otherwise, the destructor included (it frees
/// the accumulator's own duplicate of the communicator: destroy accumulators
/// in the same order on every rank). The decomposition need not outlive it.
class StructureFactor {
 public:
  /// \throws Error(kConfig) without pairs, with a name containing ',' or '/',
  /// on a grid with no active direction, or with batch_size < 0.
  StructureFactor(const core::Decomposition& decomposition, StructureFactorParams params);
  ~StructureFactor();
  StructureFactor(StructureFactor&&) noexcept;
  StructureFactor& operator=(StructureFactor&&) noexcept;
  StructureFactor(const StructureFactor&) = delete;
  StructureFactor& operator=(const StructureFactor&) = delete;

  /// \brief Adds one snapshot. Every variable a pair names must be among
  /// `variables` (others are ignored), on a field of this rank's box.
  /// \throws Error(kRuntime) for a missing variable or a mismatched field.
  void add_snapshot(std::span<const ScalarVariable> variables);
  void add_snapshot(std::initializer_list<ScalarVariable> variables) {
    add_snapshot(std::span<const ScalarVariable>(variables.begin(), variables.size()));
  }

  /// \brief The accumulated pairs (local).
  [[nodiscard]] const std::vector<VariablePair>& pairs() const;
  /// \brief Distinct variable names the pairs use, in order of first use (local).
  [[nodiscard]] const std::vector<std::string>& variables() const;
  /// \brief Index of pair (a, b); throws if it is not accumulated (local).
  [[nodiscard]] int pair_index(std::string_view a, std::string_view b) const;
  [[nodiscard]] std::int64_t snapshots() const;   ///< local
  [[nodiscard]] std::int64_t batches() const;     ///< complete batches (local)
  [[nodiscard]] std::int64_t batch_size() const;  ///< snapshots per batch (local)
  /// \brief True if the transforms run through fftw3-mpi (more than one rank
  /// and at least two active directions); false for serial FFTW, including the
  /// gathered 1D case (local).
  [[nodiscard]] bool uses_fftw_mpi() const;

  /// \brief Every estimate, replicated on every rank (gathers all modes).
  [[nodiscard]] StructureFactorEstimate estimate() const;
  /// \brief Re S_ab at one mode (any mode ≠ 0, see StructureFactorEstimate::find),
  /// on every rank; NaN before the first snapshot.
  [[nodiscard]] double mean(int pair, const std::array<int, 3>& mode) const;
  /// \brief Im S_ab at one mode, on every rank.
  [[nodiscard]] double mean_imag(int pair, const std::array<int, 3>& mode) const;
  /// \brief Standard error of Re S_ab at one mode, on every rank.
  [[nodiscard]] double standard_error(int pair, const std::array<int, 3>& mode) const;

  /// \brief Writes the estimates under `group` (created if missing):
  ///
  ///     <group>/            attributes snapshots, batches, batch_size (int64),
  ///                         cell_volume ΔV, volume V (doubles), cells, dimension,
  ///                         pairs ("a,b"), pairs_a, pairs_b (strings),
  ///                         convention (a sentence: normalisation, signs, modes)
  ///     <group>/mode_x|y|z  int64 mode numbers of the stored modes (canonical
  ///                         order, k = 0 left out)
  ///     <group>/k_x|y|z, k  wavevector components and |k| (1/length)
  ///     <group>/multiplicity  int64, 1 or 2 (k and −k)
  ///     <group>/<a,b>/mean_re, mean_im, stderr_re, stderr_im   per stored mode
  ///     <group>/shell_bin, shell_k_lo, shell_k_hi, shell_k_mean, shell_count
  ///     <group>/<a,b>/shell_mean, shell_stderr
  ///
  /// Per-mode datasets are written collectively from every rank's part.
  void write(io::H5File& file, const std::string& group) const;

  /// \brief Saves the accumulators under `group` for a restart.
  void save(io::H5File& file, const std::string& group) const;
  /// \brief Restores what save() wrote. On the same rank count the run then
  /// continues bit for bit (with FftPlanning::kEstimate); any rank count can
  /// read the file. \throws Error(kIo) if the grid, pairs or batch size differ.
  void restore(const io::H5File& file, const std::string& group);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fluctus::analysis
