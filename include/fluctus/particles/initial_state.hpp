/// \file initial_state.hpp
/// \brief Initial particles: uniform density, Maxwellian velocities, from the counter-based Rng.
#pragma once

#include <array>
#include <cstdint>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief A uniform gas at rest or in uniform motion.
struct MaxwellianInit {
  double particles_per_cell = 10.0;          ///< mean simulation particles per cell
  double k_B_T = 1.0;                        ///< k_B T (energy units)
  std::array<double, 3> velocity{0, 0, 0};   ///< mean velocity u (length/time units)
  std::uint64_t first_id = 0;                ///< ids are first_id, first_id + 1, ...
  std::uint8_t species = 0;
};

/// \brief Appends N = round(particles_per_cell × cells) particles, uniform over
/// the box of `cells` (so cell counts are multinomial, as in equilibrium) with
/// velocities u + sqrt(k_B T/m) N(0, 1) per component. Particle p's numbers are
/// keyed by (RngPurpose::kParticleInit, id, step 0): uniforms 0..2 (stage 0)
/// place it, normals 0..2 (stage 1) give its velocity, so the state does not
/// depend on the rank count. Returns the number added.
/// \param mass particle mass m (mass units)
std::size_t init_maxwellian(ParticleStore& store, const core::Grid& cells,
                            const MaxwellianInit& init, double mass, const core::Rng& rng);

}  // namespace fluctus::particles
