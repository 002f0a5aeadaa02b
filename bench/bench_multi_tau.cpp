// Cost of one sample of analysis::MultiTauCorrelator (a 3-component series,
// p = 16, m = 2) against the maximum lag: constant (amortised), since the
// levels above 0 are visited every m^l samples. Items are samples.
//
//   bench/bench_multi_tau --benchmark_min_time=0.5
//
// ns per sample = 1e9 / items_per_second.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "fluctus/analysis/multi_tau_correlator.hpp"

namespace {

void BM_MultiTauAdd(benchmark::State& state) {
  fluctus::analysis::MultiTauParams p;
  p.components = 3;
  p.max_lag = state.range(0);
  p.block_length = fluctus::analysis::MultiTauCorrelator::block_length_for(p, 0, 1);
  fluctus::analysis::MultiTauCorrelator mt(p);
  // A smooth deterministic series: the cost does not depend on the values.
  std::vector<double> v(3);
  std::int64_t n = 0;
  for (auto _ : state) {
    const double t = 1e-3 * double(n++);
    v[0] = std::sin(t), v[1] = std::cos(t), v[2] = std::sin(2 * t);
    mt.add(v);
  }
  benchmark::DoNotOptimize(mt.correlation(1));
  state.SetItemsProcessed(state.iterations());
  state.counters["levels"] = mt.levels();
  state.counters["lags"] = double(mt.num_lags());
}
BENCHMARK(BM_MultiTauAdd)->Arg(100)->Arg(10000)->Arg(1000000)->Arg(100000000);

}  // namespace

BENCHMARK_MAIN();
