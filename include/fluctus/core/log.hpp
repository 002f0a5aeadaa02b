/// \file log.hpp
/// \brief Rank-0 logging and the periodic one-line progress report.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fluctus/core/comm.hpp"

namespace fluctus::core {

/// \brief How much the log says.
enum class LogLevel { kQuiet, kInfo, kDebug };

/// \brief Parses "quiet", "info", "debug"; throws Error otherwise.
[[nodiscard]] LogLevel parse_log_level(std::string_view name);

/// \brief Messages from rank 0 only: info and debug to `out`, warnings to `err`
/// (warnings are printed whatever the level, prefixed "warning: ").
class Log {
 public:
  explicit Log(Comm comm, LogLevel level = LogLevel::kInfo);
  Log(Comm comm, LogLevel level, std::ostream& out, std::ostream& err);

  void info(std::string_view message) const;
  void debug(std::string_view message) const;
  void warn(std::string_view message) const;
  [[nodiscard]] LogLevel level() const { return level_; }
  [[nodiscard]] Comm comm() const { return comm_; }

 private:
  Comm comm_;
  LogLevel level_;
  std::ostream* out_;
  std::ostream* err_;
};

/// \brief Every `every` steps (and at the last step), one parseable line of
/// `key=value` fields on rank 0:
///
///     progress step=200 time=2.000000e+00 wall_per_step=1.234e-03 steps_per_s=810.4 eta_s=12.3 noise_probe.mean=1.2e-03 ...
///
/// The observables are whatever the components register (Component::observables).
class Progress {
 public:
  /// \param every 0 turns the report off
  Progress(const Log& log, std::int64_t every, std::int64_t first_step, std::int64_t last_step);

  /// \brief True if a line is due after `step` (same on every rank).
  [[nodiscard]] bool due(std::int64_t step) const {
    return every_ > 0 && (step % every_ == 0 || step == last_step_);
  }
  /// \brief Prints the line for `step` (collective: wall times are reduced over ranks).
  void report(std::int64_t step, double time, const std::vector<std::pair<std::string, double>>& observables);
  /// \brief The line for the given values, without printing.
  [[nodiscard]] static std::string format(std::int64_t step, double time, double wall_per_step, double eta_s,
                                          const std::vector<std::pair<std::string, double>>& observables);

 private:
  const Log* log_;
  std::int64_t every_, first_step_, last_step_;
  std::chrono::steady_clock::time_point start_, last_;
  std::int64_t last_step_printed_;
};

}  // namespace fluctus::core
