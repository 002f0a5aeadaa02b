// DSMC particle-steps per second (stream + specular walls + sort + NTC
// collisions) in a closed 3D box, 10 particles per cell, cell = λ/2, Δt = 0.14
// mean collision times, one rank. Counters: particle-steps/s, the time per
// particle-step of each phase (ns), collisions per particle-step, and the
// bytes held per particle (ParticleStore + the model's per-cell state).
// Run from a Release tree: `bench/bench_dsmc --benchmark_min_time=2`.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>

#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"

namespace {

using namespace fluctus;
using namespace fluctus::particles;
using Clock = std::chrono::steady_clock;

void BM_DsmcStep(benchmark::State& state) {
  const auto target = static_cast<double>(state.range(0));
  constexpr double kPerCell = 10.0, kLambda = 2.0;  // Δx = 1
  // A near-cubic box of target / 10 cells.
  const int nx = static_cast<int>(std::lround(std::cbrt(target / kPerCell)));
  const int nz = static_cast<int>(std::lround(target / kPerCell / (double(nx) * nx)));
  const core::Grid cells({nx, nx, nz}, {double(nx), double(nx), double(nz)});
  DsmcParams p;
  const double n_phys = 1.0 / (std::sqrt(2.0) * std::numbers::pi * kLambda);
  p.n_eff = n_phys / kPerCell;
  const core::Rng rng(1);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::specular()), p,
            std::make_unique<NtcHardSphere>(p, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = kPerCell;
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  const double tau = kLambda / std::sqrt(8.0 / std::numbers::pi);
  const double dt = 0.14 * tau;
  for (int s = 0; s < 10; ++s) dsmc.step(dt);  // v_r,max settles, the store is sorted
  double t_stream = 0, t_sort = 0, t_collide = 0;
  std::uint64_t collisions = 0, steps = 0;
  for (auto _ : state) {
    const auto a = Clock::now();
    (void)dsmc.stream(dt);
    const auto b = Clock::now();
    dsmc.sort();
    const auto c = Clock::now();
    collisions += dsmc.collide(dt).collisions;
    const auto d = Clock::now();
    t_stream += std::chrono::duration<double>(b - a).count();
    t_sort += std::chrono::duration<double>(c - b).count();
    t_collide += std::chrono::duration<double>(d - c).count();
    ++steps;
  }
  const double ps = static_cast<double>(dsmc.store().size()) * static_cast<double>(steps);
  state.SetItemsProcessed(static_cast<std::int64_t>(ps));
  state.counters["particles"] = static_cast<double>(dsmc.store().size());
  state.counters["Mpart_steps/s"] = ps / (t_stream + t_sort + t_collide) / 1e6;
  state.counters["ns_stream"] = 1e9 * t_stream / ps;
  state.counters["ns_sort"] = 1e9 * t_sort / ps;
  state.counters["ns_collide"] = 1e9 * t_collide / ps;
  state.counters["coll/part_step"] = 2.0 * static_cast<double>(collisions) / ps;
  state.counters["bytes/part"] = dsmc.bytes_per_particle();
}

BENCHMARK(BM_DsmcStep)->Arg(100000)->Arg(1000000)->Arg(10000000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
