/// \file simulation.hpp
/// \brief The run: builds the components a deck names on a shared grid,
/// decomposition and RNG, runs the time loop, and writes progress, diagnostics,
/// fields and checkpoints. The same object serves the driver and embedding codes.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/log.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/core/timers.hpp"
#include "fluctus/core/units.hpp"
#include "fluctus/sim/component.hpp"

namespace fluctus::io {
class TimeSeries;
}

namespace fluctus::sim {

/// \brief The deck keys every run has ([run], [grid], [output], [log], [units]).
void declare_core_keys(core::Schema& schema);
/// \brief The keys of `deck`: the core keys plus those of every registered
/// component whose section the deck has.
[[nodiscard]] core::Schema schema_for(const core::Config& deck, const Registry& registry);
/// \brief Every key fluctus knows (core and all registered components), for the reference docs.
[[nodiscard]] core::Schema full_schema(const Registry& registry);
/// \brief The schema as a Markdown reference (one table per section).
[[nodiscard]] std::string schema_markdown(const core::Schema& schema);

/// \brief Parameters of the `[run]`, `[output]` and `[log]` sections.
struct RunParams {
  std::string name = "fluctus";       ///< prefix of every output file
  std::int64_t steps = 0;             ///< last step number of the run
  double dt = 0;                      ///< time step (time units)
  std::uint32_t seed = 1;             ///< the key of every random number
  std::string output_dir = "out";
  std::int64_t output_every = 0;      ///< field output interval in steps (0: final state only)
  std::int64_t checkpoint_every = 0;  ///< checkpoint interval (0: final checkpoint only)
  int keep_checkpoints = 2;
  std::int64_t diagnostics_every = 10;
  std::int64_t progress_every = 100;
  core::LogLevel log_level = core::LogLevel::kInfo;
};

/// \brief A simulation built from a deck.
///
///     core::Config deck = core::Config::from_file("run.toml");
///     sim::Simulation s(std::move(deck), core::Comm::world());
///     s.run();
class Simulation {
 public:
  /// \brief Validates the deck against the registry's schema and builds every
  /// component it names. \throws Error (kConfig) naming deck, line and key.
  Simulation(core::Config deck, core::Comm comm, const Registry& registry = builtin_registry());
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// \brief Continues from a checkpoint written by a run of the same deck
  /// (run.steps, run.name, output.* and log.* may differ). Collective.
  /// \throws Error (kConfig) naming the first other key that differs.
  void restart(const std::string& checkpoint_path);
  /// \brief Steps until run.steps, with output, checkpoints and progress; prints
  /// the timing table at the end. \throws Error (kNumerical) if a component
  /// reports a fault, after writing `<name>_fault_<step>.h5`.
  void run();
  /// \brief One step of every component (no output). Checks for faults.
  void step();
  /// \brief Writes the field file (and its XDMF) of the current step.
  void write_output();
  /// \brief Writes a checkpoint of the current step and rotates old ones.
  void write_checkpoint();
  /// \brief Rewrites the diagnostics time series file.
  void write_diagnostics();

  [[nodiscard]] std::int64_t step_count() const { return step_; }
  [[nodiscard]] double time() const { return time_; }
  [[nodiscard]] const RunParams& params() const { return params_; }
  [[nodiscard]] const core::Config& deck() const { return deck_; }
  [[nodiscard]] const core::Decomposition& decomposition() const { return *decomposition_; }
  [[nodiscard]] const core::Log& log() const { return log_; }
  [[nodiscard]] const io::TimeSeries& diagnostics() const { return *series_; }
  /// \brief The component built from deck section `name`, or nullptr.
  [[nodiscard]] Component* component(const std::string& name) const;
  /// \brief Current observables of every component, in a fixed order.
  [[nodiscard]] std::vector<std::pair<std::string, double>> observables() const;
  /// \brief Paths of the files written so far (rank 0's view), in order.
  [[nodiscard]] const std::vector<std::string>& files_written() const { return files_; }
  /// \brief Identity of the run: a hash (16 hex digits) of every deck key a
  /// restart may not change; stored in its checkpoints, which the rotation
  /// deletes only for this id.
  [[nodiscard]] std::string run_id() const;
  /// \brief Path of the field file for a step.
  [[nodiscard]] std::string output_path(std::int64_t step) const;

 private:
  void record_diagnostics();
  void write_fault_file();
  /// Rank 0: removes this run's partial files left by a killed run.
  void remove_stale_partial_files() const;
  /// Writes the fields of the current step to `path` (collective).
  void write_field_file(const std::string& path);
  [[nodiscard]] std::string fault_path() const;

  core::Config deck_;
  RunParams params_;
  core::UnitSystem units_;
  core::Log log_;
  core::Timers timers_;
  std::unique_ptr<core::Decomposition> decomposition_;
  core::Rng rng_;
  Registry registry_;  // a copy: the default argument is a temporary
  std::vector<std::unique_ptr<Component>> components_;
  std::unique_ptr<io::TimeSeries> series_;
  std::vector<std::string> files_;
  std::vector<std::string> checkpoints_;
  std::int64_t step_ = 0;
  double time_ = 0.0;
  std::int64_t last_output_ = -1, last_checkpoint_ = -1;
};

}  // namespace fluctus::sim
