// Throughput of the random numbers the continuum solver draws every step:
// Rng::fill_normal in blocks of ~4096 normals (26 per cell for the LLNS
// stochastic fluxes, or one per id), the scalar Rng::normal, fill_uniform, and
// for reference GSL's Mersenne twister with its ziggurat, all in one binary.
// Items are normals (or uniforms); Google Benchmark reports them per second.
//
//   bench/bench_rng --benchmark_min_time=0.5
//
// ns per normal = 1e9 / items_per_second.
#include <benchmark/benchmark.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <Random123/philox.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "fluctus/core/detail/rng_kernels.hpp"
#include "fluctus/core/rng.hpp"

namespace {

using fluctus::core::Rng;
using fluctus::core::RngPurpose;
using fluctus::core::detail::SimdIsa;

constexpr std::uint32_t kNormalsPerCell = 26;
constexpr std::size_t kCells = 4096 / kNormalsPerCell;  // 157 cells, 4082 normals per call
constexpr std::size_t kBlock = 4096;

// Selects the instruction set of the fill kernels for one benchmark; the
// argument is a detail::SimdIsa, -1 for the machine's default.
bool select_isa(benchmark::State& state) {
  static const SimdIsa best = fluctus::core::detail::simd_isa();
  const auto arg = state.range(0);
  const SimdIsa isa = arg < 0 ? best : static_cast<SimdIsa>(arg);
  if (!fluctus::core::detail::simd_isa_available(isa)) {
    state.SkipWithError("instruction set not available on this machine");
    return false;
  }
  fluctus::core::detail::set_simd_isa(isa);
  state.SetLabel(fluctus::core::detail::simd_isa_name(isa));
  return true;
}

void isa_args(benchmark::internal::Benchmark* b) {
  b->ArgName("isa");
  for (int isa : {-1, 0, 1, 2}) b->Arg(isa);
}

// 157 cells x 26 normals: rows of 157 ids, one row per draw index.
void BM_FillNormalCells(benchmark::State& state) {
  if (!select_isa(state)) return;
  const Rng rng(1);
  std::vector<double> out(kCells * kNormalsPerCell);
  std::uint32_t step = 0;
  for (auto _ : state) {
    rng.fill_normal(RngPurpose::kContinuumNoise, 1000, kCells, kNormalsPerCell, step++, 0,
                    out.data(), kCells);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(out.size()));
}
BENCHMARK(BM_FillNormalCells)->Apply(isa_args);

// 4096 ids x 1 normal (the white-noise probe's row fill): half of each Philox block is unused.
void BM_FillNormalOnePerId(benchmark::State& state) {
  if (!select_isa(state)) return;
  const Rng rng(1);
  std::vector<double> out(kBlock);
  std::uint32_t step = 0;
  for (auto _ : state) {
    rng.fill_normal(RngPurpose::kNoiseProbe, 1000, kBlock, 1, step++, 0, out.data(), 0);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(out.size()));
}
BENCHMARK(BM_FillNormalOnePerId)->Apply(isa_args);

// 157 cells x 26 uniforms.
void BM_FillUniformCells(benchmark::State& state) {
  if (!select_isa(state)) return;
  const Rng rng(1);
  std::vector<double> out(kCells * kNormalsPerCell);
  std::uint32_t step = 0;
  for (auto _ : state) {
    rng.fill_uniform(RngPurpose::kParticleInit, 1000, kCells, kNormalsPerCell, step++, 0,
                     out.data(), kCells);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(out.size()));
}
BENCHMARK(BM_FillUniformCells)->Apply(isa_args);

// The scalar call, 4096 normals (one per id) per iteration.
void BM_ScalarNormal(benchmark::State& state) {
  const Rng rng(1);
  std::vector<double> out(kBlock);
  std::uint32_t step = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < kBlock; ++i)
      out[i] = rng.normal(RngPurpose::kContinuumNoise, 1000 + i, step, 0, 0);
    ++step;
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kBlock));
}
BENCHMARK(BM_ScalarNormal);

// GSL: MT19937 + gsl_ran_gaussian_ziggurat, 4096 normals per iteration.
void BM_GslMt19937Ziggurat(benchmark::State& state) {
  gsl_rng* r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 1);
  std::vector<double> out(kBlock);
  for (auto _ : state) {
    for (std::size_t i = 0; i < kBlock; ++i) out[i] = gsl_ran_gaussian_ziggurat(r, 1.0);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  gsl_rng_free(r);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kBlock));
}
BENCHMARK(BM_GslMt19937Ziggurat);

// The raw generators, in Philox blocks (4 x 32 bits) per second: Random123's
// scalar r123::Philox4x32 against the batched kernel.
void BM_PhiloxScalarRandom123(benchmark::State& state) {
  const r123::Philox4x32 philox;
  // The same counters as BM_PhiloxBatched, read from memory so that none folds away.
  std::vector<std::uint32_t> c0(kBlock, 0), c1(kBlock), c2(kBlock, 0), c3(kBlock, 0);
  for (std::size_t i = 0; i < kBlock; ++i) c1[i] = static_cast<std::uint32_t>(i);
  std::vector<std::uint64_t> w01(kBlock), w23(kBlock);
  std::uint32_t step = 0;
  for (auto _ : state) {
    std::fill(c3.begin(), c3.end(), step++);
    benchmark::DoNotOptimize(c0.data());
    benchmark::DoNotOptimize(c2.data());
    for (std::size_t i = 0; i < kBlock; ++i) {
      const auto b = philox({{c0[i], c1[i], c2[i], c3[i]}}, {{1, 2}});
      w01[i] = b[0] | (std::uint64_t{b[1]} << 32);
      w23[i] = b[2] | (std::uint64_t{b[3]} << 32);
    }
    benchmark::DoNotOptimize(w01.data());
    benchmark::DoNotOptimize(w23.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kBlock));
}
BENCHMARK(BM_PhiloxScalarRandom123);

void BM_PhiloxBatched(benchmark::State& state) {
  if (!select_isa(state)) return;
  const auto isa = fluctus::core::detail::simd_isa();
  std::vector<std::uint32_t> c0(kBlock, 0), c1(kBlock), c2(kBlock, 0), c3(kBlock, 0);
  for (std::size_t i = 0; i < kBlock; ++i) c1[i] = static_cast<std::uint32_t>(i);
  std::vector<std::uint64_t> w01(kBlock), w23(kBlock);
  std::uint32_t step = 0;
  for (auto _ : state) {
    std::fill(c3.begin(), c3.end(), step++);
    fluctus::core::detail::philox4x32_10_batch(isa, 1, 2, c0.data(), c1.data(), c2.data(),
                                               c3.data(), w01.data(), w23.data(), kBlock);
    benchmark::DoNotOptimize(w01.data());
    benchmark::DoNotOptimize(w23.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kBlock));
}
BENCHMARK(BM_PhiloxBatched)->Apply(isa_args);

}  // namespace

BENCHMARK_MAIN();
