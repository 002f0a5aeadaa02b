// Unit tests of the hybrid's gas consistency and run-time checks
// (coupling/hybrid_params.hpp): the continuum gas of "dsmc" is its hard-sphere
// ideal gas with noise ×sqrt(N_ef); "shsd", "idsmc" and "none" are refused at
// particles.collision_model; a K that gives a particle Courant number > 1, a
// reservoir or a patch thinner than 3 sqrt(2 k_B T/m) Δt_P are refused at the
// keys to change, and the limits are where the formulas put them.
#include <gtest/gtest.h>

#include <cmath>

#include "fluctus/core/error.hpp"
#include "fluctus/coupling/hybrid_params.hpp"

namespace fluctus::coupling {
namespace {

std::string where_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
    return e.where();
  }
  return "";
}

TEST(HybridParams, ContinuumGasIsTheParticleFluids) {
  particles::DsmcParams p;
  p.mass = 2.0;
  p.diameter = 0.7;
  p.n_eff = 4.0;
  const ConsistentGas g = consistent_gas("dsmc", p);
  EXPECT_EQ(g.continuum.mass, 2.0);
  EXPECT_EQ(g.continuum.diameter, 0.7);
  EXPECT_TRUE(g.continuum.hard_sphere);
  EXPECT_DOUBLE_EQ(g.continuum.eta(1.3), 1.016 * 5.0 / (16.0 * 0.49) * std::sqrt(2.0 * 1.3 / M_PI));
  EXPECT_DOUBLE_EQ(g.reservoir.kappa(1.3), g.continuum.kappa(1.3));
  EXPECT_DOUBLE_EQ(g.noise_scale, 2.0);
  for (const char* m : {"shsd", "idsmc", "none"})
    EXPECT_EQ(where_of([&] { (void)consistent_gas(m, p); }), "particles.collision_model") << m;
}

TEST(HybridParams, StepChecksNameTheKeyToChange) {
  const core::Grid hydro({16, 16, 1}, {16.0, 16.0, 1.0});
  const ConsistentGas gas = consistent_gas("dsmc", particles::DsmcParams{});
  HybridParams h;
  h.patch = core::Box{{6, 6, 0}, {4, 4, 1}};
  h.substeps = 1;
  // v = 3 sqrt(2) = 4.243 at k_B T = 1, m = 1: Courant 1 at dt_P = 0.2357.
  const double v = 3.0 * std::sqrt(2.0);
  EXPECT_NO_THROW(check_hybrid_steps(h, gas, hydro, hydro, 0.99 / v, 1.0, 0.0));
  EXPECT_EQ(where_of([&] { check_hybrid_steps(h, gas, hydro, hydro, 1.01 / v, 1.0, 0.0); }), "hybrid.substeps");
  h.substeps = 2;
  EXPECT_NO_THROW(check_hybrid_steps(h, gas, hydro, hydro, 1.01 / v, 1.0, 0.0));
  // Refined particle cells (dx/2) need twice the substeps.
  const core::Grid fine({32, 32, 1}, {16.0, 16.0, 1.0});
  EXPECT_EQ(where_of([&] { check_hybrid_steps(h, gas, hydro, fine, 1.01 / v, 1.0, 0.0); }), "hybrid.substeps");
  // With the cell-based "dsmc" a Courant number <= 1 implies a long enough
  // reservoir; a grid-free interaction range (here 0.6 on cells of 1) does not.
  ConsistentGas ranged = gas;
  ranged.interaction_range = 0.6;
  h.substeps = 1;
  const double dt = 0.5 / v;  // reach 0.5: need 1.1
  EXPECT_EQ(where_of([&] { check_hybrid_steps(h, ranged, hydro, hydro, dt, 1.0, 0.0); }), "hybrid.reservoir_width");
  h.reservoir_width = 2;
  EXPECT_EQ(where_of([&] { check_hybrid_steps(h, ranged, hydro, hydro, dt, 1.0, 0.0); }), "");
  h.patch.n = {1, 4, 1};
  EXPECT_EQ(where_of([&] { check_hybrid_steps(h, ranged, hydro, hydro, dt, 1.0, 0.0); }), "hybrid.patch_n");
  h.patch.n = {2, 4, 1};
  EXPECT_EQ(where_of([&] { check_hybrid_steps(h, ranged, hydro, hydro, dt, 1.0, 0.0); }), "");
}

}  // namespace
}  // namespace fluctus::coupling
