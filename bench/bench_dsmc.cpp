// DSMC particle-steps per second (stream + specular walls + sort + NTC
// collisions) in a closed 3D box, 10 particles per cell, cell = λ/2, Δt = 0.14
// mean collision times. Counters: particle-steps/s, the time per
// particle-step of each phase (ns, thread CPU time), collisions per particle-step, and the
// bytes held per particle (ParticleStore + the model's per-cell state).
// BM_DsmcStep: the one-process engine (Dsmc on a grid), one rank; the
// second argument 1 adds a bead (radius 2, M = 100) at the centre, so the
// difference is the cost of the structures' events and cut cells.
// BM_DsmcStepMpi: the MPI engine (Dsmc on a ParticleDomain) on every rank of
// the world, the same box split by the decomposition, 10^5-10^7 particles in
// total; the sort phase includes the migration. Per-core rate: all
// particle-steps over the CPU time summed over ranks.
// Run from a Release tree: `bench/bench_dsmc --benchmark_min_time=2`, and
// `mpirun -n 2 bench/bench_dsmc --benchmark_filter=Mpi`.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <numbers>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/structures/structure_set.hpp"
#include "mpi_benchmark_main.hpp"
#include "step_phases.hpp"

namespace {

using namespace fluctus;
using namespace fluctus::particles;

// The closed box of `target` particles, settled (v_r,max, a sorted store);
// with `bead`, a bead of radius 2 and mass 100 at its centre (the structures'
// events and cut cells on top of the same step).
struct Box {
  core::Grid cells;
  std::unique_ptr<Dsmc> dsmc;
  std::unique_ptr<structures::StructureSet> set;
  double dt = 0;
};
Box make_box(double target, bool bead) {
  constexpr double kPerCell = 10.0, kLambda = 2.0;  // Δx = 1
  // A near-cubic box of target / 10 cells.
  const int nx = static_cast<int>(std::lround(std::cbrt(target / kPerCell)));
  const int nz = static_cast<int>(std::lround(target / kPerCell / (double(nx) * nx)));
  Box b{core::Grid({nx, nx, nz}, {double(nx), double(nx), double(nz)}), nullptr, nullptr, 0};
  DsmcParams p;
  const double n_phys = 1.0 / (std::sqrt(2.0) * std::numbers::pi * kLambda);
  p.n_eff = n_phys / kPerCell;
  const core::Rng rng(1);
  const auto bc = DomainBoundaries::all(FaceBoundary::specular());
  b.dsmc = std::make_unique<Dsmc>(b.cells, bc, p, std::make_unique<NtcHardSphere>(p, b.cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = kPerCell;
  init_maxwellian(b.dsmc->store(), b.cells, init, p.mass, rng);
  if (bead) {
    structures::Bead s;
    s.position = {0.5 * nx + 0.1, 0.5 * nx - 0.2, 0.5 * nz + 0.3};
    s.radius = 2.0;
    s.mass = 100.0;
    b.set = std::make_unique<structures::StructureSet>(std::vector<structures::Bead>{s},
                                                       std::vector<structures::Piston>{});
    b.set->validate(b.cells, bc);
    b.set->exclude(b.dsmc->store(), b.cells);
    b.dsmc->set_stream_hook(b.set.get());
  }
  const double tau = kLambda / std::sqrt(8.0 / std::numbers::pi);
  b.dt = 0.14 * tau;
  for (int s = 0; s < 10; ++s) b.dsmc->step(b.dt);  // v_r,max settles, the store is sorted
  return b;
}

// range(0) particles; range(1) = 1: with a bead.
void BM_DsmcStep(benchmark::State& state) {
  Box box = make_box(static_cast<double>(state.range(0)), state.range(1) != 0);
  Dsmc& dsmc = *box.dsmc;
  const double dt = box.dt;
  bench::StepPhases t;
  for (auto _ : state) t.step(dsmc, dt);
  const double ps = static_cast<double>(dsmc.store().size()) * static_cast<double>(t.steps);
  state.SetItemsProcessed(static_cast<std::int64_t>(ps));
  state.counters["particles"] = static_cast<double>(dsmc.store().size());
  // Per core: particle-steps per second of this thread's CPU time; the wall
  // figure is lower whenever the core was shared.
  state.counters["Mpart_steps/s"] = ps / t.cpu() / 1e6;
  state.counters["Mpart_steps/s_wall"] = ps / t.wall / 1e6;
  state.counters["ns_stream"] = 1e9 * t.stream / ps;
  state.counters["ns_sort"] = 1e9 * t.sort / ps;
  state.counters["ns_collide"] = 1e9 * t.collide / ps;
  state.counters["coll/part_step"] = 2.0 * static_cast<double>(t.collisions) / ps;
  state.counters["bytes/part"] = dsmc.bytes_per_particle();
}

BENCHMARK(BM_DsmcStep)
    ->Args({100000, 0})
    ->Args({1000000, 0})
    ->Args({10000000, 0})
    ->Args({1000000, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_DsmcStepMpi(benchmark::State& state) {
  const auto target = static_cast<double>(state.range(0));
  constexpr double kPerCell = 10.0, kLambda = 2.0;  // Δx = 1
  const int nx = static_cast<int>(std::lround(std::cbrt(target / kPerCell)));
  const int nz = static_cast<int>(std::lround(target / kPerCell / (double(nx) * nx)));
  const core::Grid hydro({nx, nx, nz}, {double(nx), double(nx), double(nz)});
  const core::Comm comm = core::Comm::world();
  const core::Decomposition dec(hydro, comm, {false, false, false});
  const ParticleDomain domain(dec);
  DsmcParams p;
  const double n_phys = 1.0 / (std::sqrt(2.0) * std::numbers::pi * kLambda);
  p.n_eff = n_phys / kPerCell;
  const core::Rng rng(1);
  Dsmc dsmc(domain, DomainBoundaries::all(FaceBoundary::specular()), p,
            std::make_unique<NtcHardSphere>(p, domain.local_cells()), rng);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(std::llround(kPerCell * static_cast<double>(hydro.num_cells())));
  const auto r = static_cast<std::uint64_t>(comm.rank()), P = static_cast<std::uint64_t>(comm.size());
  init_gas(dsmc.store(), domain.global_cells(), g, p.mass, rng, g.num_particles * r / P, g.num_particles * (r + 1) / P);
  dsmc.sort();
  const double tau = kLambda / std::sqrt(8.0 / std::numbers::pi);
  const double dt = 0.14 * tau;
  for (int s = 0; s < 10; ++s) dsmc.step(dt);
  bench::StepPhases t;
  const std::uint64_t sent0 = dsmc.migration_totals().sent;
  comm.barrier();
  for (auto _ : state) {
    t.step(dsmc, dt);
    comm.barrier();  // (outside the timed phases; the wall rate below is the slowest rank's steps)
  }
  const double n_all = static_cast<double>(comm.sum(static_cast<std::int64_t>(dsmc.store().size())));
  const double ps = n_all * static_cast<double>(t.steps);
  const double cpu = comm.sum(t.cpu());
  const double sent = static_cast<double>(comm.sum(static_cast<std::int64_t>(dsmc.migration_totals().sent - sent0)));
  state.SetItemsProcessed(static_cast<std::int64_t>(ps));
  state.counters["ranks"] = comm.size();
  state.counters["particles"] = n_all;
  state.counters["Mpart_steps/s/core"] = ps / cpu / 1e6;
  state.counters["Mpart_steps/s_wall"] = ps / comm.max(t.wall) / 1e6;
  state.counters["ns_stream"] = 1e9 * comm.sum(t.stream) / ps;
  state.counters["ns_sort+migr"] = 1e9 * comm.sum(t.sort) / ps;
  state.counters["ns_collide"] = 1e9 * comm.sum(t.collide) / ps;
  state.counters["migr/part_step"] = sent / ps;
  state.counters["coll/part_step"] = 2.0 * static_cast<double>(comm.sum(static_cast<std::int64_t>(t.collisions))) / ps;
  state.counters["bytes/part"] = comm.sum(dsmc.bytes_per_particle() * static_cast<double>(dsmc.store().size())) / n_all;
}

// Fixed iteration counts keep the ranks' collectives in step.
BENCHMARK(BM_DsmcStepMpi)->Arg(100000)->Iterations(400)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DsmcStepMpi)->Arg(1000000)->Iterations(40)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DsmcStepMpi)->Arg(10000000)->Iterations(5)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) { return fluctus::bench::mpi_benchmark_main(argc, argv); }
