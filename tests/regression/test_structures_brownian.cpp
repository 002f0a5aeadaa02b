// Brownian structures in a DSMC gas (m = 1, k_B T = 1), against the exact
// limits of docs/theory.md "Suspended structures".
//
// Equipartition: ⟨V²⟩ per component of a bead (M = 10, a = 1) in a periodic
// box of ~1000 particles with zero total momentum is k_BT/M (1 − M/M_total),
// of a piston (M = 10) between specular x walls k_BT/M, with k_BT = 2E/f from
// the conserved energy E over the f degrees of freedom (3N for the particles,
// + 3 − 3 for the bead, the total momentum being fixed; + 1 − 2 for the
// piston, the y, z momenta being fixed). σ from 40 blocks, each some hundred
// decay times M/γ long; pass at 4σ.
//
// Free-molecular friction (λ = 10 ≫ a = 1, M = 100 ≫ m; bead in a 12³ box at n = 2, piston of area 16 in a 64 × 4 × 4 box at n = 2): the VACF decays as
// exp(−Γt), Γ = γ/M, with Epstein's specular sphere γ = (4π/3) a² n m v̄,
// v̄ = sqrt(8 k_BT/(π m)) (bead) and γ = 2 A n m v̄ (piston, equal gases on
// both sides). For the bead in a periodic box the gas takes the momentum the
// bead loses (total momentum 0), so the friction acts on V − u with
// u = −M V/(N m): Γ = γ (1 + M/(N m))/M. Γ is fitted from the ratio of the
// sampled C(Δ) and C(0) at Δ ≈ M/(4γ) (Γ = −ln(C(Δ)/C(0))/Δ), its σ by a
// jackknife over 40 blocks; pass at 4σ. The finite mass ratio shifts γ by
// O(m/M) (≈ 0.5 %), below the resolution (≈ 3 %).
//
// Broken variants that fail: the collision rule with the impulse ×0.95
// (inelastic: the bead runs colder than the gas) and ×0.75 (friction off by
// 25 %), for the bead and the piston.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "batch_estimate.hpp"
#include "structures_support.hpp"

using namespace fluctus;
using namespace fluctus::structures;
using structures::test::Box;
using structures::test::Engine;

