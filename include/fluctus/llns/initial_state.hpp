/// \file initial_state.hpp
/// \brief Initial states of the continuum solver and its conserved totals.
#pragma once

#include <array>
#include <string>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/gas.hpp"

namespace fluctus::llns {

/// \brief Initial state and time-step choice of the `[continuum]` section.
struct ContinuumInit {
  double rho0 = 1.0;                          ///< density (mass/length³)
  double T0 = 1.0;                            ///< temperature (energy units, k_B = 1)
  std::array<double, 3> velocity{0, 0, 0};    ///< mean velocity (length/time)
  std::string kind = "equilibrium";           ///< equilibrium | uniform | sound_wave | shear_wave
  double amplitude = 1e-3;                    ///< relative wave amplitude
  std::array<int, 3> mode{1, 0, 0};           ///< wave mode numbers
  double cfl = 0.0;                           ///< > 0: dt = cfl × stable step (run.dt = 0)
  double concentration = 0.5;                 ///< initial (mean) c, when the state carries ρc (1)
  /// \brief Multiplies the equilibrium standard deviations: sqrt(N_ef) in a
  /// hybrid whose simulation particles stand for N_ef molecules each (its noise_scale).
  double fluctuation_scale = 1.0;
};

/// \brief Fills U with the initial state: uniform, a small-amplitude plane
/// sound or shear wave, or equilibrium fluctuations drawn per cell with the
/// variances of docs/theory.md §P2.5 (keyed by seed and global cell id). A sixth
/// component ρc gets c = init.concentration, plus in equilibrium a fluctuation
/// of variance m c(1 − c)/(ρ ΔV) (docs/theory.md §P6), keyed as the sixth normal of the cell.
/// Equilibrium fluctuations have zero spatial mean (only the k = 0 mode is
/// removed), so the box's mean ρ, v, T (and c) are the given ones; the state is
/// bitwise the same on any number of ranks. Collective.
void initialise_state(core::Field& U, const core::Decomposition& dec, const IdealGas& gas,
                      const ContinuumInit& init, const core::Rng& rng);

/// \brief Global totals ΔV Σ U of mass, momentum and energy (collective).
[[nodiscard]] std::array<double, 5> conserved_totals(const core::Field& U, const core::Decomposition& dec);

/// \brief Global species mass ΔV Σ ρc (mass units) of a state with the
/// concentration component; collective.
[[nodiscard]] double species_total(const core::Field& U, const core::Decomposition& dec);

}  // namespace fluctus::llns
