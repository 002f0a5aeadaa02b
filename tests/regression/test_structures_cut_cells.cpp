// Cut cells (docs/theory.md "Cut cells"): the NTC collision rate of a gas
// around a fixed bead (M = 10^12, a = 2, in a periodic 8³ box of unit cells,
// 10 particles per cell, equilibrium k_BT = 1) uses each cell's free volume.
// With N particles spread uniformly over the free volume V_f = V − (4/3)π a³,
// the multinomial cell counts give E[N_c(N_c − 1)] = N(N − 1)(V_c,f/V_f)², so
// the expected collisions per step summed over the cells are
// N(N − 1) N_ef π d² ⟨v_r⟩ Δt/(2 V_f), ⟨v_r⟩ = 4/sqrt(π) (k_BT/m)^1/2.
// 1500 steps (~8·10^5 collisions) in 30 batches of 50: σ of the batch means;
// pass within 4σ. Broken variant: the sweep without the free volumes (whole
// cells, V_c in place of V_c,f) collides ~2 % too rarely, ≫ 4σ.
// A piston's split cells: see PistonSplitsItsCells.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "batch_estimate.hpp"
#include "structures_support.hpp"

using namespace fluctus;
using namespace fluctus::structures;
using structures::test::Box;
using structures::test::Engine;

namespace {

struct Rate {
  double measured, sigma, theory;
};

// Collisions per step against N(N − 1) N_ef π d² ⟨v_r⟩ Δt/(2 V_f).
Rate rate(const Box& box, StructureSet set, bool cut_cells, double free_volume) {
  Engine r(box, std::move(set));
  r.set.set_cut_cells(cut_cells);
  const double dt = 0.1;
  for (int s = 0; s < 50; ++s) r.dsmc->step(dt);  // v_r,max settles
  constexpr int kBatches = 30, kPerBatch = 50;
  const auto e = fluctus::test::batch_estimate(kBatches, [&](int) {
    const auto c0 = r.dsmc->collision_totals().collisions;
    for (int s = 0; s < kPerBatch; ++s) r.dsmc->step(dt);
    return static_cast<double>(r.dsmc->collision_totals().collisions - c0) / kPerBatch;
  });
  const double n_eff = r.dsmc->params().n_eff, vr = 4.0 / std::sqrt(std::numbers::pi);
  const auto n = static_cast<double>(r.dsmc->store().size());
  const double theory = n * (n - 1.0) / (2.0 * free_volume) * n_eff * std::numbers::pi * vr * dt;
  return {e.mean, e.sigma, theory};
}

Box bead_box() {
  Box b;
  b.per_cell = 10;
  b.lambda = 1.0;
  return b;
}

StructureSet fixed_bead() {
  Bead b;
  b.position = {4.13, 3.71, 4.29};  // cuts cells unevenly
  b.radius = 1.9;
  b.mass = 1e12;
  return StructureSet({b}, {});
}

}  // namespace

TEST(StructuresCutCells, FreeVolumeAroundABead) {
  const double vf = 512.0 - 4.0 / 3.0 * std::numbers::pi * 1.9 * 1.9 * 1.9;
  const Rate r = rate(bead_box(), fixed_bead(), true, vf);
  std::printf("bead: collisions/step %.3f +- %.3f, theory %.3f (%.1f sigma)\n", r.measured, r.sigma, r.theory,
              (r.measured - r.theory) / r.sigma);
  EXPECT_LT(std::fabs(r.measured - r.theory), 4.0 * r.sigma);
  const Rate b = rate(bead_box(), fixed_bead(), false, vf);
  std::printf("broken (whole cells): %.3f +- %.3f vs %.3f (%.1f sigma)\n", b.measured, b.sigma, b.theory,
              (b.measured - b.theory) / b.sigma);
  EXPECT_GT(std::fabs(b.measured - b.theory), 4.0 * b.sigma);
}

// A fixed piston (M = 10^15) between specular walls with a hot gas on its
// left (k_BT = 2) and a cold one on its right (k_BT = 1): the split cells
// never pair across it, so each side's energy stays what it was (to 1e-9:
// the work of the pressure difference on the piston, which moves at ~10^-11,
// is ~10^-11 of it), while the broken sweep without
// the split pairs across the piston and heats the right gas within 300 steps.
TEST(StructuresCutCells, PistonSplitsItsCells) {
  const auto left_energy_change = [](bool split) {
    Box box;
    box.cells = {8, 8, 8};
    box.per_cell = 10;
    box.lambda = 1.0;
    box.bc.face[0] = {particles::FaceBoundary::specular(), particles::FaceBoundary::specular()};
    Piston p;
    p.position = 3.37;  // inside a cell
    p.mass = 1e15;
    Engine r(box, StructureSet({}, {p}));
    r.set.set_cut_cells(split);
    auto& s = r.dsmc->store();
    const auto left_energy = [&] {
      double e = 0;
      for (std::size_t i = 0; i < s.size(); ++i)
        if (s.x(0)[i] < r.set.pistons()[0].position) e += 0.5 * (s.v(0)[i] * s.v(0)[i] + s.v(1)[i] * s.v(1)[i] + s.v(2)[i] * s.v(2)[i]);
      return e;
    };
    for (std::size_t i = 0; i < s.size(); ++i)
      if (s.x(0)[i] < 3.37)
        for (int d = 0; d < 3; ++d) s.v(d)[i] *= std::sqrt(2.0);
    const double e0 = left_energy();
    double worst = 0;
    for (int step = 0; step < 300; ++step) {
      r.dsmc->step(0.1);
      worst = std::fmax(worst, std::fabs(left_energy() - e0) / e0);
    }
    return worst;
  };
  const double split = left_energy_change(true), broken = left_energy_change(false);
  std::printf("piston: max |dE_left|/E_left = %.2e with the split, %.2e without (broken)\n", split, broken);
  EXPECT_LT(split, 1e-9);
  EXPECT_GT(broken, 1e-3);
}
