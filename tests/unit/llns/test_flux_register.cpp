// The flux register of the collocated LLNS solver records, per chosen face, the
// time-integrated fluxes exactly as the RK3 step applied them: the change of
// mass, momentum and energy of any block of cells over a step equals the
// registered fluxes through the block's faces (to round-off), with noise on.
#include <gtest/gtest.h>

#include <cmath>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"

using namespace fluctus;

TEST(FluxRegister, BlockBalanceMatchesRegisteredFluxes) {
  // 2D periodic box; the block is cells [4, 10) × [3, 7).
  const core::Grid grid({16, 12, 1}, {32.0, 24.0, 400.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
  llns::LlnsParams p;
  llns::CollocatedRK3 solver(dec, p);
  solver.set_seed(3);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(3));
  const int i0 = 4, i1 = 10, j0 = 3, j1 = 7;
  llns::FluxRegister& reg = solver.flux_register();
  for (int j = j0; j < j1; ++j) {
    reg.add_face({0, {i0, j, 0}});  // low x-face of the block
    reg.add_face({0, {i1, j, 0}});  // high x-face (the low face of cell i1)
  }
  for (int i = i0; i < i1; ++i) {
    reg.add_face({1, {i, j0, 0}});
    reg.add_face({1, {i, j1, 0}});
  }
  auto block_totals = [&] {
    std::array<double, 5> t{};
    for (int c = 0; c < 5; ++c)
      for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) t[c] += U(c, i, j, 0);
    return t;
  };
  const double dt = 0.5 * solver.stable_dt(U, 1.0);
  for (int step = 0; step < 5; ++step) {
    const auto before = block_totals();
    solver.advance(U, dt, step);
    const auto after = block_totals();
    // Σ ΔU ΔV = Σ_faces ±Φ × face area; with ΔV = Δx Δy Δz: ΔU sums to Φ_in − Φ_out over Δx (x-faces) or Δy.
    std::array<double, 5> predicted{};
    for (std::size_t n = 0; n < reg.faces().size(); ++n) {
      const auto& f = reg.faces()[n];
      const bool low = f.dir == 0 ? f.cell[0] == i0 : f.cell[1] == j0;
      const double inv_h = 1.0 / grid.dx(f.dir);
      for (int c = 0; c < 5; ++c) predicted[c] += (low ? 1.0 : -1.0) * reg.flux(n, c) * inv_h;
    }
    for (int c = 0; c < 5; ++c) {
      const double scale = std::abs(before[c]) + 1e-3 * std::abs(before[0]) + 1.0;
      EXPECT_NEAR(after[c] - before[c], predicted[c], 1e-12 * scale) << "component " << c << " step " << step;
    }
    // The fluxes are not trivially zero (noise and fluctuations move things).
    EXPECT_GT(std::abs(predicted[1]), 0.0);
  }
}
