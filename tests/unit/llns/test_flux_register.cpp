// The flux register of the LLNS schemes (docs/theory.md §5) records, per face
// of a core::FaceSet, the time-integrated fluxes exactly as the RK3 step
// applied them:
// - the change of mass, momentum, energy (and ρc) of a box of cells over a step
//   equals the registered fluxes through the box's boundary faces to
//   round-off, with noise on, for the collocated and the staggered scheme
//   (staggered momentum on its control-volume faces), for a box inside the
//   grid, one across a periodic seam and spanning a periodic direction, and
//   boxes against the low and the high wall of a closed box;
// - reflux with Φ_p = Φ_H leaves U bitwise unchanged; with any other Φ_p the
//   continuum outside the box changes over the step by exactly the Φ_p that
//   crossed the faces, and the cells inside are untouched (not refluxing, the
//   broken variant, misses it by Φ_p − Φ_H);
// - save/restore gives back the faces and every value bitwise.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/flux_register.hpp"
#include "fluctus/llns/initial_state.hpp"
#include "fluctus/llns/staggered_rk3.hpp"

using namespace fluctus;

namespace {

std::unique_ptr<llns::Solver> make_solver(const std::string& scheme, const core::Decomposition& dec,
                                          const llns::LlnsParams& p) {
  if (scheme == "staggered") return std::make_unique<llns::StaggeredRK3>(dec, p);
  return std::make_unique<llns::CollocatedRK3>(dec, p);
}

// Σ over the cells of `box` (or outside it) of every component of U's owned values.
std::vector<double> totals(const core::Field& U, const core::Box& box, int ncomp, bool inside) {
  std::vector<double> t(static_cast<std::size_t>(ncomp), 0.0);
  const core::Box& own = U.layout().box;  // one rank: local = global indices
  for (int c = 0; c < ncomp; ++c)
    for (int k = 0; k < own.n[2]; ++k)
      for (int j = 0; j < own.n[1]; ++j)
        for (int i = 0; i < own.n[0]; ++i)
          if (box.contains(i, j, k) == inside) t[static_cast<std::size_t>(c)] += U(c, i, j, k);
  return t;
}

// Σ_faces −outward Φ/Δx_axis: what the register says entered the box, per cell volume.
std::vector<double> inflow(const llns::FluxRegister& reg, const core::Grid& grid, int ncomp,
                           std::span<const double> phi) {
  std::vector<double> in(static_cast<std::size_t>(ncomp), 0.0);
  for (std::size_t n = 0; n < reg.size(); ++n)
    for (int c = 0; c < ncomp; ++c)
      in[static_cast<std::size_t>(c)] -=
          reg.outward(n) * phi[n * llns::FluxRegister::kMaxComp + static_cast<std::size_t>(c)] /
          grid.dx(reg.face(n).axis);
  return in;
}

struct Case {
  std::string scheme;
  core::Grid grid;
  std::array<bool, 3> periodic;
  core::Box box;
  bool walls = false;  // no-slip adiabatic walls along x
};

// Steps a noisy gas and checks the box balance step by step.
void check_box_balance(const Case& k) {
  SCOPED_TRACE(k.scheme);
  core::Decomposition dec(k.grid, core::Comm(MPI_COMM_SELF), k.periodic);
  llns::LlnsParams p;
  p.concentration = true;
  p.chi = 0.4;
  if (k.walls)
    for (int s = 0; s < 2; ++s) p.boundaries[0][s].kind = llns::BoundaryKind::kNoSlipAdiabatic;
  auto solver = make_solver(k.scheme, dec, p);
  solver->set_seed(3);
  core::Field U = solver->make_state();
  llns::ContinuumInit init;
  init.velocity = {0.05, -0.03, 0.02};
  if (k.walls) init.velocity = {0, 0, 0};
  llns::initialise_state(U, dec, p.gas, init, core::Rng(3));
  if (k.walls) solver->fill_ghosts(U);
  llns::FluxRegister& reg = solver->flux_register();
  reg.set_faces(core::FaceSet::box_boundary(k.grid, k.box, k.periodic));
  ASSERT_GT(reg.size(), 0u);
  const int nc = solver->num_components();
  const double dt = 0.5 * solver->stable_dt(U, 1.0);
  for (int step = 0; step < 4; ++step) {
    const auto before = totals(U, k.box, nc, true);
    solver->advance(U, dt, step);
    const auto after = totals(U, k.box, nc, true);
    const auto predicted = inflow(reg, k.grid, nc, reg.values());
    for (int c = 0; c < nc; ++c) {
      // Staggered: j_x on the low wall face is a boundary value (held at 0, not
      // evolved), so the control volume of j_x at index 0 does not balance.
      if (k.scheme == "staggered" && k.walls && k.box.lo[0] == 0 && c == llns::kJx) continue;
      const auto u = static_cast<std::size_t>(c);
      const double scale = std::abs(before[u]) + std::abs(before[0]) + 1.0;
      EXPECT_NEAR(after[u] - before[u], predicted[u], 1e-13 * scale) << "component " << c << " step " << step;
    }
    EXPECT_GT(std::abs(predicted[llns::kJx]) + std::abs(predicted[llns::kEnergy]), 1e-8);  // not trivially 0
  }
}

}  // namespace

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
  reg.set_faces(core::FaceSet::box_boundary(grid, core::Box{{i0, j0, 0}, {i1 - i0, j1 - j0, 1}}));
  EXPECT_EQ(reg.size(), 2u * (i1 - i0) + 2u * (j1 - j0));  // no faces along the inactive z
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
    // Σ ΔU ΔV = Σ_faces ∓Φ × face area; with ΔV = Δx Δy Δz: ΔU sums to Φ_in − Φ_out over Δx (x-faces) or Δy.
    std::array<double, 5> predicted{};
    for (std::size_t n = 0; n < reg.size(); ++n) {
      const double inv_h = 1.0 / grid.dx(reg.face(n).axis);
      for (int c = 0; c < 5; ++c) predicted[c] += -reg.outward(n) * reg.flux(n, c) * inv_h;
    }
    for (int c = 0; c < 5; ++c) {
      const double scale = std::abs(before[c]) + 1e-3 * std::abs(before[0]) + 1.0;
      EXPECT_NEAR(after[c] - before[c], predicted[c], 1e-12 * scale) << "component " << c << " step " << step;
    }
    // The fluxes are not trivially zero (noise and fluctuations move things).
    EXPECT_GT(std::abs(predicted[1]), 0.0);
  }
}

