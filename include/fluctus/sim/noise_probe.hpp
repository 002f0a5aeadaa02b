/// \file noise_probe.hpp
/// \brief A diagnostic component: a smoothed white-noise field drawn from the
/// counter-based RNG on the decomposed grid. It exercises the whole foundation
/// (RNG keyed by global cell, halo exchange, output, checkpoints) and has an
/// exact answer, so it is the quickest real run and a machine check.
#pragma once

#include <cstdint>
#include <memory>

#include "fluctus/core/field.hpp"
#include "fluctus/sim/component.hpp"

namespace fluctus::sim {

/// \brief Parameters of the `[noise_probe]` section.
struct NoiseProbeParams {
  double amplitude = 1.0;  ///< standard deviation a of the white noise (dimensionless)
  int passes = 1;          ///< smoothing passes of the nearest-neighbour average
};

/// \brief Each step: w_i ~ a N(0,1) in every cell (keyed by seed, step and global
/// cell id), then `passes` times f_i <- (f_i + sum of the 2D active neighbours) / (2D + 1)
/// with halo exchange (D the grid dimension, periodic or zero-padded at walls).
/// Accumulates the per-cell running mean and variance. For one pass in the bulk
/// of a periodic box, Var f = a^2 / (2D + 1); in general a^2 times the sum of the
/// squared smoothing-kernel weights (exact, see exact_variance()).
class NoiseProbe final : public Component {
 public:
  NoiseProbe(const ComponentContext& context, const NoiseProbeParams& params);

  /// \brief Declaration and factory for the registry.
  [[nodiscard]] static ComponentType type();
  /// \brief Exact cell variance of the smoothed field in a periodic box whose
  /// active directions are longer than 2 * passes + 1 cells.
  [[nodiscard]] static double exact_variance(int dimension, int passes, double amplitude);

  [[nodiscard]] std::string name() const override { return "noise_probe"; }
  void advance(std::int64_t step, double time, double dt) override;
  void observables(std::vector<std::pair<std::string, double>>& out) const override;
  [[nodiscard]] std::vector<OutputField> output_fields() const override;
  void save(io::H5File& file, const std::string& group) const override;
  void restore(const io::H5File& file, const std::string& group) override;
  [[nodiscard]] std::optional<Fault> check(std::int64_t step) const override;

  [[nodiscard]] const core::Field& field() const { return field_; }
  /// \brief Running per-cell mean (component 0) and variance (component 1).
  [[nodiscard]] const core::Field& statistics() const { return stats_; }

 private:
  const core::Decomposition* decomposition_;
  const core::Rng* rng_;
  core::Timers* timers_;
  std::size_t phase_rng_, phase_smooth_;
  NoiseProbeParams params_;
  core::Field field_;    ///< "noise": the current smoothed field, with one ghost layer
  core::Field scratch_;  ///< work array of the same layout
  core::Field stats_;    ///< "noise_mean", "noise_var": running per-cell statistics
  core::Field sums_;     ///< running sums of f and f^2 (the exact state for restarts)
  std::int64_t samples_ = 0;
};

}  // namespace fluctus::sim
