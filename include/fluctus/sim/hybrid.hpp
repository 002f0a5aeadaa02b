/// \file hybrid.hpp
/// \brief The `[hybrid]` component: a DSMC particle patch inside the
/// fluctuating continuum, coupled by the AMAR state-flux method
/// (coupling::AmarCoupler; docs/theory.md "The hybrid step").
#pragma once

#include <array>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "fluctus/core/field.hpp"
#include "fluctus/coupling/amar_coupler.hpp"
#include "fluctus/coupling/conservation.hpp"
#include "fluctus/sim/component.hpp"
#include "fluctus/sim/continuum.hpp"
#include "fluctus/sim/hybrid_deck.hpp"
#include "fluctus/sim/particle_engine.hpp"

namespace fluctus::sim {

/// \brief Owns the continuum (a Continuum on the deck's [continuum]) and the
/// patch particles (a ParticleEngine on its [particles]) and runs, per step of
/// length Δt_H: the continuum step with the register on the patch boundary;
/// K substeps of reservoir fill, stream (crossings counted), sort, collide,
/// removal outside the patch; the overwrite of the patch cells by the particle
/// sums; the reflux U ← U − Φ_H + Φ_p. Timed as hybrid.continuum,
/// .reservoir, .particles, .sync, .reflux.
class Hybrid final : public Component {
 public:
  Hybrid(const ComponentContext& ctx, const HybridDeck& deck);

  /// \brief Declaration of `[hybrid]` and the factory, for the registry.
  [[nodiscard]] static ComponentType type();

  [[nodiscard]] std::string name() const override { return "hybrid"; }
  void advance(std::int64_t step, double time, double dt) override;
  /// \brief The continuum's totals, then the hybrid's invariant (hybrid.mass,
  /// .momentum_*, .energy: particles + continuum outside the patch), the particle
  /// count and the net mass, momentum and energy that entered the patch in the last step.
  void observables(std::vector<std::pair<std::string, double>>& out) const override;
  /// \brief The continuum's fields, the patch mask (1 in the patch) and the
  /// particles' sums in the patch (hybrid_particles_rho, _jx, _jy, _jz, _E).
  [[nodiscard]] std::vector<OutputField> output_fields() const override;
  void save(io::H5File& file, const std::string& group) const override;
  void restore(const io::H5File& file, const std::string& group) override;
  [[nodiscard]] std::optional<Fault> check(std::int64_t step) const override;
  /// \brief The smaller of the continuum's step and K particle steps.
  [[nodiscard]] std::optional<double> suggested_dt() const override;

  [[nodiscard]] const core::Field& state() const { return continuum_->state(); }
  [[nodiscard]] const Continuum& continuum() const { return *continuum_; }
  [[nodiscard]] const ParticleEngine& particles() const { return *engine_; }
  [[nodiscard]] const coupling::AmarCoupler& coupler() const { return *coupler_; }
  /// \brief The invariant now (collective).
  [[nodiscard]] coupling::Totals totals() const;

 private:
  void copy_with_ghosts(const core::Field& from, core::Field& to) const;
  void sample_patch();

  const core::Decomposition* dec_;
  core::Timers* timers_;
  std::array<std::size_t, 5> phases_;  ///< continuum, reservoir, particles, sync, reflux
  HybridDeck deck_;
  core::Rng rng_;                       ///< the particles' key (the reservoir's numbers)
  std::unique_ptr<Continuum> continuum_;
  std::unique_ptr<ParticleEngine> engine_;
  std::unique_ptr<coupling::AmarCoupler> coupler_;
  core::Field U0_, G0_, G1_;  ///< Uⁿ and the gradient fields of the step (solver layout)
  core::Field mean_;          ///< running mean of the continuum state (reservoir_gradients = mean)
  core::Field sums_;          ///< the particles' (ρ, j, E, ρ₁) in the patch cells (0 elsewhere)
  core::Field mask_;          ///< 1 in the patch, 0 elsewhere
  std::array<std::vector<double>, 3> x0_, v0_;  ///< positions and velocities before a stream
  coupling::Totals inflow_;   ///< what entered the patch in the last step
  bool checked_dt_ = false;
};

}  // namespace fluctus::sim
