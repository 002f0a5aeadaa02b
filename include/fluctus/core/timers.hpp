/// \file timers.hpp
/// \brief Named wall-clock phase timers and the end-of-run timing table.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"

namespace fluctus::core {

/// \brief Accumulates wall time per named phase ("llns", "output", ...). A
/// phase "a.b" is a part of phase "a" (timed inside it): the table lists it
/// indented under "a", and its share counts within a's, not in addition to it.
class Timers {
 public:
  /// \brief Adds the time from construction to destruction to one phase.
  class Scope {
   public:
    Scope(Timers& timers, std::size_t phase)
        : timers_(&timers), phase_(phase), start_(std::chrono::steady_clock::now()) {}
    ~Scope() { timers_->add(phase_, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count()); }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    Timers* timers_;
    std::size_t phase_;
    std::chrono::steady_clock::time_point start_;
  };

  /// \brief The id of a phase, created on first use (not for hot loops: look it up once).
  [[nodiscard]] std::size_t phase(const std::string& name);
  [[nodiscard]] Scope scope(const std::string& name) { return Scope(*this, phase(name)); }
  void add(std::size_t phase, double seconds) { seconds_[phase] += seconds; }
  [[nodiscard]] double seconds(const std::string& name) const;

  /// \brief One row per phase with min/avg/max over ranks (seconds) and the share
  /// of `total_seconds` taken by the average. Collective; every rank must have
  /// used the same phases (names are agreed from rank 0).
  [[nodiscard]] std::string table(Comm comm, double total_seconds) const;

 private:
  std::vector<std::string> names_;
  std::vector<double> seconds_;
};

}  // namespace fluctus::core