namespace {

const double kVbar = std::sqrt(8.0 / std::numbers::pi);

Bead bead(double a, double M, double L) {
  Bead b;
  b.position = {0.5 * L + 0.1, 0.5 * L - 0.2, 0.5 * L + 0.3};
  b.radius = a;
  b.mass = M;
  return b;
}

Box piston_box(std::array<int, 3> cells, double per_cell, double lambda) {
  Box box;
  box.cells = cells;
  box.per_cell = per_cell;
  box.lambda = lambda;
  box.bc.face[0] = {particles::FaceBoundary::specular(), particles::FaceBoundary::specular()};
  return box;
}

Piston piston(double X, double M) {
  Piston p;
  p.position = X;
  p.mass = M;
  return p;
}

// The structure's velocity components after every step (bead: 3, piston: 1).
std::vector<std::array<double, 3>> record(Engine& r, int steps, double dt, int warmup) {
  for (int s = 0; s < warmup; ++s) r.dsmc->step(dt);
  std::vector<std::array<double, 3>> v(static_cast<std::size_t>(steps));
  for (int s = 0; s < steps; ++s) {
    r.dsmc->step(dt);
    v[static_cast<std::size_t>(s)] =
        r.set.beads().empty() ? std::array<double, 3>{r.set.pistons()[0].velocity, 0, 0} : r.set.beads()[0].velocity;
  }
  return v;
}

// ⟨V_d²⟩ over the first `dims` components, block by block.
fluctus::test::BatchEstimate mean_square(const std::vector<std::array<double, 3>>& v, int dims, int blocks) {
  const std::size_t len = v.size() / static_cast<std::size_t>(blocks);
  return fluctus::test::batch_estimate(blocks, [&](int b) {
    double s = 0;
    for (std::size_t t = static_cast<std::size_t>(b) * len; t < (static_cast<std::size_t>(b) + 1) * len; ++t)
      for (int d = 0; d < dims; ++d) s += v[t][static_cast<std::size_t>(d)] * v[t][static_cast<std::size_t>(d)];
    return s / static_cast<double>(len * static_cast<std::size_t>(dims));
  });
}

// Γ = −ln(C(lag)/C(0))/(lag dt) with a jackknife σ over blocks.
fluctus::test::BatchEstimate decay_rate(const std::vector<std::array<double, 3>>& v, int dims, int lag, double dt,
                                        int blocks) {
  const std::size_t len = v.size() / static_cast<std::size_t>(blocks);
  std::vector<double> c0(static_cast<std::size_t>(blocks)), c1(static_cast<std::size_t>(blocks));
  for (int b = 0; b < blocks; ++b)
    for (std::size_t t = static_cast<std::size_t>(b) * len; t < (static_cast<std::size_t>(b) + 1) * len; ++t) {
      if (t + static_cast<std::size_t>(lag) >= v.size()) break;
      for (int d = 0; d < dims; ++d) {
        const auto u = static_cast<std::size_t>(d);
        c0[static_cast<std::size_t>(b)] += v[t][u] * v[t][u];
        c1[static_cast<std::size_t>(b)] += v[t][u] * v[t + static_cast<std::size_t>(lag)][u];
      }
    }
  double s0 = 0, s1 = 0;
  for (int b = 0; b < blocks; ++b) {
    s0 += c0[static_cast<std::size_t>(b)];
    s1 += c1[static_cast<std::size_t>(b)];
  }
  const auto rate = [&](double a0, double a1) { return -std::log(a1 / a0) / (lag * dt); };
  fluctus::test::BatchEstimate e;
  e.mean = rate(s0, s1);
  double mean_j = 0;
  std::vector<double> j(static_cast<std::size_t>(blocks));
  for (int b = 0; b < blocks; ++b) {
    j[static_cast<std::size_t>(b)] = rate(s0 - c0[static_cast<std::size_t>(b)], s1 - c1[static_cast<std::size_t>(b)]);
    mean_j += j[static_cast<std::size_t>(b)] / blocks;
  }
  double var = 0;
  for (const double x : j) var += (x - mean_j) * (x - mean_j);
  e.sigma = std::sqrt(var * (blocks - 1.0) / blocks);
  return e;
}

// k_BT = 2E/f from the conserved kinetic energy (particles + structures).
double k_B_T(const Engine& r, double dof) { return 2.0 * r.totals()[3] / dof; }

struct BeadEquipartition {
  double measured, sigma, theory;
};
BeadEquipartition bead_equipartition(double impulse_scale) {
  Box box;
  box.cells = {10, 10, 10};
  box.per_cell = 1.0;
  box.lambda = 1.0;
  Engine r(box, StructureSet({bead(1.0, 10.0, 10.0)}, {}));
  r.set.set_impulse_scale(impulse_scale);
  const auto n = static_cast<double>(r.dsmc->store().size());
  const double M = 10.0, M_total = n + M;
  const auto v = record(r, 20000, 0.1, 200);
  const double kT = k_B_T(r, 3.0 * n);
  const auto e = mean_square(v, 3, 40);
  return {e.mean, e.sigma, kT / M * (1.0 - M / M_total)};
}

}  // namespace

TEST(StructuresBrownian, BeadEquipartition) {
  const auto e = bead_equipartition(1.0);
  std::printf("bead <V^2> = %.5f +- %.5f, theory k_BT/M (1 - M/M_total) = %.5f (%.1f sigma)\n", e.measured, e.sigma,
              e.theory, (e.measured - e.theory) / e.sigma);
  EXPECT_LT(std::fabs(e.measured - e.theory), 4.0 * e.sigma);
  EXPECT_LT(e.sigma, 0.05 * e.theory);
  const auto broken = bead_equipartition(0.95);
  std::printf("broken (impulse x0.95): <V^2> = %.5f +- %.5f vs %.5f (%.1f sigma)\n", broken.measured, broken.sigma,
              e.theory, (broken.measured - e.theory) / broken.sigma);
  EXPECT_GT(std::fabs(broken.measured - e.theory), 4.0 * broken.sigma);
}

