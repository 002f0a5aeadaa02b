// The staggered LLNS scheme (docs/theory.md §4): the flux register balances any
// block of cells to round-off (ρ, E through the cell faces; j_a through the
// faces of its shifted control volumes), mass, momentum and energy are
// conserved to round-off in a periodic box with noise on, a closed box with
// resting adiabatic walls conserves mass and energy, and the components report
// where they sit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/initial_state.hpp"
#include "fluctus/llns/staggered_rk3.hpp"

using namespace fluctus;

namespace {

llns::LlnsParams noisy_params() {
  llns::LlnsParams p;
  p.gas.hard_sphere = true;
  return p;
}

}  // namespace

TEST(StaggeredRK3, FluxRegisterBalancesABlock) {
  // 2D periodic box; the block is cells [4, 10) × [3, 7).
  const core::Grid grid({16, 12, 1}, {32.0, 24.0, 400.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
  llns::LlnsParams p = noisy_params();
  llns::StaggeredRK3 solver(dec, p);
  solver.set_seed(3);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(3));
  const int i0 = 4, i1 = 10, j0 = 3, j1 = 7;
  llns::FluxRegister& reg = solver.flux_register();
  reg.set_faces(core::FaceSet::box_boundary(grid, core::Box{{i0, j0, 0}, {i1 - i0, j1 - j0, 1}}));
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
    std::array<double, 5> predicted{};
    for (std::size_t n = 0; n < reg.size(); ++n) {
      const core::Face& f = reg.face(n);
      for (int c = 0; c < 5; ++c) predicted[c] += -reg.outward(n) * reg.flux(n, c) / grid.dx(f.axis);
    }
    for (int c = 0; c < 5; ++c) {
      const double scale = std::abs(before[c]) + 1e-3 * std::abs(before[0]) + 1.0;
      EXPECT_NEAR(after[c] - before[c], predicted[c], 1e-12 * scale) << "component " << c << " step " << step;
    }
    EXPECT_GT(std::abs(predicted[1]), 0.0);
    EXPECT_GT(std::abs(predicted[2]), 0.0);
  }
}

