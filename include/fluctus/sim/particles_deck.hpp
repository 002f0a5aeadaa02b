/// \file particles_deck.hpp
/// \brief The `[particles]` deck section: its keys, and the parameters and
/// boundaries they give, for the `[particles]` component and any component
/// that runs the same particle fluid (the hybrid's patch).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/initial_state.hpp"

namespace fluctus::sim {

/// \brief Everything `[particles]` sets, besides the boundaries (reduced units).
struct ParticlesParams {
  particles::DsmcParams dsmc;           ///< m, d, N_ef (from density and particles_per_cell)
  particles::GasInit init;              ///< the initial gas (ids 0 .. N-1)
  std::string collision_model = "dsmc";  ///< registry name, or "none"
  std::array<int, 3> refinement{1, 1, 1};  ///< particle cells per hydro cell
  std::int64_t sample_every = 1;        ///< steps between samples of the averages
  bool snapshots = false;               ///< write every particle at each field output
  bool sample_stress = false;           ///< sample P_ab, q_a, p per hydro cell (particles::StressSampler)
  int tally_axis = -1;                  ///< tally the hydro faces normal to this axis (0..2), -1: none
  double dt_over_tau = 0.2;             ///< with run.dt = 0: dt = this × mean collision time
  std::uint32_t seed = 0;               ///< 0: run.seed
  double mean_density = 1.0;            ///< mean mass density ρ̄ (mass/length³)
  /// \brief The particle region in global hydro cells (ParticleDomain; none:
  /// the whole grid). Not a deck key of [particles]: the hybrid sets its patch.
  std::optional<core::Box> region;
};

/// \brief What the `[particles]` section of a deck gives.
struct ParticlesDeck {
  ParticlesParams params;
  particles::DomainBoundaries boundaries;  ///< the faces of the global box
};

/// \brief The collision models a deck can name (the built-in registry).
[[nodiscard]] particles::CollisionModelRegistry particle_collision_models();

/// \brief Declares the `[particles]` section and every key of it
/// (docs/input-reference.md).
void declare_particles_keys(core::Schema& schema);

/// \brief Reads the `[particles]` keys of a validated deck into parameters and
/// boundaries on the grid of `decomposition`. Bad values fail with
/// `deck.toml:LINE: particles.key: what is wrong` (core::Config::fail).
[[nodiscard]] ParticlesDeck read_particles_keys(const core::Config& config, const core::Decomposition& decomposition);

}  // namespace fluctus::sim
