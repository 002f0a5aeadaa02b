// Shared by the periodic LLNS equilibrium tests (collocated and staggered):
// compares a measured StructureFactorEstimate of the primitive variables
// (rho, vx, vy, vz, T) with an exact discrete theory, every diagonal pair per
// mode and every cross pair per |k| shell (against the theory averaged over
// the same modes), counting 4σ exceedances (docs/theory.md §P7).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/grid.hpp"

namespace fluctus::test {

/// The variable names, in the order of the theories' primitive covariance.
inline constexpr const char* kEquilibriumVars[5] = {"rho", "vx", "vy", "vz", "T"};

/// What a comparison found.
struct EquilibriumOutcome {
  double z2 = 0;  // Σ z², for the spread of z
  int checks = 0;
  int failures = 0;
  double max_z = 0;
  std::string worst;
  std::array<double, 5> var_z2{};      // per variable: Σ z² of its diagonal pair
  std::array<double, 5> var_z{};       // per variable: Σ of the signed z (a bias shows as mean z ≠ 0)
  std::array<int, 5> var_checks{};     // per variable: number of modes checked
  std::array<double, 5> var_max_z{};   // per variable: max z
  double cross_z2 = 0, cross_max_z = 0;  // cross pairs (shells)
  int cross_checks = 0;