TEST(StructuresBrownian, PistonEquipartition) {
  Engine r(piston_box({16, 4, 4}, 4.0, 1.0), StructureSet({}, {piston(8.3, 10.0)}));
  const auto n = static_cast<double>(r.dsmc->store().size());
  const auto v = record(r, 20000, 0.1, 200);
  const double kT = k_B_T(r, 3.0 * n - 1.0);
  const auto e = mean_square(v, 1, 40);
  const double theory = kT / 10.0;
  std::printf("piston <V^2> = %.5f +- %.5f, theory k_BT/M = %.5f (%.1f sigma)\n", e.mean, e.sigma, theory,
              (e.mean - theory) / e.sigma);
  EXPECT_LT(std::fabs(e.mean - theory), 4.0 * e.sigma);
  EXPECT_LT(e.sigma, 0.05 * theory);
}

namespace {

struct Friction {
  fluctus::test::BatchEstimate rate;
  double theory;
};

Friction bead_friction(double impulse_scale, double M, int steps) {
  Box box;
  box.cells = {12, 12, 12};
  box.per_cell = 2.0;
  box.lambda = 10.0;
  const double a = 1.0, n = 2.0;
  Engine r(box, StructureSet({bead(a, M, 12.0)}, {}));
  r.set.set_impulse_scale(impulse_scale);
  const auto N = static_cast<double>(r.dsmc->store().size());
  const double gamma = 4.0 * std::numbers::pi / 3.0 * a * a * n * kVbar;
  const double Gamma = gamma * (1.0 + M / N) / M;
  const double dt = 0.25;
  const int lag = std::max(1, static_cast<int>(std::lround(0.25 / (Gamma * dt))));
  const auto v = record(r, steps, dt, 100);
  return {decay_rate(v, 3, lag, dt, 40), Gamma};
}

}  // namespace

TEST(StructuresBrownian, BeadEpsteinFriction) {
  const auto f = bead_friction(1.0, 100.0, 24000);
  std::printf("bead Gamma = %.5f +- %.5f, Epstein (1 + M/Nm) gamma/M = %.5f (%.1f sigma)\n", f.rate.mean,
              f.rate.sigma, f.theory, (f.rate.mean - f.theory) / f.rate.sigma);
  EXPECT_LT(std::fabs(f.rate.mean - f.theory), 4.0 * f.rate.sigma);
  EXPECT_LT(f.rate.sigma, 0.06 * f.theory);
  const auto b = bead_friction(0.75, 100.0, 6000);
  std::printf("broken (impulse x0.75): Gamma = %.5f +- %.5f vs %.5f (%.1f sigma)\n", b.rate.mean, b.rate.sigma,
              b.theory, (b.rate.mean - b.theory) / b.rate.sigma);
  EXPECT_GT(std::fabs(b.rate.mean - b.theory), 4.0 * b.rate.sigma);
}

TEST(StructuresBrownian, PistonFriction) {
  const double M = 100.0, n = 2.0, A = 16.0;
  const double dt = 0.125;
  const auto run = [&](double impulse_scale) {
    Engine r(piston_box({64, 4, 4}, n, 10.0), StructureSet({}, {piston(32.3, M)}));
    r.set.set_impulse_scale(impulse_scale);
    const double Gamma = 2.0 * A * n * kVbar / M;
    const int lag = std::max(1, static_cast<int>(std::lround(0.25 / (Gamma * dt))));
    const auto v = record(r, 16000, dt, 100);
    return Friction{decay_rate(v, 1, lag, dt, 40), Gamma};
  };
  const auto f = run(1.0);
  std::printf("piston Gamma = %.5f +- %.5f, 2 A n m vbar / M = %.5f (%.1f sigma)\n", f.rate.mean, f.rate.sigma,
              f.theory, (f.rate.mean - f.theory) / f.rate.sigma);
  EXPECT_LT(std::fabs(f.rate.mean - f.theory), 4.0 * f.rate.sigma);
  EXPECT_LT(f.rate.sigma, 0.06 * f.theory);
  const auto b = run(0.75);
  std::printf("broken (impulse x0.75): Gamma = %.5f +- %.5f vs %.5f (%.1f sigma)\n", b.rate.mean, b.rate.sigma,
              b.theory, (b.rate.mean - b.theory) / b.rate.sigma);
  EXPECT_GT(std::fabs(b.rate.mean - b.theory), 4.0 * b.rate.sigma);
}
