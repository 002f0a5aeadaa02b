/// \file particles.hpp
/// \brief The `[particles]` component: the particle fluid of a deck
/// (ParticleEngine: initial state with profiles, boundaries per face, collision
/// model by name, sampling onto the hydro grid, checkpoints) as a Simulation
/// component, with diagnostics, output fields and particle snapshots.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fluctus/core/field.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/sim/component.hpp"
#include "fluctus/sim/particle_engine.hpp"
#include "fluctus/sim/particles_deck.hpp"

namespace fluctus::sim {

/// \brief The particle engine as a Simulation component, one particle step per
/// Simulation step (keyed by the step number). Output fields are on the hydro
/// cells: instantaneous particles_{rho, jx, jy, jz, E, rho1} and their running
/// averages particles_*_mean over every sample_every-th step since the start;
/// with particles.sample_stress also particles_{Pxx, ..., Pzz, qx, qy, qz, p}
/// and their _mean (particles::StressSampler).
class Particles final : public Component {
 public:
  Particles(const ComponentContext& ctx, const ParticlesParams& params, const particles::DomainBoundaries& bc);

  /// \brief Declaration of `[particles]` and the factory, for the registry.
  [[nodiscard]] static ComponentType type();

  [[nodiscard]] std::string name() const override { return "particles"; }
  void advance(std::int64_t step, double time, double dt) override;
  void observables(std::vector<std::pair<std::string, double>>& out) const override;
  [[nodiscard]] std::vector<OutputField> output_fields() const override;
  void save(io::H5File& file, const std::string& group) const override;
  void restore(const io::H5File& file, const std::string& group) override;
  [[nodiscard]] std::optional<Fault> check(std::int64_t step) const override;
  [[nodiscard]] std::optional<double> suggested_dt() const override;
  std::vector<std::string> write_files(std::int64_t step, double time) override;

  [[nodiscard]] const ParticleEngine& engine() const { return engine_; }
  [[nodiscard]] ParticleEngine& engine() { return engine_; }
  [[nodiscard]] const particles::Dsmc& dsmc() const { return engine_.dsmc(); }
  [[nodiscard]] particles::Dsmc& dsmc() { return engine_.dsmc(); }
  [[nodiscard]] const ParticlesParams& params() const { return engine_.params(); }
  /// \brief The instantaneous sampled fields (ρ, jx, jy, jz, E, ρ₁) of the current state.
  [[nodiscard]] const core::Field& sampled() const { return engine_.sampled(); }
  /// \brief The running averages.
  [[nodiscard]] core::Field averages() const { return engine_.averages(); }
  [[nodiscard]] std::int64_t samples() const { return engine_.samples(); }

 private:
  const core::Decomposition* dec_;
  ParticleEngine engine_;
  mutable core::Field mean_;  ///< the averages, for output
  mutable core::Field stress_mean_;  ///< the stress averages (particles.sample_stress), for output
  std::int64_t step_ = 0;     ///< steps taken (the Simulation's step count)
  std::string output_dir_, run_name_;
  std::string deck_text_, deck_source_;
  std::uint32_t run_seed_ = 0;
};

}  // namespace fluctus::sim