  [[nodiscard]] double rms_z() const { return std::sqrt(z2 / std::max(checks, 1)); }
};

/// Every diagonal and cross pair of rho, vx, vy, vz, T (a ≤ b).
inline std::vector<analysis::VariablePair> equilibrium_pairs() {
  std::vector<analysis::VariablePair> pairs;
  for (int a = 0; a < 5; ++a)
    for (int b = a; b < 5; ++b) pairs.push_back({kEquilibriumVars[a], kEquilibriumVars[b]});
  return pairs;
}

/// Compares `est` with `theory(k)`, the primitive covariance of mode k (NaN
/// entries where the mode has no stationary value, e.g. k = 0), and prints one
/// summary line (with `dt`). On the Nyquist plane of the half-spectrum
/// direction both m and −m are stored (one mode, complex conjugates): only one
/// of them is checked.
/// With `cross_imaginary_per_mode`, the imaginary parts of the cross pairs are
/// also checked mode by mode (the staggered scheme's cell–face pairs, e.g.
/// ρ v_x, have an O(Δt²) imaginary S at finite Δt; a shell average of them
/// over ±k would cancel).
inline EquilibriumOutcome compare_equilibrium(const analysis::StructureFactorEstimate& est, const core::Grid& grid,
                                              double dt,
                                              const std::function<analysis::Matrix5c(const analysis::Wavevector&)>& theory,
                                              bool cross_imaginary_per_mode = false) {
  EquilibriumOutcome out;
  auto index_of = [](const std::string& name) {
    for (int v = 0; v < 5; ++v)
      if (name == kEquilibriumVars[v]) return v;
    return -1;
  };
  // var ≥ 0: a diagonal pair's variable; −1: a cross pair. `scale`: √(S_aa S_bb) of the
  // theory; a standard error below 1e-10 of it means the estimator is zero up to
  // round-off (e.g. Re S of a cell and a face variable at the Nyquist mode, where
  // the two Fourier coefficients are real and imaginary): nothing to test.
  auto check = [&](double measured, double expected, double se, const std::string& what, int var, double scale) {
    if (!std::isfinite(expected) || !(se > 0)) return;  // a mode with no stationary value
    if (se < 1e-10 * scale) return;
    const double signed_z = (measured - expected) / se;
    const double z = std::abs(signed_z);
    ++out.checks;
    out.z2 += z * z;
    if (var >= 0) {
      out.var_z2[var] += z * z;
      out.var_z[var] += signed_z;
      ++out.var_checks[var];
      out.var_max_z[var] = std::max(out.var_max_z[var], z);
    } else {
      out.cross_z2 += z * z;
      ++out.cross_checks;
      out.cross_max_z = std::max(out.cross_max_z, z);
    }
    if (z > 4) ++out.failures;
    // FLUCTUS_VERBOSE=1 prints the checks beyond 3.5σ, FLUCTUS_VERBOSE=2 every check.
    if (const char* verbose = std::getenv("FLUCTUS_VERBOSE"); verbose != nullptr && (z > 3.5 || verbose[0] == '2'))
      std::printf("    z = %.2f %s %.5g vs %.5g se %.3g\n", z, what.c_str(), measured, expected, se);
    if (z > out.max_z) {
      out.max_z = z;
      char buf[160];
      std::snprintf(buf, sizeof buf, ": %.5g vs theory %.5g (se %.2g)", measured, expected, se);
      out.worst = what + buf;
    }
  };
  auto wrap = [&](int m, int d) {
    const int n = grid.cells(d);
    int w = ((m % n) + n) % n;
    return w > n / 2 ? w - n : w;
  };
  std::vector<analysis::Matrix5c> theory_of(est.num_modes());
  for (std::size_t m = 0; m < est.num_modes(); ++m) {
    const auto k = est.wavevector(m);
    const auto& mo = est.mode(m);
    const std::array<int, 3> neg{wrap(-mo[0], 0), wrap(-mo[1], 1), wrap(-mo[2], 2)};
    const bool duplicate = neg != mo && std::make_tuple(neg[2], neg[1], neg[0]) > std::make_tuple(mo[2], mo[1], mo[0]) &&
                           est.find(neg).second == false && est.mode(est.find(neg).first) == neg;
    if (duplicate) {
      theory_of[m].setConstant(std::nan(""));
      continue;
    }
    theory_of[m] = theory(k);
  }
  for (std::size_t pi = 0; pi < est.pairs().size(); ++pi) {
    const auto& pr = est.pairs()[pi];
    const int a = index_of(pr.a), b = index_of(pr.b);
    if (a == b) {
      for (std::size_t m = 0; m < est.num_modes(); ++m) {
        char what[96];
        std::snprintf(what, sizeof what, "S_%s%s at mode (%d,%d,%d)", pr.a.c_str(), pr.b.c_str(), est.mode(m)[0],
                      est.mode(m)[1], est.mode(m)[2]);
        check(est.mean(static_cast<int>(pi), m).real(), theory_of[m](a, b).real(),
              est.standard_error(static_cast<int>(pi), m), what, a, std::abs(theory_of[m](a, a).real()));
      }
      continue;
    }
    if (cross_imaginary_per_mode)
      for (std::size_t m = 0; m < est.num_modes(); ++m) {
        char what[96];
        std::snprintf(what, sizeof what, "Im S_%s%s at mode (%d,%d,%d)", pr.a.c_str(), pr.b.c_str(), est.mode(m)[0],
                      est.mode(m)[1], est.mode(m)[2]);
        check(est.mean(static_cast<int>(pi), m).imag(), theory_of[m](a, b).imag(),
              est.standard_error_imag(static_cast<int>(pi), m), what, -1,
              std::sqrt(std::abs(theory_of[m](a, a).real() * theory_of[m](b, b).real())));
      }
    // Cross pairs: the shell average against the theory averaged over the same modes.
    std::vector<double> th_sum(est.shells().size(), 0.0), weight(est.shells().size(), 0.0);
    std::vector<double> scale(est.shells().size(), 0.0);
    for (std::size_t m = 0; m < est.num_modes(); ++m) {
      const auto k = est.wavevector(m);
      const double kn = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
      for (std::size_t sh = 0; sh < est.shells().size(); ++sh)
        if (kn >= est.shells()[sh].k_lo && kn < est.shells()[sh].k_hi) {
          const double v = theory_of[m](a, b).real();
          if (std::isfinite(v)) {
            th_sum[sh] += est.multiplicity(m) * v;
            weight[sh] += est.multiplicity(m);
            scale[sh] = std::max(scale[sh], std::sqrt(std::abs(theory_of[m](a, a).real() * theory_of[m](b, b).real())));
          }
        }
    }
    for (std::size_t sh = 0; sh < est.shells().size(); ++sh) {
      if (weight[sh] == 0) continue;
      char what[96];
      std::snprintf(what, sizeof what, "S_%s%s on shell %d", pr.a.c_str(), pr.b.c_str(), est.shells()[sh].bin);
      check(est.shell_mean(static_cast<int>(pi), sh), th_sum[sh] / weight[sh],
            est.shell_standard_error(static_cast<int>(pi), sh), what, -1, scale[sh]);
    }
  }
  std::printf("  dt = %.4g; %d checks (rms z %.2f) over %zu modes, %lld snapshots in %lld batches: %d beyond 4 sigma; max z = %.2f (%s)\n",
              dt, out.checks, out.rms_z(), est.num_modes(), static_cast<long long>(est.snapshots()),
              static_cast<long long>(est.batches()), out.failures, out.max_z, out.worst.c_str());
  return out;
}

/// One line per variable: rms z, mean (signed) z and max z of its per-mode checks, and of the cross pairs.
inline void print_per_variable(const EquilibriumOutcome& o) {
  std::printf("   ");
  for (int v = 0; v < 5; ++v)
    if (o.var_checks[v] > 0)
      std::printf(" S_%s%s rms z %.2f mean %+.2f max %.2f (%d);", kEquilibriumVars[v], kEquilibriumVars[v],
                  std::sqrt(o.var_z2[v] / o.var_checks[v]), o.var_z[v] / o.var_checks[v], o.var_max_z[v],
                  o.var_checks[v]);
  if (o.cross_checks > 0)
    std::printf(" cross rms z %.2f max %.2f (%d)", std::sqrt(o.cross_z2 / o.cross_checks), o.cross_max_z, o.cross_checks);
  std::printf("\n");
}

}  // namespace fluctus::test