TEST(FluxRegister, BoxAcrossAPeriodicSeamBalances3D) {
  // x: cells 5..7 and the seam (plane 8 is plane 0); y: the whole periodic
  // direction (no y faces); z: planes 1 and 3.
  for (const char* scheme : {"collocated", "staggered"})
    check_box_balance({scheme, core::Grid({8, 6, 4}, {40.0, 30.0, 20.0}), {true, true, true},
                       core::Box{{5, 0, 1}, {3, 6, 2}}});
}

TEST(FluxRegister, BoxesAgainstTheWallsBalance) {
  // The wall faces (x planes 0 and 8, the latter recorded as a block's top face) are in the set.
  for (const char* scheme : {"collocated", "staggered"})
    for (const core::Box& box : {core::Box{{0, 2, 0}, {3, 3, 1}}, core::Box{{5, 1, 0}, {3, 4, 1}}})
      check_box_balance({scheme, core::Grid({8, 6, 1}, {40.0, 30.0, 10.0}), {false, true, true}, box, true});
}

TEST(FluxRegister, FaceSetOfABox) {
  const core::Grid grid({8, 6, 4}, {8.0, 6.0, 4.0});
  const core::FaceSet s = core::FaceSet::box_boundary(grid, core::Box{{5, 0, 1}, {3, 6, 2}}, {true, true, false});
  ASSERT_EQ(s.rects().size(), 4u);  // x low, x high (wrapped), z low, z high
  EXPECT_EQ(s.size(), 2u * 6 * 2 + 2u * 3 * 6);
  EXPECT_EQ(s.rects()[1].plane(), 0);  // plane 8 of the periodic x is plane 0
  EXPECT_EQ(s.rects()[1].outward, 1);
  EXPECT_EQ(s.rects()[0].outward, -1);
  EXPECT_EQ(s.rects()[3].plane(), 3);
  // Numbered rectangle by rectangle, x fastest within one.
  const std::vector<core::Face> f = s.faces();
  EXPECT_EQ(f[0], (core::Face{0, {5, 0, 1}}));
  EXPECT_EQ(f[1], (core::Face{0, {5, 1, 1}}));
  EXPECT_EQ(f[12], (core::Face{0, {0, 0, 1}}));
  EXPECT_THROW((void)core::FaceSet::box_boundary(grid, core::Box{{6, 0, 0}, {3, 1, 1}}), Error);
  EXPECT_THROW((void)core::FaceSet::plane(grid, 1, 7), Error);
  EXPECT_THROW((void)core::FaceSet::single(grid, {2, {0, 6, 0}}), Error);
  EXPECT_EQ(core::FaceSet::plane(grid, 2, 4).size(), 48u);
}

