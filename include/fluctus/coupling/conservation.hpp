/// \file conservation.hpp
/// \brief The conservation bookkeeping of the hybrid step: what the hybrid
/// conserves (particles + continuum cells outside the patch) and the
/// overwrite of the patch cells by the particle sums (docs/theory.md "The
/// hybrid step").
#pragma once

#include <array>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::coupling {

/// \brief Conserved totals (physical: each simulation particle counts N_ef molecules).
struct Totals {
  double mass = 0.0;                        ///< mass units
  std::array<double, 3> momentum{0, 0, 0};  ///< momentum units
  double energy = 0.0;                      ///< energy units
  double species1 = 0.0;                    ///< mass of species 1 (the continuum's ρc integrated)

  Totals& operator+=(const Totals& o) {
    mass += o.mass;
    for (std::size_t d = 0; d < 3; ++d) momentum[d] += o.momentum[d];
    energy += o.energy;
    species1 += o.species1;
    return *this;
  }
};

/// \brief Σ U ΔV over this rank's owned hydro cells of U that lie OUTSIDE the
/// patch (ρc only if U has the component llns::kRhoC). Local.
[[nodiscard]] Totals continuum_totals_outside(const core::Field& U, const core::Grid& hydro, const core::Box& patch);

/// \brief Σ N_ef m (1, v, v²/2) over the particles of `store` (and the mass of
/// species 1). Local.
[[nodiscard]] Totals particle_totals(const particles::ParticleStore& store, double mass, double n_eff);

/// \brief The hybrid's invariant: continuum_totals_outside + particle_totals,
/// summed over the ranks of `comm` (collective). In a periodic box (and, for
/// mass and energy, in a box with adiabatic resting walls) it is constant to
/// round-off when every patch-boundary flux is refluxed.
[[nodiscard]] Totals hybrid_totals(const core::Field& U, const core::Grid& hydro, const core::Box& patch,
                                   const particles::ParticleStore& store, double mass, double n_eff,
                                   const core::Comm& comm);

/// \brief Step 3 of the hybrid step: U ← the particle sums in the patch cells.
/// `sums` holds (ρ, jx, jy, jz, E, ρ₁) on this rank's hydro block (the
/// output of particles::sample_onto_hydro, the same box as U's); the patch
/// cells this rank owns get ρ, j, E and, if U carries it, ρc = ρ₁, copied
/// exactly. Cells outside the patch are untouched.
void overwrite_patch(core::Field& U, const core::Field& sums, const core::Box& patch);

}  // namespace fluctus::coupling
