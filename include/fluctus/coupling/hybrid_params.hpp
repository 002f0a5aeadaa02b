/// \file hybrid_params.hpp
/// \brief The parameters of the AMAR hybrid and the gas the continuum must be
/// for a given particle fluid (docs/theory.md "The hybrid step").
#pragma once

#include <string>

#include "fluctus/core/grid.hpp"
#include "fluctus/llns/gas.hpp"
#include "fluctus/particles/collision_model.hpp"

namespace fluctus::coupling {

/// \brief Where the reservoir's Chapman–Enskog gradients come from.
enum class ReservoirGradients {
  kMean,   ///< a running mean of the continuum state (the fluctuating hybrid: not the cell-scale noise)
  kState,  ///< the continuum state itself (the deterministic hybrid, whose state is the mean field)
  kNone,   ///< none: a Maxwellian reservoir
};

/// \brief What `[hybrid]` sets (reduced units).
struct HybridParams {
  core::Box patch;          ///< the particle patch in global hydro cells
  int reservoir_width = 1;  ///< hydro cells of reservoir around the patch
  int substeps = 1;         ///< K: particle substeps per continuum step, Δt_P = Δt_H/K
  ReservoirGradients gradients = ReservoirGradients::kMean;
  /// \brief e-folding time of the running mean (continuum steps), for kMean.
  double mean_steps = 100.0;
  /// \brief false: skip the reflux (step 4), so the continuum keeps Φ_H — a
  /// deliberately broken variant for the conservation test; not a deck key.
  bool reflux = true;
};

/// \brief The continuum gas a particle fluid needs, and what the reservoir puts in Γ.
struct ConsistentGas {
  /// \brief The continuum's equation of state and transport: the particle fluid's.
  llns::IdealGas continuum;
  /// \brief η_k(T), κ_k(T) for the reservoir's Chapman–Enskog Γ: the kinetic parts only.
  llns::IdealGas reservoir;
  /// \brief Multiplies the continuum's stochastic fluxes: sqrt(N_ef), so that the
  /// continuum fluctuates as a gas of simulation particles does (each carrying
  /// N_ef molecules: every equilibrium variance is N_ef times the molecular one).
  double noise_scale = 1.0;
  /// \brief Range of the particle interaction (length units): 0 for the cell-based
  /// "dsmc" (reservoir particles collide only within reservoir cells), the
  /// collision diameter D for the grid-free models.
  double interaction_range = 0.0;
};

/// \brief The continuum gas of the collision model `model` with parameters `p`:
/// "dsmc", the hard-sphere ideal gas of diameter d (η, κ of the first
/// Sonine correction), in Γ the same η, κ (all kinetic).
/// \throws Error (kConfig, where "particles.collision_model") for "shsd" (its
/// equation of state is not the continuum's ideal gas), "idsmc" (its
/// collisional conductivity has no closed form here yet) and "none" (no
/// transport at all), naming why.
[[nodiscard]] ConsistentGas consistent_gas(const std::string& model, const particles::DsmcParams& p);

/// \brief The shortest reservoir (length units) that supplies every particle
/// that can enter the patch in one substep: the interaction range plus
/// 3 sqrt(2 k_B T/m) Δt_P (a flux beyond three most-probable speeds is e⁻⁹ ≈ 10⁻⁴
/// of the total), at the hottest temperature of the run.
[[nodiscard]] double reservoir_length_needed(const ConsistentGas& gas, double k_B_T_max, double mass,
                                             double dt_particle);

/// \brief The particle Courant number (|u|_max + 3 sqrt(2 k_B T_max/m)) Δt_P /
/// min Δx over the active directions of `cells` (the particle cells).
[[nodiscard]] double particle_courant(double speed_max, double k_B_T_max, double mass, double dt_particle,
                                      const core::Grid& cells);

}  // namespace fluctus::coupling

namespace fluctus::coupling {

/// \brief The run-time checks of a hybrid with continuum step dt (Δt_P = dt/K),
/// hottest k_B T and largest speed |u| of the run (the particle cells `cells`):
/// - the particle Courant number (particle_courant) must be <= 1 (else `hybrid.substeps`);
/// - the reservoir, width × Δx_d, must be at least reservoir_length_needed along
///   every direction it exists in (else `hybrid.reservoir_width`);
/// - the patch, patch.n_d × Δx_d, too: a particle must not cross it and the
///   reservoir on its far side within one substep (else `hybrid.patch_n`).
/// \throws Error (kConfig) whose where() is the key to change.
void check_hybrid_steps(const HybridParams& params, const ConsistentGas& gas, const core::Grid& hydro,
                        const core::Grid& cells, double dt, double k_B_T_max, double speed_max);

}  // namespace fluctus::coupling