TEST(FluxRegister, RefluxSwapsTheContinuumFluxForTheParticles) {
  // A patch inside the grid and one across both periodic seams.
  for (const char* scheme : {"collocated", "staggered"})
  for (const core::Box& patch : {core::Box{{3, 2, 0}, {4, 3, 1}}, core::Box{{7, 5, 0}, {3, 3, 1}}}) {
    SCOPED_TRACE(scheme);
    const core::Grid grid({10, 8, 1}, {50.0, 40.0, 10.0});
    core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
    llns::LlnsParams p;
    auto solver = make_solver(scheme, dec, p);
    solver->set_seed(7);
    core::Field U = solver->make_state();
    llns::ContinuumInit init;
    init.velocity = {0.05, 0.02, 0};
    llns::initialise_state(U, dec, p.gas, init, core::Rng(7));
    llns::FluxRegister& reg = solver->flux_register();
    reg.set_faces(core::FaceSet::box_boundary(grid, patch, dec.periodic()));
    const int nc = solver->num_components();
    const double dt = 0.5 * solver->stable_dt(U, 1.0);
    const auto outside0 = totals(U, patch, nc, false);
    solver->advance(U, dt, 0);
    // Φ_p = Φ_H: bitwise nothing.
    core::Field V = U;
    reg.reflux(V, reg.values());
    for (int c = 0; c < nc; ++c) {
      std::vector<double> a, b;
      U.copy_owned(c, a);
      V.copy_owned(c, b);
      EXPECT_EQ(a, b) << "component " << c;
    }
    // Another Φ_p (what particles would have carried): the outside changes by it exactly.
    std::vector<double> phi_p(reg.values().begin(), reg.values().end());
    for (std::size_t m = 0; m < phi_p.size(); ++m) phi_p[m] = 0.7 * phi_p[m] + 1e-3 * std::sin(0.37 * m);
    const auto expected_in = inflow(reg, grid, nc, phi_p);  // into the patch, so out of the continuum
    const auto inside_before = totals(U, patch, nc, true);
    const auto unrefluxed = totals(U, patch, nc, false);
    reg.reflux(U, phi_p);
    const auto outside1 = totals(U, patch, nc, false);
    const auto inside_after = totals(U, patch, nc, true);
    for (int c = 0; c < nc; ++c) {
      const auto u = static_cast<std::size_t>(c);
      const double scale = std::abs(outside0[u]) + std::abs(outside0[0]) + 1.0;
      EXPECT_NEAR(outside1[u] - outside0[u], -expected_in[u], 1e-13 * scale) << "component " << c;
      EXPECT_EQ(inside_after[u], inside_before[u]) << "component " << c;
      // The broken variant (no reflux) misses it by the difference of the fluxes.
      EXPECT_GT(std::abs(unrefluxed[u] - outside0[u] + expected_in[u]), 1e-6) << "component " << c;
    }
  }
}

TEST(FluxRegister, RefluxNeedsOrientedFaces) {
  const core::Grid grid({6, 6, 1}, {6.0, 6.0, 1.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
  llns::FluxRegister reg(dec);
  reg.set_faces(core::FaceSet::plane(grid, 0, 2));
  core::Field U = dec.make_field({"rho", "jx", "jy", "jz", "E"}, 2);
  std::vector<double> phi(reg.values().size(), 0.0);
  EXPECT_THROW(reg.reflux(U, phi), Error);
  reg.set_faces(core::FaceSet::rect(grid, 0, 2, core::Box{{0, 1, 0}, {1, 3, 1}}, +1));
  EXPECT_THROW(reg.reflux(U, phi), Error);  // the wrong number of values
  phi.assign(reg.values().size(), 0.0);
  EXPECT_NO_THROW(reg.reflux(U, phi));
}

TEST(FluxRegister, SaveRestoreIsBitwise) {
  const core::Grid grid({8, 6, 4}, {40.0, 30.0, 20.0});
  core::Decomposition dec(grid, core::Comm(MPI_COMM_SELF), {true, true, true});
  llns::LlnsParams p;
  llns::CollocatedRK3 solver(dec, p);
  solver.set_seed(5);
  core::Field U = solver.make_state();
  llns::initialise_state(U, dec, p.gas, llns::ContinuumInit{}, core::Rng(5));
  core::FaceSet faces = core::FaceSet::box_boundary(grid, core::Box{{1, 1, 1}, {3, 2, 2}}, dec.periodic());
  faces.add(core::FaceSet::plane(grid, 1, 4));
  solver.flux_register().set_faces(faces);
  solver.advance(U, 0.5 * solver.stable_dt(U, 1.0), 0);
  const llns::FluxRegister& reg = solver.flux_register();
  const llns::FluxRegister::Saved saved = reg.save();
  llns::FluxRegister back(dec);
  back.restore(saved);
  EXPECT_EQ(back.faces(), reg.faces());
  ASSERT_EQ(back.values().size(), reg.values().size());
  for (std::size_t m = 0; m < reg.values().size(); ++m)
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back.values()[m]), std::bit_cast<std::uint64_t>(reg.values()[m])) << m;
  for (std::size_t n = 0; n < reg.size(); ++n) EXPECT_EQ(back.outward(n), reg.outward(n));
  llns::FluxRegister::Saved bad = saved;
  bad.values.pop_back();
  EXPECT_THROW(back.restore(bad), Error);
}
