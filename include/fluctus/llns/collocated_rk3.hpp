/// \file collocated_rk3.hpp
/// \brief Explicit three-stage RK fluctuating compressible Navier–Stokes on a
/// collocated grid (Donev, Vanden-Eijnden, Garcia, Bell, CAMCOS 5:149, 2010),
/// with the discretisation of docs/theory.md §2.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/flux_register.hpp"
#include "fluctus/llns/params.hpp"
#include "fluctus/llns/solver.hpp"

namespace fluctus::llns {

/// \brief Advances U = (ρ, j, E[, ρc]) by the RK3 scheme of
/// docs/theory.md §2: fourth-order interpolated hyperbolic fluxes, compact
/// heat and viscous fluxes plus the node part of the stress, stochastic fluxes
/// on faces and nodes with discrete fluctuation–dissipation balance. Inactive
/// directions carry no flux and no noise. Non-periodic faces get walls or
/// reservoirs by ghost cells of definite parity (docs/theory.md §2.1). Mass,
/// momentum and energy are conserved to round-off in a periodic box (mass, and
/// energy at adiabatic resting walls, in a closed one) (flux form; a face shared by two ranks computes the
/// same flux on both, from the same global-id-keyed random numbers).
class CollocatedRK3 : public Solver {
 public:
  static constexpr int kGhost = 2;

  CollocatedRK3(const core::Decomposition& decomposition, const LlnsParams& params);

  /// \brief The run's seed: the key of every stochastic flux.
  void set_seed(std::uint32_t seed) override;
  /// \brief A zero state with the solver's layout (5 components, 6 with the
  /// concentration, 2 ghost layers).
  [[nodiscard]] core::Field make_state() const override;
  /// \brief One step of length dt (time units) from step number `step` (keys the noise).
  void advance(core::Field& U, double dt, std::int64_t step) override;
  /// \brief Largest stable dt estimate: advective cfl · min Δx/(|v| + c_s) and
  /// the diffusive limit; collective.
  [[nodiscard]] double stable_dt(const core::Field& U, double cfl) const override;

  [[nodiscard]] const LlnsParams& params() const override { return params_; }
  /// \brief Conserved components of the state: 5, or 6 with the concentration.
  [[nodiscard]] int num_components() const override { return ncomp_; }
  [[nodiscard]] FluxRegister& flux_register() override { return register_; }
  [[nodiscard]] const FluxRegister& flux_register() const override { return register_; }
  /// \brief Cumulative time spent drawing random numbers, in fluxes, in halo exchange (s).
  [[nodiscard]] std::array<double, 3> phase_seconds() const override { return seconds_; }
  [[nodiscard]] std::string scheme() const override { return "collocated"; }
  /// \brief Every component is cell-centred.
  [[nodiscard]] core::Centering centering(int /*component*/) const override { return core::Centering::cell(); }
  void fill_ghosts(core::Field& U) const override;
  void cell_fields(const core::Field& U, core::Field& out) const override;

 private:
  void draw_noise(std::int64_t step);
  void primitives(const core::Field& U);
  void fill_boundary_ghosts(core::Field& U) const;
  /// \brief Node-noise factor per active diagonal at node (local index) `n`: √2 per
  /// wall plane it lies on; 0 on tangential diagonals at no-slip walls and reservoirs.
  template <int D>
  void node_noise_factors(const std::array<int, 3>& n, std::array<double, D>& fac) const;
  void rhs(const core::Field& U, double dt, double w, double register_weight);
  template <int D>
  void node_stress_d(double noise_amp_scale, double w);
  template <int D>
  void face_fluxes_d(int d, const core::Field& U, double noise_amp_scale, double w);
  void divergence_row(int d, int j, int k);

  const core::Decomposition* dec_;
  LlnsParams params_;
  core::Rng rng_;
  std::array<bool, 3> active_{};
  std::array<int, 3> act_{};  ///< the active directions, in order
  int dim_ = 0;               ///< how many
  std::array<double, 3> dx_{};
  double dV_ = 1;
  core::Field prim_;   ///< v_x, v_y, v_z, T, P, η, κ[, c] on cells (ghost 2)
  core::Field stage_;  ///< RK stage state
  core::Field dU_;     ///< right-hand side on owned cells
  std::array<core::Field, 3> flux_;     ///< face fluxes per direction (5 components)
  /// Per d-face, in the layout of flux_[d] (component m at m * its component_stride()):
  /// 4 normals (j_x, j_y, j_z, E) per set, set A also both of ρc; per node, in the
  /// layout of node_, the normal of set A and of set B. Stored as float (draw_noise).
  std::array<std::vector<float>, 3> noise_a_, noise_b_;
  std::vector<float> node_noise_;
  std::vector<double> noise_row_;  ///< one row of draws before rounding
  core::Field node_;   ///< node stress T_ba, component 3b + a (flux of j_a through b-faces)
  FluxRegister register_;
  std::array<double, 3> seconds_{};
  bool any_boundary_ = false;  ///< this rank's box touches a non-periodic domain face
  int ncomp_ = 5;              ///< conserved components (6 with the concentration)
};

}  // namespace fluctus::llns
