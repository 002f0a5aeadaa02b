// Shared set-up of the DSMC regression tests: a hard-sphere gas in reduced
// units (m = 1, d = 1, k_B T = 1) with the physical density chosen so that the
// mean free path is twice the cell size, λ = 1/(sqrt(2) π n d²) = 2 Δx, and
// N_ef = n V_c / particles_per_cell.
#pragma once

#include <cmath>
#include <memory>
#include <numbers>

#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"

namespace fluctus::particles::test {

struct Gas {
  double dx = 1.0;                ///< cell size
  double lambda = 2.0;            ///< mean free path
  double particles_per_cell = 20;
  [[nodiscard]] double n_phys() const { return 1.0 / (std::sqrt(2.0) * std::numbers::pi * lambda); }
  [[nodiscard]] double n_eff() const { return n_phys() * dx * dx * dx / particles_per_cell; }
  /// Mean collision time λ/⟨v⟩ at k_B T = 1, m = 1.
  [[nodiscard]] double tau() const { return lambda / std::sqrt(8.0 / std::numbers::pi); }
};

/// \brief Peculiar temperature k_B T = (Σ m |v − u|²) / (3N) of the store (m = 1).
inline double temperature(const ParticleStore& s) {
  const ParticleTotals t = totals(s, 1.0);
  const double n = static_cast<double>(s.size());
  double u2 = 0;
  for (double p : t.momentum) u2 += (p / n) * (p / n);
  return (2.0 * t.kinetic_energy / n - u2) / 3.0;
}

}  // namespace fluctus::particles::test
