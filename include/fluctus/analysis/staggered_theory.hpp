/// \file staggered_theory.hpp
/// \brief Exact discrete equilibrium theory of the staggered fluctuating LLNS
/// scheme (docs/theory.md §4, "Linear theory"; docs/theory.md §P2.3–2.4): per
/// Fourier mode the semi-discrete generator L(k), the noise B(k), the RK3 step
/// map and the stationary covariance C(k) that the staggered solver's measured
/// structure factors must reproduce at finite Δt.
///
/// Derived from the document only, independently of llns::StaggeredRK3, so that
/// a regression test compares two implementations.
#pragma once

#include <Eigen/Dense>

#include <array>
#include <complex>
#include <vector>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/linear_stochastic_rk3.hpp"
#include "fluctus/analysis/linearized_gas.hpp"

namespace fluctus::analysis {

/// \brief Exact linear theory of the staggered LLNS scheme of docs/theory.md
/// §4 about rest (ρ0, v = 0, T0), mode by mode, for periodic boxes.
///
/// Variables (ρ, j_x, j_y, j_z, E) (conserved) and (ρ, v_x, v_y, v_z, T)
/// (primitive), each with the Fourier phase of its own position: ρ, E, T at
/// cell centres x_i, j_d and v_d = j_d/ρ_f on the low d-faces
/// x_i − (Δx_d/2)e_d (cell-centred along an inactive d). Covariances are in
/// structure-factor units, S = ⟨δÛ_k δÛ_k*⟩ with δÛ_k = (ΔV/√V) Σ_j δU_j e^{−ik·x_j}
/// at those positions (what analysis::StructureFactor measures with
/// core::Centering::face(d) for the face variables); continuum values
/// S_ρρ = ρ0 m, S_vv = k_B T0/ρ0, S_TT = k_B T0²/(ρ0 c_v), cross terms 0.
///
/// Every difference (cell → face, face → cell, to and from an edge) has the
/// symbol g_d = 2i sin(k_dΔx_d/2)/Δx_d, so the only mode without a stationary
/// state is k ≡ 0 (ModeKind::kFrozenDensity never occurs). The noise B(k)
/// has one column per independent unit normal of a cell: the D diagonal
/// normals W_a (active a), the edge normals W_ab of the edges (x,y), (x,z),
/// (y,z) that contain an active direction, then the D heat normals
/// (D + edge_count() + D columns; 9 in 3D).
class StaggeredTheory {
 public:
  /// \brief Validates both structs (throws fluctus::Error: no active
  /// direction, Δx ≤ 0, Δt ≤ 0, noise_scale < 0, bad gas).
  StaggeredTheory(const LinearizedGas& gas, const SchemeParams& params);

  /// \brief The reference state and transport coefficients.
  [[nodiscard]] const LinearizedGas& gas() const noexcept { return gas_; }
  /// \brief The discretisation parameters.
  [[nodiscard]] const SchemeParams& params() const noexcept { return params_; }
  /// \brief Number of active directions D.
  [[nodiscard]] int dimension() const noexcept { return dimension_; }
  /// \brief Number of edge orientations (a, b) with an active direction: 2 in 1D, 3 in 2D and 3D.
  [[nodiscard]] int edge_count() const noexcept { return dimension_ == 1 ? 2 : 3; }
  /// \brief Number of noise columns of B(k), 2D + edge_count().
  [[nodiscard]] int noise_count() const noexcept { return 2 * dimension_ + edge_count(); }

  /// \brief g_d = 2i sin(k_dΔx_d/2)/Δx_d per direction (1/length), 0 if d is inactive.
  [[nodiscard]] std::array<std::complex<double>, 3> symbols(const Wavevector& k) const;
  /// \brief kZeroMode if every g_d vanishes, else kStationary or kNotStationary
  /// (for the time-discrete scheme with params().dt).
  [[nodiscard]] ModeKind mode_kind(const Wavevector& k) const;

