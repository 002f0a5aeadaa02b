/// \file chapman_enskog.hpp
/// \brief Velocities from the Chapman–Enskog distribution of a hydrodynamic state (docs/theory.md §P3.4).
#pragma once

#include <array>
#include <cstdint>

#include "fluctus/core/rng.hpp"

namespace fluctus::particles {

/// \brief A local hydrodynamic state with its first-order (Navier–Stokes)
/// non-equilibrium part, in the dimensionless form of Garcia & Alder (JCP
/// 140:66, 1998): with C the thermal velocity over sqrt(2 k_B T/m),
/// f = f_M(C) Γ(C), Γ = 1 + (q·C)((2/5)C² − 1) − C·τ·C.
/// Its moments (derived in docs/theory.md): m⟨c_i c_j⟩ = k_B T (δ_ij − τ_ij)
/// for traceless τ, i.e. the viscous stress is P τ; ⟨(m/2) c² c⟩ =
/// (m/4)(2 k_B T/m)^{3/2} q, i.e. the heat flux is n (m/4)(2 k_B T/m)^{3/2} q; ⟨c⟩ = 0.
struct ChapmanEnskogState {
  double k_B_T = 1.0;                         ///< k_B T (energy units)
  std::array<double, 3> velocity{0, 0, 0};    ///< mean velocity u (length/time units)
  std::array<double, 3> q{0, 0, 0};           ///< dimensionless heat flux q (§3.4)
  std::array<std::array<double, 3>, 3> tau{}; ///< dimensionless stress τ (symmetric, traceless)
};

/// \brief The §3.4 state of a gas with number density n, temperature k_B T and
/// gradients: q_i = −(κ/P) sqrt(2m/(k_B T)) ∂_i(k_B T), τ_ij = (η/P)(∂_j u_i +
/// ∂_i u_j − (2/3) δ_ij ∇·u), P = n k_B T.
/// \param eta shear viscosity (mass/(length time))
/// \param kappa thermal conductivity over k_B (1/(length time)): the heat flux is −κ ∇(k_B T)
/// \param grad_u grad_u[i][j] = ∂_j u_i (1/time)
/// \param grad_kT ∂_i (k_B T) (energy/length)
[[nodiscard]] ChapmanEnskogState chapman_enskog_state(
    double n, double k_B_T, double mass, double eta, double kappa,
    const std::array<double, 3>& velocity, const std::array<std::array<double, 3>, 3>& grad_u,
    const std::array<double, 3>& grad_kT);

/// \brief Draws velocities from f_M Γ by acceptance–rejection (Garcia & Alder
/// 1998): C with components N(0, 1/2), accepted if Γ(C) ≥ A R (R uniform), A =
/// 1 + b max(|q_i|, |τ_ij|) with b = 30 (their bound; Γ ≤ A holds for all but
/// a negligible tail when max(|q|, |τ|) is small). v = u + C sqrt(2 k_B T/m).
class ChapmanEnskogSampler {
 public:
  /// \param mass particle mass m (mass units)
  /// \param bound_factor b in A = 1 + b max(|q|, |τ|); 30 is Garcia & Alder's.
  ///        0 (A = 1) truncates Γ at 1 and is wrong — for the broken-variant test.
  ChapmanEnskogSampler(const ChapmanEnskogState& state, double mass, double bound_factor = 30.0);

  [[nodiscard]] const ChapmanEnskogState& state() const { return state_; }
  /// \brief Γ(C) for a dimensionless thermal velocity C.
  [[nodiscard]] double gamma(const std::array<double, 3>& C) const;
  /// \brief The acceptance bound A.
  [[nodiscard]] double bound() const { return bound_; }
  /// \brief sqrt(2 k_B T/m): the velocity scale of C (length/time units).
  [[nodiscard]] double scale() const { return scale_; }

  /// \brief One velocity (length/time units). Its random numbers are the
  /// stream (purpose, id, step): attempt a uses normals 3a .. 3a+2 of `stage`
  /// and uniform a of `stage + 1`, so the draw is a pure function of the key.
  /// Throws Error after 10000 rejected attempts (Γ is negative almost everywhere).
  [[nodiscard]] std::array<double, 3> sample(const core::Rng& rng, core::RngPurpose purpose,
                                             std::uint64_t id, std::uint32_t step,
                                             std::uint32_t stage) const;

 private:
  ChapmanEnskogState state_;
  double scale_;
  double bound_;
};

}  // namespace fluctus::particles
