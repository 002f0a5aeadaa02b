/// \file reservoir.hpp
/// \brief The reservoir of a particle patch: hydro cells around the patch
/// filled, every particle substep, with particles drawn from the
/// Chapman–Enskog distribution of the continuum state there (docs/theory.md
/// "The hybrid step").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/gas.hpp"
#include "fluctus/particles/chapman_enskog.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::coupling {

/// \brief What the filler needs besides the states (reduced units).
struct ReservoirParams {
  core::Box patch;       ///< the particle patch, in global hydro cells
  int width = 1;         ///< reservoir shell width in hydro cells (>= 1)
  double mass = 1.0;     ///< particle mass m (mass units)
  double n_eff = 1.0;    ///< N_ef: molecules per simulation particle
  /// \brief η and κ put into Γ: the particle fluid's KINETIC parts η_k(T), κ_k(T)
  /// (for I-DSMC those of hard spheres of diameter sqrt(χ) D, docs/theory.md).
  llns::IdealGas transport;
  /// \brief false: Maxwellian reservoir (Γ = 1), e.g. when no gradient is resolved.
  bool chapman_enskog = true;
  /// \brief b of the sampler's acceptance bound A = 1 + b max(|q|, |τ|); 30 is
  /// Garcia & Alder's, 0 truncates Γ (wrong: for the broken-variant test only).
  double bound_factor = 30.0;
  /// \brief The states carry ρc (component llns::kRhoC): species 1 with probability c = ρc/ρ.
  bool concentration = false;
};

/// \brief The gas of one hydro cell as the filler samples it: n = ρ/m,
/// u = j/ρ, k_B T = (2m/3)(E/ρ − u²/2), c = ρc/ρ, and the gradients of u and
/// k_B T (central differences of the gradient field), in the units of
/// particles::chapman_enskog_state.
struct CellGas {
  double n = 0.0;      ///< number density of molecules (1/length³)
  double k_B_T = 0.0;  ///< energy units
  std::array<double, 3> velocity{0, 0, 0};
  double concentration = 0.0;  ///< probability of species 1
  std::array<std::array<double, 3>, 3> grad_u{};  ///< grad_u[i][j] = ∂_j u_i (1/time)
  std::array<double, 3> grad_kT{0, 0, 0};         ///< ∂_i (k_B T) (energy/length)
};

/// \brief The reservoir shell of a patch and its filler.
///
/// The shell is every hydro cell within `width` cells of the patch (Chebyshev
/// distance, so edges and corners are included), outside it: clipped at
/// non-periodic domain faces, wrapped through periodic ones. fill() appends,
/// for each shell cell this rank owns, a Poisson number of simulation
/// particles with mean n V/N_ef at uniform positions in the cell, with
/// velocities from the Chapman–Enskog distribution (Garcia & Alder 1998;
/// docs/theory.md) of the cell's state at the middle of substep k of K,
/// U = (1 − θ) Uⁿ + θ Uⁿ⁺¹ with θ = (k + 1/2)/K, piecewise constant in space.
/// q and τ come from the gradients of a separate field pair (Gⁿ, Gⁿ⁺¹,
/// interpolated alike): the mean or deterministic continuum field, not the
/// cell-scale noise (the caller picks it; it may be the state itself).
///
/// Random numbers and ids: every draw is keyed by (RngPurpose::kReservoir,
/// key, s) with s = global substep + 1 (0 for fill_patch): the count of cell g
/// by its global hydro cell id in stage 16, particle k of the cell by its own
/// id in stages 17 (position, species) and 18-19 (velocity). The id is
/// 2⁶³ | s·2³⁰ | b·2^kbits | k, b the cell's index in the patch box grown by
/// the width (x fastest; unwrapped indices), kbits = 30 − bits(b): unique over
/// a run, disjoint from an initial gas's ids below 2⁶³, and the same on any
/// rank count.
class Reservoir {
 public:
  /// \param hydro the global hydro grid
  /// \param local this rank's hydro cells (global indices)
  /// \param periodic the directions whose domain faces are periodic
  /// \throws Error (kConfig) for a width < 1, a patch that is empty or leaves
  /// the grid, a shell that wraps onto the patch, or a grown box too large for the ids.
  Reservoir(const core::Grid& hydro, const core::Box& local, std::array<bool, 3> periodic,
            const ReservoirParams& params);

  [[nodiscard]] const ReservoirParams& params() const { return params_; }
  /// \brief This rank's shell cells (global indices inside the grid), in x-fastest order.
  [[nodiscard]] const std::vector<std::array<int, 3>>& cells() const { return cells_; }
  /// \brief The patch grown by the width (global indices, may reach outside the grid).
  [[nodiscard]] const core::Box& grown_box() const { return grown_; }
  /// \brief Largest count of one cell in one substep the ids have room for.
  [[nodiscard]] std::uint64_t max_count() const { return (std::uint64_t{1} << kbits_) - 1; }

  /// \brief The gas of global hydro cell g (owned by this rank) at θ between
  /// the states U0 and U1, gradients from G0 and G1 (owned + ≥ 1 ghost layer
  /// filled in active directions). Throws Error (kNumerical) naming the cell
  /// for a non-positive density or temperature.
  [[nodiscard]] CellGas cell_gas(const std::array<int, 3>& g, double theta, const core::Field& U0,
                                 const core::Field& U1, const core::Field& G0, const core::Field& G1) const;

  /// \brief Appends substep `substep` (0..num_substeps-1) of the run's global
  /// substep count `global_substep` (< 2³² − 1) to `store`: the reservoir's
  /// particles. Returns the number appended.
  std::size_t fill(particles::ParticleStore& store, const core::Field& U0, const core::Field& U1,
                   const core::Field& G0, const core::Field& G1, int substep, int num_substeps,
                   std::uint32_t global_substep, const core::Rng& rng) const;

  /// \brief Appends particles for this rank's PATCH cells drawn from U (its
  /// gradients from G), as the initial particles of a hybrid run (s = 0).
  std::size_t fill_patch(particles::ParticleStore& store, const core::Field& U, const core::Field& G,
                         const core::Rng& rng) const;

  /// \brief The id of particle k of grown-box cell b drawn with key s (see the class).
  [[nodiscard]] std::uint64_t particle_id(std::uint64_t s, std::uint64_t b, std::uint64_t k) const {
    return (std::uint64_t{1} << 63) | (s << 30) | (b << kbits_) | k;
  }

 private:
  std::size_t fill_cell(particles::ParticleStore& store, const std::array<int, 3>& g, std::uint64_t b,
                        const CellGas& gas, std::uint32_t s, const core::Rng& rng) const;

  core::Grid hydro_;
  core::Box local_;
  std::array<bool, 3> periodic_;
  ReservoirParams params_;
  core::Box grown_;
  int kbits_ = 0;
  std::vector<std::array<int, 3>> cells_;        // this rank's shell cells
  std::vector<std::uint64_t> cell_keys_;         // their b (grown-box index)
  std::vector<std::array<int, 3>> patch_cells_;  // this rank's patch cells
  std::vector<std::uint64_t> patch_keys_;
};

}  // namespace fluctus::coupling
