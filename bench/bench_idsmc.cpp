// Grid-free particle fluids: particle-steps per second of "idsmc" and "shsd"
// (stream + periodic wraps + sort on the sampling cells + cell-list build +
// pair collisions) at 10^5 particles, D = 1, χ = 1, one rank. Two densities:
// n = 0.1 (dilute, ~0.4 candidates per particle) and n = 0.4 (the SHSD
// liquid-like case of the tests, ~1.7 candidates per particle); Δt = 0.02.
// Counters: particle-steps/s (thread CPU time and wall), ns per particle-step
// of stream, sort and collide, candidates and collisions per particle-step.
// Run from a Release tree: `bench/bench_idsmc --benchmark_min_time=2`.
//
// BM_GridFreeStepRanks: the same gas on a ParticleDomain over the world
// communicator (`mpirun -n 2 bench/bench_idsmc --benchmark_filter=Ranks`;
// fixed iteration counts keep the collectives in step): particle-steps per
// second per core from the thread CPU time summed over the ranks (equal to
// the one-rank rate if the ghost layer and migration cost nothing), the wall
// rate, the collide phase per particle-step (ghost exchange included), and
// the ghosts per rank as a fraction of its particles.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <string>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/isotropic_dsmc.hpp"
#include "fluctus/particles/stochastic_hard_spheres.hpp"
#include "mpi_benchmark_main.hpp"
#include "step_phases.hpp"

namespace {

using namespace fluctus;
using namespace fluctus::particles;
using Clock = std::chrono::steady_clock;
using bench::thread_cpu_seconds;

// D = 1, χ = 1.
DsmcParams gas_params() {
  DsmcParams p;
  p.diameter = 1.0;
  p.chi = 1.0;
  return p;
}

std::unique_ptr<CollisionModel> make_model(const char* model, const DsmcParams& p, const core::Grid& cells) {
  CollisionModelRegistry reg;
  register_builtin_collision_models(reg);
  return reg.create(model, p, cells);
}

// state.range(0): model (0 idsmc, 1 shsd); range(1): density × 1000.
void BM_GridFreeStep(benchmark::State& state) {
  const char* model = state.range(0) == 0 ? "idsmc" : "shsd";
  const double n = static_cast<double>(state.range(1)) / 1000.0, particles = 1e5;
  const double L = std::cbrt(particles / n);
  // Sampling/sort cells of size ~2 (the hydro grid a coupled run would use).
  const int nc = static_cast<int>(L / 2.0);
  const core::Grid cells({nc, nc, nc}, {L, L, L});
  const DsmcParams p = gas_params();
  const core::Rng rng(1);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p, make_model(model, p, cells), rng);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(particles);
  init_gas(dsmc.store(), cells, g, p.mass, rng, 0, g.num_particles);
  const double dt = 0.02;
  for (int s = 0; s < 5; ++s) dsmc.step(dt);
  bench::StepPhases t;
  for (auto _ : state) t.step(dsmc, dt);
  const double ps = static_cast<double>(dsmc.store().size()) * static_cast<double>(t.steps);
  state.SetItemsProcessed(static_cast<std::int64_t>(ps));
  state.SetLabel(model);
  state.counters["density"] = n;
  state.counters["Mpart_steps/s"] = ps / t.cpu() / 1e6;
  state.counters["Mpart_steps/s_wall"] = ps / t.wall / 1e6;
  state.counters["ns_stream"] = 1e9 * t.stream / ps;
  state.counters["ns_sort"] = 1e9 * t.sort / ps;
  state.counters["ns_collide"] = 1e9 * t.collide / ps;
  state.counters["candidates/ps"] = static_cast<double>(t.candidates) / ps;
  state.counters["collisions/ps"] = static_cast<double>(t.collisions) / ps;
}

BENCHMARK(BM_GridFreeStep)->Args({0, 100})->Args({1, 100})->Args({0, 400})->Args({1, 400})->Unit(benchmark::kMillisecond);

// As BM_GridFreeStep, on the world communicator (state.range as there).
void BM_GridFreeStepRanks(benchmark::State& state) {
  const char* model = state.range(0) == 0 ? "idsmc" : "shsd";
  const double n = static_cast<double>(state.range(1)) / 1000.0, particles = 1e5;
  const double L = std::cbrt(particles / n);
  const int nc = 2 * static_cast<int>(L / 4.0);  // even: 2 and 4 ranks split it evenly
  const core::Comm world = core::Comm::world();
  const core::Decomposition dec(core::Grid({nc, nc, nc}, {L, L, L}), world, {true, true, true});
  const ParticleDomain domain(dec);
  const DsmcParams p = gas_params();
  const core::Rng rng(1);
  Dsmc dsmc(domain, DomainBoundaries::all(FaceBoundary::periodic()), p, make_model(model, p, domain.local_cells()),
            rng);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(particles);
  const auto r = static_cast<std::uint64_t>(world.rank()), P = static_cast<std::uint64_t>(world.size());
  init_gas(dsmc.store(), domain.global_cells(), g, p.mass, rng, g.num_particles * r / P,
           g.num_particles * (r + 1) / P);
  dsmc.sort();
  const double dt = 0.02;
  for (int s = 0; s < 5; ++s) dsmc.step(dt);
  double t_cpu = 0, t_collide = 0, t_wall = 0, ghosts = 0;
  std::uint64_t steps = 0;
  for (auto _ : state) {
    world.barrier();
    const auto w0 = Clock::now();
    const double a = thread_cpu_seconds();
    (void)dsmc.stream(dt);
    dsmc.sort();
    const double c = thread_cpu_seconds();
    (void)dsmc.collide(dt);
    const double d = thread_cpu_seconds();
    world.barrier();
    t_wall += std::chrono::duration<double>(Clock::now() - w0).count();
    t_cpu += d - a;
    t_collide += d - c;
    const CellList* list = state.range(0) == 0 ? dynamic_cast<const IsotropicDsmc*>(dsmc.model())->cell_list()
                                               : dynamic_cast<const StochasticHardSpheres*>(dsmc.model())->cell_list();
    ghosts += static_cast<double>(list->ghosts()) / static_cast<double>(std::max<std::size_t>(1, dsmc.store().size()));
    ++steps;
  }
  const double ps = world.sum(static_cast<double>(dsmc.store().size())) * static_cast<double>(steps);
  const double cpu = world.sum(t_cpu), collide = world.sum(t_collide), wall = world.max(t_wall);
  state.SetItemsProcessed(static_cast<std::int64_t>(ps));
  state.SetLabel(std::string(model) + " on " + std::to_string(world.size()) + " rank(s)");
  state.counters["ranks"] = world.size();
  state.counters["Mpart_steps/s/core"] = ps / cpu / 1e6;
  state.counters["Mpart_steps/s_wall"] = ps / wall / 1e6;
  state.counters["ns_collide"] = 1e9 * collide / ps;
  state.counters["ghosts/particle"] = world.sum(ghosts) / world.size() / static_cast<double>(steps);
}
BENCHMARK(BM_GridFreeStepRanks)
    ->Args({0, 100})
    ->Args({1, 100})
    ->Args({0, 400})
    ->Args({1, 400})
    ->Iterations(60)
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) { return fluctus::bench::mpi_benchmark_main(argc, argv); }
