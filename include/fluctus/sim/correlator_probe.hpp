/// \file correlator_probe.hpp
/// \brief The `[correlator]` component: time autocorrelations (a VACF), mean-
/// square displacements and ∫C dt of observables of the components before it,
/// by analysis::MultiTauCorrelator, written next to the field files and
/// checkpointed so that a restart continues bit for bit.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fluctus/analysis/multi_tau_correlator.hpp"
#include "fluctus/sim/component.hpp"

namespace fluctus::sim {

/// \brief Parameters of the `[correlator]` section.
struct CorrelatorProbeParams {
  /// \brief One entry per series: the observable names of its components
  /// (one name: a scalar series; d names: C = d⁻¹ Σ_i ⟨v_i(t0) v_i(t0 + t)⟩).
  std::vector<std::vector<std::string>> series;
  std::int64_t every = 1;      ///< steps between samples (≥ 1)
  std::int64_t start = 0;      ///< first step whose values may be sampled
  std::int64_t max_lag = 1000; ///< longest lag, in samples
  int points = 16;             ///< p of the multi-tau levels
  int average = 2;             ///< m of the multi-tau levels
  std::int64_t blocks = 32;    ///< error blocks the run is split into (≥ 2)
};

/// \brief Samples observables of the earlier components (Component::observables,
/// global values) every `every` steps into one analysis::MultiTauCorrelator per
/// series, and writes `<output.dir>/<run.name>_correlator.h5` at every field
/// output and at the end (the cumulative estimate, overwritten each time):
///
///     /                        run attributes (software = "fluctus", deck, seed, ...)
///     /correlator/<series>/    MultiTauCorrelator::write's layout, plus attributes
///                              observables (the names), step, time, dt, every, start;
///                              <series> is the deck's entry, e.g. "bead0.vx,bead0.vy,bead0.vz"
///
/// The values of step n are sampled if n ≥ max(start, 1) and (n − start) is a
/// multiple of `every`; the lag unit is every × dt. The section must come
/// after the components it observes (components advance in deck order).
class CorrelatorProbe final : public Component {
 public:
  /// \throws Error(kConfig) for an unknown observable, an empty series, or a
  /// run too short for two error blocks.
  CorrelatorProbe(const ComponentContext& ctx, const CorrelatorProbeParams& params);
  ~CorrelatorProbe() override;

  /// \brief Declaration of `[correlator]` and the factory, for the registry.
  [[nodiscard]] static ComponentType type();

  [[nodiscard]] std::string name() const override { return "correlator"; }
  void advance(std::int64_t step, double time, double dt) override;
  /// \brief correlator.samples: the samples taken.
  void observables(std::vector<std::pair<std::string, double>>& out) const override;
  [[nodiscard]] std::vector<OutputField> output_fields() const override { return {}; }
  void save(io::H5File& file, const std::string& group) const override;
  void restore(const io::H5File& file, const std::string& group) override;
  [[nodiscard]] std::optional<Fault> check(std::int64_t) const override { return std::nullopt; }
  /// \brief Writes the correlator file (nothing before the first sample).
  std::vector<std::string> write_files(std::int64_t step, double time) override;

  /// \brief The correlator of series `i` (deck order), or nullptr before the
  /// first step (it is built when Δt is known).
  [[nodiscard]] const analysis::MultiTauCorrelator* correlator(std::size_t i) const {
    return i < correlators_.size() ? &correlators_[i] : nullptr;
  }
  /// \brief The deck's name of series `i` (its observables joined by commas).
  [[nodiscard]] const std::string& series_name(std::size_t i) const { return names_[i]; }
  [[nodiscard]] const std::string& path() const { return path_; }
  /// \brief True if the values of step `n` are sampled.
  [[nodiscard]] bool samples_step(std::int64_t n) const;

 private:
  /// Where a series component's value comes from: an earlier component and
  /// the position of the name in its observables().
  struct Source {
    std::size_t component;
    std::size_t index;
    std::string name;
  };
  void build(double sample_interval, std::int64_t block_length);
  [[nodiscard]] analysis::MultiTauParams correlator_params(std::size_t i, double sample_interval) const;

  const core::Decomposition* dec_;
  const core::Config* config_;
  const core::UnitSystem* units_;
  core::Timers* timers_;
  std::size_t phase_;
  CorrelatorProbeParams params_;
  std::vector<const Component*> components_;       ///< the observed components
  std::vector<std::vector<Source>> sources_;       ///< per series, per series component
  std::vector<std::string> names_;                 ///< per series
  std::int64_t block_length_ = 0;                  ///< from run.steps (or the checkpoint)
  double dt_ = 0;
  std::vector<analysis::MultiTauCorrelator> correlators_;
  // Scratch of a sample (no allocation once warm): each observed component's
  // observables, and a series' values.
  std::vector<std::vector<std::pair<std::string, double>>> observed_;
  std::vector<double> values_;
  std::string path_;
};

}  // namespace fluctus::sim
