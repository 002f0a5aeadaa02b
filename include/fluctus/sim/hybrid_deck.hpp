/// \file hybrid_deck.hpp
/// \brief The `[hybrid]` deck section: a particle patch inside the continuum
/// (docs/theory.md "The hybrid step"). The continuum is the deck's
/// `[continuum]` section, the particle fluid its `[particles]` section: the
/// hybrid reads both (the Simulation then builds neither on its own).
#pragma once

#include <string>
#include <vector>

#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/coupling/hybrid_params.hpp"
#include "fluctus/sim/continuum_deck.hpp"
#include "fluctus/sim/particles_deck.hpp"

namespace fluctus::sim {

/// \brief What a hybrid deck gives.
struct HybridDeck {
  ContinuumDeck continuum;  ///< with the particle fluid's gas and noise scale (unless the deck overrides them)
  ParticlesDeck particles;  ///< no initial gas: the patch is filled from the continuum's initial state
  coupling::HybridParams hybrid;
  coupling::ConsistentGas gas;
  std::vector<std::string> warnings;  ///< deck values that override the consistent gas
  double k_B_T_max = 1.0;  ///< hottest temperature the deck names (initial state, walls, reservoirs)
  double speed_max = 0.0;  ///< largest speed it names
};

/// \brief Declares the `[hybrid]` section and its keys (docs/input-reference.md).
void declare_hybrid_keys(core::Schema& schema);

/// \brief Reads `[hybrid]`, `[continuum]` and `[particles]` of a validated
/// deck and checks them together. Fails (`deck.toml:LINE: key: what is wrong`)
/// for: a missing `[continuum]` or `[particles]`, a patch outside the grid or
/// not covering an inactive direction, the staggered scheme (its momenta sit on
/// faces that are not the patch's control volumes), a particle fluid whose
/// gas the continuum cannot be (coupling::consistent_gas), the concentration
/// (the face tally does not count species), particles.density unlike
/// continuum.density, and, when run.dt > 0, the checks of
/// coupling::check_hybrid_steps (Courant number, reservoir and patch thickness).
[[nodiscard]] HybridDeck read_hybrid_keys(const core::Config& config, const core::Decomposition& decomposition);

}  // namespace fluctus::sim
