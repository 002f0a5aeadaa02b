// Halo exchange of a 64³ cell field (5 components, 2 ghost layers) on the ranks
// of the run: `mpirun -n 2 bench/bench_halo`. Iteration counts are fixed so
// that every rank makes the same collective calls; rank 0 reports.
#include <benchmark/benchmark.h>

#include "mpi_benchmark_main.hpp"

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"

namespace {

void BM_HaloExchange(benchmark::State& state) {
  using namespace fluctus;
  const int n = static_cast<int>(state.range(0)), ghost = static_cast<int>(state.range(1));
  core::Decomposition dec(core::Grid({n, n, n}, {1.0 * n, 1.0 * n, 1.0 * n}), core::Comm::world(),
                          {true, true, true});
  core::Field f = dec.make_field({"rho", "jx", "jy", "jz", "E"}, ghost);
  f.fill(1.0);
  dec.exchange_halos(f);  // allocates the buffers once
  for (auto _ : state) {
    dec.exchange_halos(f);
    benchmark::DoNotOptimize(f.component(0));
  }
  const auto& L = f.layout();
  const double ghost_values = double(L.volume() - static_cast<std::size_t>(L.box.count())) * f.num_components();
  state.counters["ranks"] = dec.size();
  state.counters["ghost_MB_per_exchange"] = ghost_values * 8 / 1e6;
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * ghost_values * 8));
}
BENCHMARK(BM_HaloExchange)->Args({64, 2})->Args({64, 1})->Args({32, 2})->Iterations(200)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) { return fluctus::bench::mpi_benchmark_main(argc, argv); }
