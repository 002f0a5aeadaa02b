// Stochastic hard-sphere dynamics (docs/theory.md §P3.2; docs/theory.md "Grid-free
// particle fluids"): equation of state by the virial route and the
// compressibility seen in S(k → 0), against the linear-core pseudo-potential
// βU(r) = Γ (D − r), Γ = 3χ/D, that the collision rule implies.
//
// Theory (derived in docs/theory.md): the rule "an approaching pair closer
// than D collides at rate Γ v_n" has the exact two-body equilibrium
// e^{−βU(r)} × Maxwellian, so at low density P/(n k_B T) = 1 + B₂ n + B₃ n²
// with B₂ = −2π ∫₀^D (e^{−βU} − 1) r² dr (analysis::linear_core_b2; 0.4555 of
// the hard-sphere 2πD³/3 at χ = 1). HNC (analysis::HncSolver) is exact
// through B₃ in both routes, so at n = 0.1 its virial pressure and S(k) are
// the prediction up to O(n³) (≈ 1e-4 here). The time step enters at second
// order ((Γ v_n Δt)²/6 ≈ 2e-3 of the excess at Δt = 0.02).
//
// Measured: P = n k_B T + tr W/(3 V Δt) per step (CollisionVirial; the
// kinetic part is exact, energy being conserved), S(k) = |Σ_j e^{−ik·x_j}|²/N
// at the 61 half-space modes with |m|² ≤ 9 of the box (k ≤ 3 · 2π/L), each
// divided by HNC's S(k) and averaged, a snapshot every 20 steps; errors from
// 20 batch means of 1000 steps (20 time units ≫ the ~5 time-unit decay of the
// slowest modes). Pass: |measured − theory| < 4σ.
//
// Compressibility: S(k → 0) = k_B T ∂n/∂P. The measured S(0) (the mode
// average of S/S_HNC times HNC's S(0), i.e. HNC only supplies the small k²
// shape) against 1/(1 + 2 B₂ n + 3 B₃ n²), B₃ from the HNC pressure.
//
// At n = 0.4, where HNC is an approximation, P, S(0) and g(r) in 25 bins of
// 0.1 D (docs/theory.md §P3.2 (b)) are compared with HNC within stated closure
// allowances (see the test); broken: B₂ alone, the dilute g = e^{−βU}.
//
// Broken variants (each must fail): the pressure without the virial term
// (ideal gas); the fluid run at χ = 1.2 against the χ = 1 theory; the ideal
// S = 1 against the measured S(k).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include "fluctus/analysis/hnc.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/cell_list.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/stochastic_hard_spheres.hpp"

using namespace fluctus;
using namespace fluctus::particles;

