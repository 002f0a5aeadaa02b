// Exact conservation with structures (docs/theory.md "Suspended structures"):
// a bead in a periodic box and a piston between specular x walls (periodic y,
// z) in a DSMC gas, 10^4 steps each. Total momentum (periodic box; along y, z
// for the piston) and energy of particles + structure stay constant to
// round-off (relative 1e-11: ~10^7 pair collisions each conserving to an ulp
// or so), and no particle is inside the bead or on the wrong side of the
// piston after any step (checked every step, sides recorded at the start).
//
// Broken variant, to show the check can fail: the collision rule with the
// impulse ×0.9 (momentum still exchanged pairwise, energy not) drifts the
// energy far beyond the tolerance within 200 steps.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "structures_support.hpp"

using namespace fluctus;
using namespace fluctus::structures;
using structures::test::Box;
using structures::test::Engine;

namespace {

Bead bead() {
  Bead b;
  b.position = {3.7, 4.1, 4.4};
  b.velocity = {0.3, -0.2, 0.1};  // a fast bead, to cross cells and periodic faces
  b.radius = 1.5;
  b.mass = 20.0;
  return b;
}

Box piston_box() {
  Box box;
  box.cells = {16, 4, 4};
  box.bc.face[0] = {particles::FaceBoundary::specular(), particles::FaceBoundary::specular()};
  return box;
}

Piston piston() {
  Piston p;
  p.position = 8.3;
  p.velocity = 0.2;
  p.mass = 20.0;
  return p;
}

// Runs `steps` steps; returns the worst relative energy change and absolute
// momentum change (components `axes`), and counts the exclusion violations.
struct Drift {
  double energy = 0, momentum = 0;
  std::size_t violations = 0;
};
Drift run(Engine& r, int steps, std::array<bool, 3> axes) {
  const auto t0 = r.totals();
  Drift out;
  for (int s = 0; s < steps; ++s) {
    r.dsmc->step(0.2);
    const auto t = r.totals();
    out.energy = std::fmax(out.energy, std::fabs(t[3] - t0[3]) / t0[3]);
    for (std::size_t d = 0; d < 3; ++d)
      if (axes[d]) out.momentum = std::fmax(out.momentum, std::fabs(t[d] - t0[d]));
    out.violations += r.set.count_excluded(r.dsmc->store(), r.grid);
  }
  return out;
}

// Each particle's side of the piston, by id, must never change.
std::size_t side_changes(const Engine& r, const std::vector<int>& side_by_id) {
  const auto& s = r.dsmc->store();
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    n += StructureSet::side_of(s.x(0)[i], r.set.pistons()[0]) != side_by_id[s.id()[i]] ? 1 : 0;
  return n;
}

}  // namespace

TEST(StructuresConservation, BeadInPeriodicBox) {
  Engine r(Box{}, StructureSet({bead()}, {}));
  const Drift d = run(r, 10000, {true, true, true});
  std::printf("bead: %zu particles, %.1f candidates per step, max |dE|/E = %.2e, max |dP| = %.2e, collisions %llu, events %llu, redos %llu\n",
              r.dsmc->store().size(),
              static_cast<double>(r.set.event_stats().candidates) / static_cast<double>(r.set.event_stats().steps),
              d.energy, d.momentum,
              static_cast<unsigned long long>(r.set.event_stats().collisions),
              static_cast<unsigned long long>(r.set.event_stats().events),
              static_cast<unsigned long long>(r.set.event_stats().redos));
  EXPECT_LT(d.energy, 1e-11);
  EXPECT_LT(d.momentum, 1e-9);  // |P| scale: sqrt(N m k_B T) ~ 50
  EXPECT_EQ(d.violations, 0u);
  EXPECT_GT(r.set.event_stats().collisions, 10000u);
  // The bead moved across cells and periodic faces.
  EXPECT_GT(std::fabs(r.set.beads()[0].impulse[0]) + std::fabs(r.set.beads()[0].impulse[1]), 0.0);
}

TEST(StructuresConservation, PistonBetweenWalls) {
  Engine r(piston_box(), StructureSet({}, {piston()}));
  std::vector<int> side_by_id(r.dsmc->store().size() + 1000, 0);
  for (std::size_t i = 0; i < r.dsmc->store().size(); ++i)
    side_by_id[r.dsmc->store().id()[i]] = StructureSet::side_of(r.dsmc->store().x(0)[i], r.set.pistons()[0]);
  double worst_e = 0, worst_p = 0;
  std::size_t changes = 0;
  const auto t0 = r.totals();
  for (int s = 0; s < 10000; ++s) {
    r.dsmc->step(0.2);
    const auto t = r.totals();
    worst_e = std::fmax(worst_e, std::fabs(t[3] - t0[3]) / t0[3]);
    worst_p = std::fmax(worst_p, std::fmax(std::fabs(t[1] - t0[1]), std::fabs(t[2] - t0[2])));
    const std::size_t ch = side_changes(r, side_by_id);
    changes += ch;
  }
  std::printf("piston: %zu particles, max |dE|/E = %.2e, max |dP_yz| = %.2e, collisions %llu, X = %.3f\n",
              r.dsmc->store().size(), worst_e, worst_p,
              static_cast<unsigned long long>(r.set.event_stats().collisions), r.set.pistons()[0].position);
  EXPECT_LT(worst_e, 1e-11);
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_EQ(changes, 0u);
  EXPECT_GT(r.set.event_stats().collisions, 10000u);
}

TEST(StructuresConservation, BrokenRuleFails) {
  Engine r(Box{}, StructureSet({bead()}, {}));
  r.set.set_impulse_scale(0.9);
  const Drift d = run(r, 200, {true, true, true});
  std::printf("broken (impulse x0.9): max |dE|/E = %.2e\n", d.energy);
  EXPECT_GT(d.energy, 1e-6);
}
