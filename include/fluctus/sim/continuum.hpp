/// \file continuum.hpp
/// \brief The `[continuum]` component: the fluctuating compressible
/// Navier–Stokes solver run from a deck (initial state, output, diagnostics,
/// checkpoints, fault checks).
#pragma once

#include <array>
#include <memory>
#include <string>

#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/initial_state.hpp"
#include "fluctus/sim/component.hpp"

namespace fluctus::sim {

/// \brief The continuum solver as a Simulation component.
class Continuum final : public Component {
 public:
  Continuum(const ComponentContext& ctx, const llns::LlnsParams& params, const llns::ContinuumInit& init);

  /// \brief Declaration of `[continuum]` and the factory, for the registry.
  [[nodiscard]] static ComponentType type();

  [[nodiscard]] std::string name() const override { return "continuum"; }
  void advance(std::int64_t step, double time, double dt) override;
  void observables(std::vector<std::pair<std::string, double>>& out) const override;
  [[nodiscard]] std::vector<OutputField> output_fields() const override;
  void save(io::H5File& file, const std::string& group) const override;
  void restore(const io::H5File& file, const std::string& group) override;
  [[nodiscard]] std::optional<Fault> check(std::int64_t step) const override;
  [[nodiscard]] std::optional<double> suggested_dt() const override;

  [[nodiscard]] const core::Field& state() const { return U_; }
  [[nodiscard]] core::Field& state() { return U_; }
  [[nodiscard]] llns::CollocatedRK3& solver() { return *solver_; }

 private:
  const core::Decomposition* dec_;
  const core::Log* log_;
  core::Timers* timers_;
  std::array<std::size_t, 3> phases_;  ///< timer phases continuum.rng, .fluxes, .halo
  std::unique_ptr<llns::CollocatedRK3> solver_;
  llns::ContinuumInit init_;
  core::Field U_;
  mutable core::Field derived_;  ///< T, v_x, v_y, v_z for output
  bool warned_ = false;
};

}  // namespace fluctus::sim