namespace {

constexpr int kBatches = 20;
constexpr int kGBins = 25;
constexpr double kGBin = 0.1, kGMax = kGBins * kGBin;  // g(r) histogram: 0 ≤ r < 2.5 D

struct Batches {
  std::vector<double> sum = std::vector<double>(kBatches, 0.0);
  std::vector<int> n = std::vector<int>(kBatches, 0);
  void add(int b, double x) {
    sum[static_cast<std::size_t>(b)] += x;
    ++n[static_cast<std::size_t>(b)];
  }
  [[nodiscard]] double mean() const {
    double s = 0;
    for (int b = 0; b < kBatches; ++b) s += sum[static_cast<std::size_t>(b)] / n[static_cast<std::size_t>(b)];
    return s / kBatches;
  }
  [[nodiscard]] double error() const {
    double v = 0;
    const double m = mean();
    for (int b = 0; b < kBatches; ++b) {
      const double d = sum[static_cast<std::size_t>(b)] / n[static_cast<std::size_t>(b)] - m;
      v += d * d;
    }
    return std::sqrt(v / ((kBatches - 1.0) * kBatches));
  }
};

struct Case {
  double density = 0.1, length = 24.0, dt = 0.02, chi = 1.0;
  int steps = 20000;
};

struct Outcome {
  double kT = 0, n = 0;
  Batches z_excess;  // tr W/(3 V Δt) / (n k_B T)
  Batches s_ratio;   // mode average of S(k) / S_HNC(k)
  double collisions_per_step = 0;
  int modes = 0;
  std::vector<Batches> g = std::vector<Batches>(kGBins);  // g(r) in bins of kGBin up to kGMax
};

Outcome run(const Case& c, const analysis::HncSolution& hnc) {
  const core::Grid cells({4, 4, 4}, {c.length, c.length, c.length});
  DsmcParams p;
  p.diameter = 1.0;
  p.chi = c.chi;
  const core::Rng rng(777);
  CollisionModelRegistry reg;
  register_builtin_collision_models(reg);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p, reg.create("shsd", p, cells), rng);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(std::llround(c.density * c.length * c.length * c.length));
  init_gas(dsmc.store(), cells, g, p.mass, rng, 0, g.num_particles);
  const double N = static_cast<double>(g.num_particles), V = cells.volume();
  Outcome o;
  o.n = N / V;
  {
    const ParticleTotals t = totals(dsmc.store(), 1.0);
    o.kT = 2.0 / 3.0 * t.kinetic_energy / N;  // P_kin = Σ m v²/(3V) = n k_B T exactly
  }
  // Half-space modes with 0 < |m|² ≤ 9 and the HNC S(k) at each.
  std::vector<std::array<double, 3>> ks;
  std::vector<double> s_hnc;
  const double dk = 2.0 * std::numbers::pi / c.length;
  for (int mz = -3; mz <= 3; ++mz)
    for (int my = -3; my <= 3; ++my)
      for (int mx = -3; mx <= 3; ++mx) {
        const int m2 = mx * mx + my * my + mz * mz;
        const bool half = mz > 0 || (mz == 0 && (my > 0 || (my == 0 && mx > 0)));
        if (m2 == 0 || m2 > 9 || !half) continue;
        ks.push_back({dk * mx, dk * my, dk * mz});
        s_hnc.push_back(hnc.structure_factor(dk * std::sqrt(static_cast<double>(m2))));
      }
  o.modes = static_cast<int>(ks.size());
  const int warm = 1000;
  for (int s = 0; s < warm; ++s) dsmc.step(c.dt);
  CellList pairs(cells, kGMax, {true, true, true});
  std::vector<double> hist(kGBins);
  std::uint64_t collisions = 0;
  for (int s = 0; s < c.steps; ++s) {
    const int b = s * kBatches / c.steps;
    collisions += dsmc.step(c.dt).collisions;
    o.z_excess.add(b, dsmc.model()->last_virial()->trace() / (3.0 * V * c.dt) / (o.n * o.kT));
    if (s % 20) continue;
    const ParticleStore& ps = dsmc.store();
    double ratio = 0;
    for (std::size_t q = 0; q < ks.size(); ++q) {
      double re = 0, im = 0;
      for (std::size_t i = 0; i < ps.size(); ++i) {
        const double ph = ks[q][0] * ps.x(0)[i] + ks[q][1] * ps.x(1)[i] + ks[q][2] * ps.x(2)[i];
        re += std::cos(ph);
        im -= std::sin(ph);
      }
      ratio += (re * re + im * im) / N / s_hnc[q];
    }
    o.s_ratio.add(b, ratio / static_cast<double>(ks.size()));
    // g(r): pair counts per shell over the ideal-gas count N(N−1)/(2V) V_shell.
    pairs.build(ps);
    std::fill(hist.begin(), hist.end(), 0.0);
    pairs.for_each_pair([&](std::uint32_t, std::uint32_t, double, double, double, double r2) {
      hist[static_cast<std::size_t>(std::min(kGBins - 1, static_cast<int>(std::sqrt(r2) / kGBin)))] += 1.0;
    });
    for (int q = 0; q < kGBins; ++q) {
      const double r0 = q * kGBin, r1 = r0 + kGBin;
      const double shell = 4.0 * std::numbers::pi / 3.0 * (r1 * r1 * r1 - r0 * r0 * r0);
      o.g[static_cast<std::size_t>(q)].add(b, hist[static_cast<std::size_t>(q)] / (N * (N - 1) / (2.0 * V) * shell));
    }
  }
  o.collisions_per_step = static_cast<double>(collisions) / c.steps;
  return o;
}

