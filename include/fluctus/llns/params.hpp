/// \file params.hpp
/// \brief The parameters shared by the continuum LLNS schemes: the layout of
/// the conserved state, the RK3 noise weights and LlnsParams.
#pragma once

#include "fluctus/llns/boundary.hpp"
#include "fluctus/llns/gas.hpp"

namespace fluctus::llns {

/// \brief Component indices of the conserved state U = (ρ, j_x, j_y, j_z, E[, ρc]).
enum : int { kRho = 0, kJx = 1, kJy = 2, kJz = 3, kEnergy = 4, kRhoC = 5 };

/// \brief Stage weights of the noise: stage k uses W_A + w_k W_B (docs/theory.md §2).
struct RK3Weights {
  double w1 = 0, w2 = 0, w3 = 0;
  bool two_noises = true;  ///< false: every stage uses W_A alone ("RK3 with a single noise")
  /// \brief The weakly second-order weights ((2√2+√3)/5, (−4√2+3√3)/5, (√2−2√3)/10).
  [[nodiscard]] static RK3Weights donev();
  /// \brief (−√3, √3, 0), the choice of Balboa et al. 2012.
  [[nodiscard]] static RK3Weights balboa();
  /// \brief One noise per step, the same in every stage.
  [[nodiscard]] static RK3Weights single_noise();
};

/// \brief Parameters of the LLNS solvers (collocated and staggered).
struct LlnsParams {
  IdealGas gas;
  bool noise = true;         ///< false: deterministic Navier–Stokes, same code path
  double noise_scale = 1.0;  ///< multiplies every stochastic flux (1: physical; tests break it on purpose)
  RK3Weights weights = RK3Weights::donev();
  /// \brief Per domain face; must be periodic exactly where the decomposition is
  /// (inactive directions are ignored). Default: periodic everywhere.
  Boundaries boundaries{};
  /// \brief The √2 of the noise on wall and reservoir faces and nodes (docs/theory.md
  /// §2.1); false drops it (a broken variant, for tests only).
  bool wall_noise_correction = true;
  /// \brief Carry a passive concentration c as a sixth conserved component ρc
  /// (binary mixture of identical species, docs/theory.md §2.2).
  /// false: 5 components, and every number of the run is unchanged.
  bool concentration = false;
  /// \brief Diffusion coefficient χ of c (length²/time); must be > 0 when on.
  double chi = 0.0;
};

}  // namespace fluctus::llns