  /// \brief The skew (Euler) part of L: dρ/dt = −Σ g_d δj_d,
  /// dj_a/dt = −g_a(γ−1)δE, dE/dt = −h0 Σ g_d δj_d (1/time).
  [[nodiscard]] Matrix5c hyperbolic_generator(const Wavevector& k) const;
  /// \brief The dissipative part of L: η Σ_b g_b² δv_a + (η/3 + ζ) g_a Σ_b g_b δv_b
  /// on j_a, κ Σ_d g_d² δT on E (1/time).
  [[nodiscard]] Matrix5c dissipative_generator(const Wavevector& k) const;
  /// \brief L(k) = hyperbolic + dissipative: d δÛ/dt = L δÛ + noise for (ρ, j, E).
  [[nodiscard]] Matrix5c generator(const Wavevector& k) const;
  /// \brief B(k) (5 × noise_count()), columns as in the class description,
  /// times noise_scale (0 if !noise_on); B B* is the noise covariance rate.
  [[nodiscard]] Eigen::MatrixXcd noise_matrix(const Wavevector& k) const;
  /// \brief B B* (structure-factor units per time).
  [[nodiscard]] Matrix5c noise_covariance_rate(const Wavevector& k) const;
  /// \brief The RK3 step map at k (R, Q_A, Q_B, stationary covariances).
  [[nodiscard]] LinearStochasticRK3 step_map(const Wavevector& k) const;
  /// \brief R(k), the RK3 amplification matrix.
  [[nodiscard]] Matrix5c step_matrix(const Wavevector& k) const;

  /// \brief Stationary covariance of (ρ, j, E) of the time-discrete scheme.
  /// Throws fluctus::Error unless mode_kind(k) is kStationary.
  [[nodiscard]] Matrix5c conserved_covariance(const Wavevector& k) const;
  /// \brief Stationary covariance of (ρ, v, T) of the time-discrete scheme.
  [[nodiscard]] Matrix5c primitive_covariance(const Wavevector& k) const;
  /// \brief As conserved_covariance() for Δt → 0 (L C + C L* + B B* = 0).
  [[nodiscard]] Matrix5c semi_discrete_conserved_covariance(const Wavevector& k) const;
  /// \brief As primitive_covariance() for Δt → 0.
  [[nodiscard]] Matrix5c semi_discrete_primitive_covariance(const Wavevector& k) const;

  /// \brief Semi-discrete S(k, ω) of (ρ, j, E), as CollocatedTheory's (ω in rad/time).
  [[nodiscard]] Matrix5c semi_discrete_dynamic_structure_factor(const Wavevector& k, double omega) const;
  /// \brief Time-discrete S(k, ω) of (ρ, j, E) sampled every `sample_interval`
  /// steps, as CollocatedTheory's. Throws unless mode_kind(k) is kStationary.
  [[nodiscard]] std::vector<Matrix5c> dynamic_structure_factor(const Wavevector& k,
                                                               const std::vector<double>& omegas,
                                                               int sample_interval = 1) const;

  /// \brief Eigenvalues of L(k).
  [[nodiscard]] ModeSpectrum semi_discrete_spectrum(const Wavevector& k) const;
  /// \brief log(eig R(k))/Δt.
  [[nodiscard]] ModeSpectrum time_discrete_spectrum(const Wavevector& k) const;

  /// \brief The map from (δρ, δj, δE) to (δρ, δv, δT) (same as the collocated one).
  [[nodiscard]] Eigen::Matrix<double, 5, 5> primitive_map() const;
  /// \brief P C P*.
  [[nodiscard]] Matrix5c to_primitive(const Matrix5c& conserved) const;
  /// \brief Continuum covariance of (ρ, j, E) (see CollocatedTheory).
  [[nodiscard]] Matrix5c continuum_conserved_covariance() const;
  /// \brief Continuum covariance of (ρ, v, T): diag(ρ0m, k_BT0/ρ0 ×3, k_BT0²/(ρ0c_v)).
  [[nodiscard]] Matrix5c continuum_primitive_covariance() const;

 private:
  LinearizedGas gas_;
  SchemeParams params_;
  int dimension_ = 0;
};

}  // namespace fluctus::analysis