// HNC g(r) averaged over the shell [r0, r1) with weight r² (grid points inside it).
double shell_average(const analysis::HncSolution& h, double r0, double r1) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < h.r.size(); ++i)
    if (h.r[i] >= r0 && h.r[i] < r1) {
      num += h.g[i] * h.r[i] * h.r[i];
      den += h.r[i] * h.r[i];
    }
  return num / den;
}

// Bins of g(r) beyond 4σ from `theory(bin)`; prints every bin.
template <class F>
int g_bins_beyond(const Outcome& o, const char* what, F theory) {
  int beyond = 0;
  std::printf("  g(r) %s:", what);
  for (int q = 0; q < kGBins; ++q) {
    const double t = theory(q), m = o.g[static_cast<std::size_t>(q)].mean(), e = o.g[static_cast<std::size_t>(q)].error();
    const bool out = std::fabs(m - t) > 4 * e;
    beyond += out ? 1 : 0;
    if (q % 3 == 0 || out) std::printf(" [%.2f: %.4f+-%.4f vs %.4f%s]", (q + 0.5) * kGBin, m, e, t, out ? " !" : "");
  }
  std::printf(" -> %d of %d bins beyond 4 sigma\n", beyond, kGBins);
  return beyond;
}

analysis::HncSolution hnc_at(double n, double gamma) {
  analysis::HncParams hp;
  hp.density = n;
  hp.points = 8000;
  hp.r_max = 40.0;  // dr = 0.005: D = 1 is a grid point
  return analysis::linear_core_hnc(gamma, 1.0).solve(hp);
}

}  // namespace

TEST(Shsd, LowDensityEquationOfStateAndCompressibility) {
  const Case c;  // n = 0.1, χ = 1, Δt = 0.02, 20 000 steps
  const double gamma = 3.0 * c.chi;
  const analysis::HncSolution hnc = hnc_at(c.density, gamma);
  const double b2 = analysis::linear_core_b2(gamma, 1.0);
  const double b3 = (hnc.virial_pressure - 1.0 - b2 * c.density) / (c.density * c.density);
  const Outcome o = run(c, hnc);
  const double z = 1.0 + o.z_excess.mean(), z_se = o.z_excess.error();
  const double s0 = o.s_ratio.mean() * hnc.s0, s0_se = o.s_ratio.error() * hnc.s0;
  const double s0_eos = 1.0 / (1.0 + 2.0 * b2 * o.n + 3.0 * b3 * o.n * o.n);
  std::printf("[shsd] n = %.4f, chi = %.2f, dt = %.3f: kT %.5f, %.2f collisions/step, %d modes\n", o.n, c.chi, c.dt,
              o.kT, o.collisions_per_step, o.modes);
  std::printf("  P/(n kT) = %.5f +- %.5f; HNC (exact to B3) %.5f (z = %.2f); 1 + B2 n = %.5f (B2 = %.5f, B3 = %.4f)\n",
              z, z_se, hnc.virial_pressure, (z - hnc.virial_pressure) / z_se, 1.0 + b2 * o.n, b2, b3);
  std::printf("  S/S_HNC mode average %.4f +- %.4f; S(0) %.4f +- %.4f vs kT dn/dP %.4f (z = %.2f), HNC S(0) %.4f\n",
              o.s_ratio.mean(), o.s_ratio.error(), s0, s0_se, s0_eos, (s0 - s0_eos) / s0_se, hnc.s0);
  EXPECT_LT(std::fabs(z - hnc.virial_pressure), 4 * z_se);
  EXPECT_LT(std::fabs(o.s_ratio.mean() - 1.0), 4 * o.s_ratio.error());
  EXPECT_LT(std::fabs(s0 - s0_eos), 4 * s0_se);
  // Broken: the pressure without the collisional virial (n k_B T alone).
  std::printf("  broken: no virial term: P/(n kT) = 1, %.1f sigma from HNC\n", (hnc.virial_pressure - 1.0) / z_se);
  EXPECT_GT(std::fabs(1.0 - hnc.virial_pressure), 4 * z_se);
  // Broken: the ideal-gas S(k) = 1 against the measurement.
  std::printf("  broken: ideal S = 1: S(0) = 1 is %.1f sigma from the measured %.4f\n", (1.0 - s0) / s0_se, s0);
  EXPECT_GT(std::fabs(1.0 - s0), 4 * s0_se);
}

