/// \file staggered_rk3.hpp
/// \brief Explicit three-stage RK fluctuating compressible Navier–Stokes on a
/// staggered grid (Balboa et al., MMS 10:1369, 2012, with the energy equation
/// of Srivastava et al., arXiv:2209.11292, 2023), the discretisation of
/// docs/theory.md §4.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/flux_register.hpp"
#include "fluctus/llns/params.hpp"
#include "fluctus/llns/solver.hpp"

namespace fluctus::llns {

/// \brief Advances U = (ρ, j, E[, ρc]) with ρ, E, ρc at cell centres and j_d on
/// the d-faces (docs/theory.md §4). The state is one cell-layout field with the
/// same components as the collocated scheme's; j_d at index i is the value on
/// the *low* d-face of cell i (in an inactive direction j_d is cell-centred).
/// The divergence (faces → cells) and gradient (cells → faces) are exact
/// adjoints, so the stochastic stress needs no node noise: D normals per cell
/// for the diagonal, one per (a, b)-edge with an active direction, one per
/// active face for heat (and for ρc). Walls (no-slip/slip × isothermal/
/// adiabatic) hold j_n = 0 on the wall face; a reservoir holds j_n = ρ_r v_n,r.
/// Mass, momentum and energy are conserved to round-off in a periodic box
/// (flux form; shared faces and edges draw the same global-id-keyed numbers on
/// every rank, so 1, 2 or 4 ranks give bitwise the same fields).
///
/// Flux register (AMAR refluxing): ρ, E, ρc as for the collocated scheme; for
/// j_a the register face (d, I) is the low d-face of the *control volume* of the
/// j_a value at index I (for d = a, the centre of cell I − e_a; for d ≠ a, the
/// low-low (a, d)-edge of cell I), so Σ over the j_a values of a block of cells
/// changes by the registered fluxes through its faces.
class StaggeredRK3 final : public Solver {
 public:
  static constexpr int kGhost = 2;

  StaggeredRK3(const core::Decomposition& decomposition, const LlnsParams& params);

  [[nodiscard]] std::string scheme() const override { return "staggered"; }
  void set_seed(std::uint32_t seed) override;
  /// \brief A zero state: 5 components (6 with the concentration), 2 ghost layers, cell layout.
  [[nodiscard]] core::Field make_state() const override;
  /// \brief One step of length dt (time units) from step number `step` (keys the noise);
  /// leaves U's ghosts filled (fill_ghosts). Collective.
  void advance(core::Field& U, double dt, std::int64_t step) override;
  /// \brief cfl × min(√3/Σ_d 2(|v̄_d| + c_s)/Δx_d, 2.5/(4 ν_max Σ 1/Δx²)): the RK3
  /// imaginary-axis limit √3 of the centred staggered acoustics and the diffusive
  /// limit; collective.
  [[nodiscard]] double stable_dt(const core::Field& U, double cfl) const override;
  [[nodiscard]] const LlnsParams& params() const override { return params_; }
  [[nodiscard]] int num_components() const override { return ncomp_; }
  [[nodiscard]] FluxRegister& flux_register() override { return register_; }
  [[nodiscard]] const FluxRegister& flux_register() const override { return register_; }
  [[nodiscard]] std::array<double, 3> phase_seconds() const override { return seconds_; }
  /// \brief j_d sits on the low d-face (d active); everything else at the cell centre.
  [[nodiscard]] core::Centering centering(int component) const override;
  void fill_ghosts(core::Field& U) const override;
  /// \brief T, v̄ (and c) per owned cell: v̄_d = (j_d,i + j_d,i+e_d)/(2ρ_i),
  /// T = (E − ρ|v̄|²/2)/(ρ c_v).
  void cell_fields(const core::Field& U, core::Field& out) const override;
  /// \brief Face velocities v_d = j_d/ρ_f, ρ_f = (ρ_{i−e_d} + ρ_i)/2, on the owned
  /// indices of `out` (components v_x, v_y, v_z; cell-centred along inactive d).
  void face_velocities(const core::Field& U, core::Field& out) const;

 private:
  void draw_noise(std::int64_t step);
  void fill_boundary_ghosts(core::Field& U) const;
  void primitives(const core::Field& U);
  template <int D>
  void diagonal_stress(double amp0, double w);
  void edge_stress(int a, int b, double amp0, double w);
  void face_fluxes(int d, const core::Field& U, double amp0, double w);
  void momentum_fluxes(const core::Field& U, double register_weight);
  void rhs(const core::Field& U, double dt, double w, double register_weight);
  /// \brief The index range [lo, hi) of the owned cells widened by `lo_off`
  /// below and `hi_off` above along every active direction (inactive: [0, 1)).
  void range(int lo_off, int hi_off, std::array<int, 3>& lo, std::array<int, 3>& hi) const;

  const core::Decomposition* dec_;
  LlnsParams params_;
  core::Rng rng_;
  std::array<bool, 3> active_{};
  int dim_ = 0;
  std::array<double, 3> dx_{};
  std::array<double, 3> inv_dx_{};      ///< 1/Δx_d, 0 along inactive d
  std::array<std::ptrdiff_t, 3> s_{};  ///< index strides, 0 along inactive d
  double dV_ = 1;
  core::Field prim_;    ///< primitives, stresses and scratch fluxes (cell layout, ghost 2)
  core::Field stage_;   ///< RK stage state
  core::Field dU_;      ///< right-hand side (cell layout, ghost 2: the same index as U)
  core::Field noise_;   ///< per noise kind, W_A and W_B (components 2·kind, 2·kind + 1)
  FluxRegister register_;
  std::array<double, 3> seconds_{};
  bool any_boundary_ = false;
  int ncomp_ = 5;
};

}  // namespace fluctus::llns
