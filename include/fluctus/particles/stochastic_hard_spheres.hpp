/// \file stochastic_hard_spheres.hpp
/// \brief Stochastic hard-sphere dynamics: grid-free hard-sphere collisions of
/// approaching pairs closer than D, each with a set probability (registry name "shsd").
#pragma once

#include <string>

#include "fluctus/core/grid.hpp"
#include "fluctus/particles/cell_list.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/isotropic_dsmc.hpp"

namespace fluctus::particles {

/// \brief SHSD (Donev, Alder, Garcia, PRL 101:075902, 2008; J. Stat. Mech.
/// P11008, 2009; docs/theory.md §P3.2; docs/theory.md): the candidates of
/// IsotropicDsmc (pairs closer than D = DsmcParams::diameter, from a
/// CellList), but only approaching pairs (v_n = −v_ij·r̂_ij > 0) collide, as
/// hard spheres along their line of centres: v_i −= (v_ij·r̂) r̂,
/// v_j += (v_ij·r̂) r̂, conserving momentum and energy to round-off.
///
/// A candidate collides with probability P = 1 − exp(−Γ v_n Δt),
/// Γ = 3χ/D: the rate per unit of approach, so a pair that closes in by dr
/// collides with probability Γ dr. The two-body equilibrium is then exactly
/// f = e^{−βU(r)} × Maxwellian with the linear-core pseudo-potential
/// βU(r) = Γ (D − r) for r < D (docs/theory.md derives it), which gives the
/// second virial coefficient and, at higher density, the HNC equation of
/// state the tests check (analysis::HncSolver). The non-ideal pressure is the
/// collisional transfer: P = n k_B T + tr W/(3 V Δt) (CollisionVirial).
///
/// Random numbers: pair (a, b), a the smaller id, uses the acceptance uniform
/// of block 0 of (seed, RngPurpose::kCollision, pair_stream_id(a, b), step,
/// kPairStage), words 0-1 (the same bits IsotropicDsmc uses). On any number of
/// ranks, bitwise as on one, as IsotropicDsmc.
class StochasticHardSpheres final : public GridFreeModel {
 public:
  /// \throws Error (kConfig) for non-positive mass, D or χ < 0 (a periodic length
  /// < 2 D or blocks that do not align with the search cells: at the first sweep)
  StochasticHardSpheres(const DsmcParams& params, const core::Grid& cells);

  [[nodiscard]] std::string name() const override { return "shsd"; }
  /// \brief One sweep: bins the particles (the store need not be sorted), then
  /// collides the approaching candidate pairs in the CellList order.
  /// CollisionStats::candidates counts the pairs closer than D (approaching or not).
  /// Collective on a domain.
  CollisionStats collide(ParticleStore& store, const CollisionContext& ctx) override;

  /// \brief Γ = 3χ/D: collision probability per unit length of approach (1/length);
  /// βU(0) = Γ D is the height of the pseudo-potential.
  [[nodiscard]] double rate_per_length() const { return gamma_; }
};

}  // namespace fluctus::particles
