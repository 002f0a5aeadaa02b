/// \file mpi_benchmark_main.hpp
/// \brief main() for Google Benchmark binaries that run under mpirun: every
/// rank runs the same benchmarks (fixed iteration counts keep the collective
/// calls in step), rank 0 reports.
#pragma once

#include <benchmark/benchmark.h>

#include <vector>

#include "fluctus/core/comm.hpp"

namespace fluctus::bench {

/// \brief Ranks other than 0 run the same benchmarks and report nothing.
class SilentReporter : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>&) override {}
};

inline int mpi_benchmark_main(int argc, char** argv) {
  fluctus::core::MpiSession mpi(&argc, &argv);
  benchmark::Initialize(&argc, argv);
  if (fluctus::core::Comm::world().rank() != 0) {
    SilentReporter silent;
    benchmark::RunSpecifiedBenchmarks(&silent);
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  return 0;
}

}  // namespace fluctus::bench