TEST(Shsd, WrongCollisionRateFailsTheEquationOfState) {
  Case c;
  c.chi = 1.2;  // run at χ = 1.2, compare with the χ = 1 theory
  const analysis::HncSolution hnc = hnc_at(c.density, 3.0);
  const Outcome o = run(c, hnc);
  const double z = 1.0 + o.z_excess.mean(), z_se = o.z_excess.error();
  std::printf("[shsd] broken: chi = 1.2 against chi = 1 theory: P/(n kT) = %.5f +- %.5f vs %.5f (%.1f sigma)\n", z,
              z_se, hnc.virial_pressure, (z - hnc.virial_pressure) / z_se);
  EXPECT_GT(std::fabs(z - hnc.virial_pressure), 4 * z_se);
}

TEST(Shsd, ModerateDensityAgainstHnc) {
  // HNC is an approximation at n D³ = 0.4 (exact only through B₃), so this is
  // a check of the model against it with stated allowances for the closure
  // (|ΔZ| < 0.01, |ΔS(0)| < 0.02, |Δg| < 0.02 per bin), not a 4σ test of an
  // exact theory; the numbers and their errors are printed. The broken
  // variants (B₂ alone for Z; the dilute g = e^{−βU}) exceed the allowances.
  Case c;
  c.density = 0.4;
  c.length = 16.0;
  c.dt = 0.01;
  c.steps = 40000;  // batches of 20 time units
  const analysis::HncSolution hnc = hnc_at(c.density, 3.0);
  const Outcome o = run(c, hnc);
  const double z = 1.0 + o.z_excess.mean(), z_se = o.z_excess.error();
  const double s0 = o.s_ratio.mean() * hnc.s0, s0_se = o.s_ratio.error() * hnc.s0;
  const double z_b2 = 1.0 + analysis::linear_core_b2(3.0, 1.0) * o.n;
  std::printf("[shsd] n = %.4f, chi = 1, dt = %.3f: %.2f collisions/step\n", o.n, c.dt, o.collisions_per_step);
  std::printf("  P/(n kT) = %.5f +- %.5f vs HNC %.5f (diff %.5f, z = %.2f); broken 1 + B2 n = %.5f (diff %.4f)\n", z,
              z_se, hnc.virial_pressure, z - hnc.virial_pressure, (z - hnc.virial_pressure) / z_se, z_b2, z - z_b2);
  std::printf("  S(0) %.4f +- %.4f vs HNC %.4f (diff %.4f, z = %.2f)\n", s0, s0_se, hnc.s0, s0 - hnc.s0,
              (s0 - hnc.s0) / s0_se);
  EXPECT_LT(std::fabs(z - hnc.virial_pressure), 0.01);
  EXPECT_GT(std::fabs(z - z_b2), 0.01);
  EXPECT_LT(std::fabs(s0 - hnc.s0), 0.02);
  // g(r) per bin of 0.1 D up to 2.5 D against HNC's shell averages.
  double worst = 0, worst_dilute = 0;
  (void)g_bins_beyond(o, "vs HNC", [&](int q) {
    const double t = shell_average(hnc, q * kGBin, (q + 1) * kGBin);
    worst = std::max(worst, std::fabs(o.g[static_cast<std::size_t>(q)].mean() - t));
    return t;
  });
  (void)g_bins_beyond(o, "broken: vs exp(-beta U)", [&](int q) {
    const double r = (q + 0.5) * kGBin;
    const double t = r < 1.0 ? std::exp(-3.0 * (1.0 - r)) : 1.0;
    worst_dilute = std::max(worst_dilute, std::fabs(o.g[static_cast<std::size_t>(q)].mean() - t));
    return t;
  });
  std::printf("  max |g - g_HNC| = %.4f; broken max |g - exp(-beta U)| = %.4f\n", worst, worst_dilute);
  EXPECT_LT(worst, 0.02);
  EXPECT_GT(worst_dilute, 0.02);
}