TEST(StaggeredRK3, ConservesInAPeriodicBox3D) {
  const core::Grid grid({8, 6, 4}, {80.0, 60.0, 40.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
  llns::LlnsParams p = noisy_params();
  p.concentration = true;
  p.chi = 0.5;
  llns::StaggeredRK3 solver(dec, p);
  solver.set_seed(11);
  core::Field U = solver.make_state();
  llns::ContinuumInit init;
  init.velocity = {0.1, -0.05, 0.02};
  llns::initialise_state(U, dec, p.gas, init, core::Rng(11));
  const auto t0 = llns::conserved_totals(U, dec);
  const double s0 = llns::species_total(U, dec);
  const double dt = 0.5 * solver.stable_dt(U, 1.0);
  for (int step = 0; step < 20; ++step) solver.advance(U, dt, step);
  const auto t1 = llns::conserved_totals(U, dec);
  const double scale[5] = {t0[0], t0[0], t0[0], t0[0], t0[4]};
  for (int c = 0; c < 5; ++c) EXPECT_NEAR(t1[c], t0[c], 1e-14 * scale[c]) << "component " << c;
  EXPECT_NEAR(llns::species_total(U, dec), s0, 1e-14 * s0);
  // The fluctuations moved: not a trivially frozen state.
  double change = 0;
  for (int i = 0; i < 8; ++i) change += std::abs(U(1, i, 2, 1) - init.velocity[0]);
  EXPECT_GT(change, 1e-3);
}

TEST(StaggeredRK3, ClosedAdiabaticBoxConservesMassAndEnergy) {
  const core::Grid grid({8, 8, 1}, {16.0, 16.0, 100.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {false, false, true});
  llns::LlnsParams p = noisy_params();
  for (int d = 0; d < 2; ++d)
    for (int s = 0; s < 2; ++s) p.boundaries[d][s].kind = d == 0 ? llns::BoundaryKind::kNoSlipAdiabatic
                                                                   : llns::BoundaryKind::kSlipAdiabatic;
  llns::StaggeredRK3 solver(dec, p);
  solver.set_seed(5);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(5));
  solver.fill_ghosts(U);  // the wall faces hold j_n = 0
  const auto t0 = llns::conserved_totals(U, dec);
  const double dt = 0.5 * solver.stable_dt(U, 1.0);
  for (int step = 0; step < 20; ++step) solver.advance(U, dt, step);
  const auto t1 = llns::conserved_totals(U, dec);
  EXPECT_NEAR(t1[0], t0[0], 1e-14 * t0[0]);
  EXPECT_NEAR(t1[4], t0[4], 1e-14 * t0[4]);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(U(llns::kJx, 0, j, 0), 0.0);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(U(llns::kJy, i, 0, 0), 0.0);
}

TEST(StaggeredRK3, Centering) {
  const core::Grid grid({8, 8, 1}, {16.0, 16.0, 100.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
  llns::StaggeredRK3 solver(dec, llns::LlnsParams{});
  EXPECT_EQ(solver.centering(llns::kRho), core::Centering::cell());
  EXPECT_EQ(solver.centering(llns::kJx), core::Centering::face(0));
  EXPECT_EQ(solver.centering(llns::kJy), core::Centering::face(1));
  EXPECT_EQ(solver.centering(llns::kJz), core::Centering::cell());  // z is inactive
  EXPECT_EQ(solver.centering(llns::kEnergy), core::Centering::cell());
  EXPECT_EQ(solver.scheme(), "staggered");
}

TEST(StaggeredRK3, ReservoirsHoldTheirNormalMomentumAndStayNearTheirState) {
  // 2D, y open to reservoirs at (ρ_r, T_r) = (1, 1) flowing through at v_y = 0.05.
  const core::Grid grid({8, 16, 1}, {80.0, 160.0, 10.0});  // ΔV = 10³
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, false, true});
  llns::LlnsParams p = noisy_params();
  for (int s = 0; s < 2; ++s) {
    llns::FaceBoundary& b = p.boundaries[1][s];
    b.kind = llns::BoundaryKind::kReservoir;
    b.velocity = {0.0, 0.05, 0.0};
  }
  llns::StaggeredRK3 solver(dec, p);
  solver.set_seed(8);
  core::Field U = solver.make_state();
  llns::ContinuumInit init;
  init.velocity = {0.0, 0.05, 0.0};
  llns::initialise_state(U, dec, p.gas, init, core::Rng(8));
  solver.fill_ghosts(U);
  const double dt = 0.5 * solver.stable_dt(U, 1.0);
  for (int step = 0; step < 400; ++step) solver.advance(U, dt, step);
  core::Field cells = dec.make_field({"T", "vx", "vy", "vz"}, 0);
  solver.cell_fields(U, cells);
  double rho = 0, T = 0, vy = 0;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 8; ++i) {
      ASSERT_TRUE(std::isfinite(U(llns::kRho, i, j, 0)) && std::isfinite(U(llns::kEnergy, i, j, 0)));
      rho += U(llns::kRho, i, j, 0) / 128;
      T += cells(0, i, j, 0) / 128;
      vy += cells(2, i, j, 0) / 128;
    }
  // The held faces: j_y = ρ_r v_r on the low (owned) and high (ghost) boundary faces.
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(U(llns::kJy, i, 0, 0), 0.05);
    EXPECT_EQ(U(llns::kJy, i, 16, 0), 0.05);
  }
  std::printf("reservoirs: mean rho %.5f, T %.5f, v_y %.5f after 400 steps\n", rho, T, vy);
  // Fluctuations of the means over 128 cells: ~0.3% (ρ), ~0.25% (T), ~0.003 (v).
  EXPECT_NEAR(rho, 1.0, 0.02);
  EXPECT_NEAR(T, 1.0, 0.02);
  EXPECT_NEAR(vy, 0.05, 0.02);
}
