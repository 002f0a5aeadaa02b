/// \file step_phases.hpp
/// \brief Thread CPU time of the phases of particle steps, for the bench/ binaries.
#pragma once

#include <chrono>
#include <cstdint>
#include <ctime>

#include "fluctus/particles/dsmc.hpp"

namespace fluctus::bench {

/// \brief CPU time of this thread (s): on a shared machine the wall clock also
/// counts the time the scheduler gave to other processes.
inline double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// \brief Sums, over the steps it runs, the thread CPU time of each phase of
/// Dsmc::step (stream, sort with any migration, collide; s), the wall time
/// of the steps (s) and the collision counts.
struct StepPhases {
  double stream = 0, sort = 0, collide = 0, wall = 0;
  std::uint64_t steps = 0, candidates = 0, collisions = 0;

  [[nodiscard]] double cpu() const { return stream + sort + collide; }
  /// \brief One step of `dsmc`, timed phase by phase.
  void step(particles::Dsmc& dsmc, double dt) {
    const auto w0 = std::chrono::steady_clock::now();
    const double a = thread_cpu_seconds();
    (void)dsmc.stream(dt);
    const double b = thread_cpu_seconds();
    dsmc.sort();
    const double c = thread_cpu_seconds();
    const particles::CollisionStats s = dsmc.collide(dt);
    const double d = thread_cpu_seconds();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    stream += b - a;
    sort += c - b;
    collide += d - c;
    candidates += s.candidates;
    collisions += s.collisions;
    ++steps;
  }
};

}  // namespace fluctus::bench
