/// \file continuum_deck.hpp
/// \brief The `[continuum]` deck section: its keys, and the parameters they
/// give, for the `[continuum]` component and any component that runs the same
/// continuum (the hybrid).
#pragma once

#include <string>

#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"

namespace fluctus::sim {

/// \brief What the `[continuum]` section of a deck gives.
struct ContinuumDeck {
  llns::LlnsParams params;
  llns::ContinuumInit init;
  std::string scheme = "collocated";  ///< "collocated" or "staggered"
};

/// \brief Declares the `[continuum]` section and every key of it (docs/input-reference.md).
void declare_continuum_keys(core::Schema& schema);

/// \brief Reads the `[continuum]` keys of a validated deck on the grid of
/// `decomposition`. Bad values fail with `deck.toml:LINE: continuum.key: what is wrong`.
[[nodiscard]] ContinuumDeck read_continuum_keys(const core::Config& config, const core::Decomposition& decomposition);

}  // namespace fluctus::sim
