// An open box fed through all six faces by Maxwellian FaceSources holds the
// equilibrium of the gas outside (docs/theory.md §P3.3): a 6³ box of cells of
// λ/2 (λ = 2 at n = 1/(sqrt(2) π λ), d = m = k_B T = 1), every face open
// (leaving particles removed) with a source of that gas on it, NTC collisions,
// Δt = 0.2 τ; 20 particles per cell at equilibrium (4320). Start from the
// equilibrium state, 500 warm-up steps, then 20 batches of 500 steps (a batch
// is ~30 box-crossing times). Observables, per step: the particle count N
// (theory n V / N_ef), the temperature (2/3)⟨m v²/2⟩ (theory 1), and the
// density of the layer of cells along the faces over that of the inner 4³
// cells (theory 1: the sources must fill the face cells too, which is what
// the partial-step flight of injected particles does). σ from the batch
// means; pass within 4σ. Broken variant: v_n drawn from the Maxwellian
// instead of the flux-weighted distribution (the count is right, the
// velocities are too slow): the box runs cold and over-full, and fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/face_source.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "test_dsmc_support.hpp"

namespace fluctus::particles {
namespace {

struct Stat {
  double mean, sigma;
  [[nodiscard]] double z(double theory) const { return (mean - theory) / sigma; }
};

Stat batch_stat(const std::vector<double>& b) {
  double m = 0, v = 0;
  for (double x : b) m += x / static_cast<double>(b.size());
  for (double x : b) v += (x - m) * (x - m) / static_cast<double>(b.size() - 1);
  return {m, std::sqrt(v / static_cast<double>(b.size()))};
}

struct OpenBox {
  Stat count, kT, shell_over_core;
  double expected_count;
};

OpenBox run(bool flux_weighted) {
  const test::Gas gas;
  const int n_side = 6;
  const core::Grid cells({n_side, n_side, n_side}, {6.0, 6.0, 6.0});
  DsmcParams p;
  p.n_eff = gas.n_eff();
  const core::Rng rng(31337);
  const DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::open());
  std::vector<FaceSource> sources;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      FaceSourceParams s = FaceSourceParams::whole_face(cells, axis, side);
      s.number_density = gas.n_phys();
      s.key = static_cast<std::uint64_t>(2 * axis + side);
      s.flux_weighted = flux_weighted;
      sources.emplace_back(cells, s, p);
    }
  ParticleStore store(static_cast<std::size_t>(cells.num_cells()));
  MaxwellianInit init;
  init.particles_per_cell = gas.particles_per_cell;
  init_maxwellian(store, cells, init, p.mass, rng);
  std::uint64_t next_id = store.size();
  NtcHardSphere model(p, cells);
  const CellIndexer indexer(cells);
  const double dt = 0.2 * gas.tau();
  const int warm_up = 500, batches = 20, per_batch = 500;
  std::vector<double> bn, bt, bs;
  std::vector<double> cell_count(static_cast<std::size_t>(cells.num_cells()));
  double sum_n = 0, sum_t = 0;
  for (int s = 0, b = 0; b < batches; ++s) {
    const auto step = static_cast<std::uint32_t>(s);
    stream(store, cells, bc, dt, p.mass, rng, step, nullptr);
    for (const FaceSource& src : sources) src.inject(store, dt, step, next_id, rng, bc, nullptr);
    store.sort_by_cell(indexer);
    model.collide(store, CollisionContext{cells, rng, step, dt});
    if (s < warm_up) continue;
    const ParticleTotals t = totals(store, p.mass);
    sum_n += static_cast<double>(t.count);
    sum_t += (2.0 / 3.0) * t.kinetic_energy / static_cast<double>(t.count);
    for (std::size_t c = 0; c < cell_count.size(); ++c) cell_count[c] += store.cell_count(c);
    if ((s - warm_up + 1) % per_batch == 0) {
      bn.push_back(sum_n / per_batch);
      bt.push_back(sum_t / per_batch);
      double shell = 0, core = 0;
      int n_shell = 0, n_core = 0;
      for (int k = 0; k < n_side; ++k)
        for (int j = 0; j < n_side; ++j)
          for (int i = 0; i < n_side; ++i) {
            const bool outer = i == 0 || j == 0 || k == 0 || i == n_side - 1 || j == n_side - 1 || k == n_side - 1;
            const double c = cell_count[static_cast<std::size_t>((k * n_side + j) * n_side + i)];
            (outer ? shell : core) += c;
            ++(outer ? n_shell : n_core);
          }
      bs.push_back((shell / n_shell) / (core / n_core));
      sum_n = sum_t = 0;
      std::fill(cell_count.begin(), cell_count.end(), 0.0);
      ++b;
    }
  }
  return {batch_stat(bn), batch_stat(bt), batch_stat(bs),
          gas.n_phys() * cells.volume() / p.n_eff};
}

void print(const char* label, const OpenBox& r) {
  std::printf("%s: N %.2f +- %.2f (theory %.2f, z %.2f); k_B T %.5f +- %.5f (z %.2f); "
              "face-layer / inner density %.5f +- %.5f (z %.2f)\n",
              label, r.count.mean, r.count.sigma, r.expected_count, r.count.z(r.expected_count),
              r.kT.mean, r.kT.sigma, r.kT.z(1.0), r.shell_over_core.mean, r.shell_over_core.sigma,
              r.shell_over_core.z(1.0));
}

TEST(DsmcOpenBox, SourcesHoldTheEquilibrium) {
  const OpenBox r = run(true);
  print("open box, Maxwellian sources", r);
  EXPECT_LT(std::fabs(r.count.z(r.expected_count)), 4.0);
  EXPECT_LT(std::fabs(r.kT.z(1.0)), 4.0);
  EXPECT_LT(std::fabs(r.shell_over_core.z(1.0)), 4.0);
  // Error bars small enough to mean something: 0.5% in N and T.
  EXPECT_LT(r.count.sigma / r.expected_count, 0.005);
  EXPECT_LT(r.kT.sigma, 0.005);
}

TEST(DsmcOpenBox, MaxwellianNormalVelocityFails) {
  const OpenBox r = run(false);
  print("open box, v_n from the Maxwellian [broken]", r);
  EXPECT_GT(std::fabs(r.count.z(r.expected_count)), 4.0);
  EXPECT_GT(std::fabs(r.kT.z(1.0)), 4.0);
}

}  // namespace
}  // namespace fluctus::particles
