// Unit tests of the Chapman–Enskog sampler (docs/theory.md §P3.4), on its own:
// N = 400000 velocities drawn for a state with |q| and |τ| up to 0.1; the
// sampled stress τ̂_ij = −(m⟨c_i c_j⟩ − k_B T δ_ij)/(k_B T) and heat flux
// q̂_i = ⟨(m/2) c² c_i⟩ / ((m/4)(2 k_B T/m)^{3/2}) reproduce the τ and q given
// within 4σ (σ: the sample standard error of each moment), and ⟨c⟩ = 0. A
// sampler with A = 1 (no bound: Γ truncated at 1) and a plain Maxwellian fail.
// Also: the state from gradients follows the §3.4 formulas.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/chapman_enskog.hpp"

namespace fluctus::particles {
namespace {

struct Moments {
  double max_z_tau = 0, max_z_q = 0, max_z_u = 0;
};

ChapmanEnskogState test_state() {
  ChapmanEnskogState s;
  s.k_B_T = 1.5;
  s.velocity = {0.3, -0.2, 0.1};
  s.q = {0.1, -0.06, 0.03};
  s.tau = {{{0.08, 0.1, -0.04}, {0.1, -0.05, 0.06}, {-0.04, 0.06, -0.03}}};
  return s;
}

// Samples from `sampler` and compares the moments with those of `expected`.
Moments measure(const ChapmanEnskogSampler& sampler, const ChapmanEnskogState& expected,
                const char* label) {
  const double m = 2.0, kT = expected.k_B_T;
  const core::Rng rng(2024);
  constexpr int kN = 400000;
  double sc[3][3] = {}, sc2[3][3] = {}, sq[3] = {}, sq2[3] = {}, su[3] = {}, su2[3] = {};
  for (int p = 0; p < kN; ++p) {
    const auto v = sampler.sample(rng, core::RngPurpose::kTest, static_cast<std::uint64_t>(p), 0, 0);
    double c[3], c2 = 0;
    for (int d = 0; d < 3; ++d) {
      c[d] = v[static_cast<std::size_t>(d)] - expected.velocity[static_cast<std::size_t>(d)];
      c2 += c[d] * c[d];
    }
    for (int i = 0; i < 3; ++i) {
      su[i] += c[i];
      su2[i] += c[i] * c[i];
      const double h = 0.5 * m * c2 * c[i];
      sq[i] += h;
      sq2[i] += h * h;
      for (int j = 0; j < 3; ++j) {
        const double x = m * c[i] * c[j];
        sc[i][j] += x;
        sc2[i][j] += x * x;
      }
    }
  }
  const auto mean_se = [](double s, double s2) {
    const double mean = s / kN;
    return std::array<double, 2>{mean, std::sqrt((s2 / kN - mean * mean) / kN)};
  };
  Moments r;
  const double q_unit = 0.25 * m * std::pow(2.0 * kT / m, 1.5);
  for (int i = 0; i < 3; ++i) {
    const auto u = mean_se(su[i], su2[i]);
    r.max_z_u = std::max(r.max_z_u, std::fabs(u[0]) / u[1]);
    const auto q = mean_se(sq[i], sq2[i]);
    const double zq = (q[0] / q_unit - expected.q[static_cast<std::size_t>(i)]) / (q[1] / q_unit);
    r.max_z_q = std::max(r.max_z_q, std::fabs(zq));
    for (int j = 0; j < 3; ++j) {
      const auto t = mean_se(sc[i][j], sc2[i][j]);
      const double tau_hat = -(t[0] - (i == j ? kT : 0.0)) / kT;
      const double z = (tau_hat - expected.tau[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)]) / (t[1] / kT);
      r.max_z_tau = std::max(r.max_z_tau, std::fabs(z));
      if (i <= j)
        std::printf("%s: tau_%d%d sampled %.5f +- %.5f, given %.5f\n", label, i, j, tau_hat, t[1] / kT,
                    expected.tau[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)]);
    }
    std::printf("%s: q_%d sampled %.5f +- %.5f, given %.5f\n", label, i, q[0] / q_unit, q[1] / q_unit,
                expected.q[static_cast<std::size_t>(i)]);
  }
  std::printf("%s: max |z| tau %.2f, q %.2f, mean velocity %.2f\n", label, r.max_z_tau, r.max_z_q, r.max_z_u);
  return r;
}

TEST(ChapmanEnskogSampler, ReproducesTheGivenStressAndHeatFlux) {
  const ChapmanEnskogState s = test_state();
  const Moments r = measure(ChapmanEnskogSampler(s, 2.0), s, "CE sampler");
  EXPECT_LT(r.max_z_tau, 4.0);
  EXPECT_LT(r.max_z_q, 4.0);
  EXPECT_LT(r.max_z_u, 4.0);
}

TEST(ChapmanEnskogSampler, BrokenVariantsFail) {
  const ChapmanEnskogState s = test_state();
  // A = 1: Γ > 1 is cut to 1, the stress and heat flux come out wrong.
  const Moments a = measure(ChapmanEnskogSampler(s, 2.0, 0.0), s, "A = 1 [broken]");
  EXPECT_GT(std::max(a.max_z_tau, a.max_z_q), 4.0);
  // A Maxwellian (q = τ = 0) sampled against the given state.
  ChapmanEnskogState maxwell = s;
  maxwell.q = {0, 0, 0};
  maxwell.tau = {};
  const Moments b = measure(ChapmanEnskogSampler(maxwell, 2.0), s, "Maxwellian [broken]");
  EXPECT_GT(b.max_z_tau, 4.0);
  EXPECT_GT(b.max_z_q, 4.0);
}

TEST(ChapmanEnskogState, FromGradients) {
  const double n = 0.2, kT = 1.2, m = 1.0, eta = 0.18, kappa = 0.68;
  const std::array<std::array<double, 3>, 3> grad_u{{{0.01, 0.02, 0}, {0, -0.01, 0}, {0.03, 0, 0.02}}};
  const std::array<double, 3> grad_T{0.01, 0, -0.02};
  const ChapmanEnskogState s = chapman_enskog_state(n, kT, m, eta, kappa, {0.1, 0, 0}, grad_u, grad_T);
  const double P = n * kT, div = 0.02;
  EXPECT_NEAR(s.q[0], -(kappa / P) * std::sqrt(2 * m / kT) * 0.01, 1e-15);
  EXPECT_NEAR(s.q[2], (kappa / P) * std::sqrt(2 * m / kT) * 0.02, 1e-15);
  EXPECT_NEAR(s.tau[0][1], (eta / P) * 0.02, 1e-15);
  EXPECT_NEAR(s.tau[0][2], (eta / P) * 0.03, 1e-15);
  EXPECT_NEAR(s.tau[2][2], (eta / P) * (0.04 - 2.0 / 3.0 * div), 1e-15);
  EXPECT_NEAR(s.tau[0][0] + s.tau[1][1] + s.tau[2][2], 0.0, 1e-15);
  ChapmanEnskogState bad = s;
  bad.tau[0][1] += 0.1;
  EXPECT_THROW(ChapmanEnskogSampler(bad, 1.0), Error);
}

}  // namespace
}  // namespace fluctus::particles
