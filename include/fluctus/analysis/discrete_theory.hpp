/// \file discrete_theory.hpp
/// \brief Exact discrete equilibrium theory of the collocated fluctuating
/// LLNS scheme (docs/theory.md §2–3, docs/theory.md §P2.4): per Fourier mode the
/// semi-discrete generator L(k), the noise B(k), the RK3 step map
/// Uⁿ⁺¹ = R Uⁿ + Q_A W_A + Q_B W_B and the stationary covariance C(k) that the
/// solver's measured structure factors must reproduce at finite Δt.
///
/// Derived from the documents only, independently of the solver in
/// fluctus::llns, so that a regression test can compare the two.
#pragma once

#include <Eigen/Dense>

#include <array>
#include <complex>
#include <vector>

#include "fluctus/analysis/linear_stochastic_rk3.hpp"
#include "fluctus/analysis/linearized_gas.hpp"

namespace fluctus::analysis {

/// \brief 5×5 complex matrix; variable order (ρ, j_x, j_y, j_z, E) for
/// conserved and (ρ, v_x, v_y, v_z, T) for primitive quantities.
using Matrix5c = Eigen::Matrix<std::complex<double>, 5, 5>;
/// \brief A wavevector (1/length); components in inactive directions are ignored.
using Wavevector = std::array<double, 3>;

/// \brief The discretisation being analysed.
struct SchemeParams {
  std::array<double, 3> dx{1.0, 1.0, 1.0};        ///< cell size Δx_d (length); unused if inactive
  std::array<bool, 3> active{true, true, true};   ///< active directions (more than one cell)
  double dt = 0.0;                                ///< time step Δt (time); > 0
  RK3Weights weights = RK3Weights::donev();       ///< stage noise weights
  double noise_scale = 1.0;  ///< multiplies every noise amplitude (√1.1 → variance ×1.1), for broken variants
  bool noise_on = true;      ///< false: deterministic scheme (C = 0)
};

/// \brief The discrete Fourier symbols of one mode, per direction (1/length);
/// all zero in inactive directions.
struct ModeSymbols {
  std::array<std::complex<double>, 3> g{};  ///< face difference g_d = 2i sin(k_dΔx_d/2)/Δx_d
  std::array<std::complex<double>, 3> h{};  ///< hyperbolic divergence h_d = g_d[(7/6)c_d − (1/6)cos(3k_dΔx_d/2)]
  std::array<std::complex<double>, 3> node_gradient{};  ///< G̃_d = g_d Π_{active e≠d} c_e
  double laplacian = 0.0;                   ///< Σ_d g_d² = −Σ_d 4 sin²(k_dΔx_d/2)/Δx_d² (1/length²)
};

/// \brief What the equilibrium statistics of a mode are.
enum class ModeKind {
  kStationary,     ///< a unique stationary covariance exists
  kZeroMode,       ///< k ≡ 0: every conserved total is invariant, no equilibrium
  kFrozenDensity,  ///< every active k_dΔx_d ∈ {0, π}: h = 0, so δρ_k never changes
                   ///< (keeps its initial value); v and T still equilibrate
  kNotStationary,  ///< a marginal or unstable mode (η = 0 or κ = 0, or Δt beyond stability)
};

/// \brief Eigenvalues λ of a mode's dynamics (perturbations ∝ e^{λt}).
struct ModeSpectrum {
  std::array<std::complex<double>, 5> rates{};  ///< λ (1/time), sorted by descending Im λ (|Im λ| < 1e-10 max|λ| counts as 0), ties by descending Re λ
  double sound_frequency = 0.0;  ///< Im λ of rates[0], the forward sound mode (rad/time)
  double sound_damping = 0.0;    ///< −Re λ of rates[0] (1/time)
};

/// \brief Exact linear theory of the collocated LLNS scheme of
/// docs/theory.md §2 about rest (ρ0, v = 0, T0), mode by mode.
///
/// Covariances are in structure-factor units: S = ⟨δÛ_k δÛ_k*⟩ with
/// δÛ_k = (ΔV/√V) Σ_j δU_j e^{−ik·x_j}; the continuum values are
/// S_ρρ = ρ0 m, S_vv = k_B T0/ρ0, S_TT = k_B T0²/(ρ0 c_v) (docs/theory.md §P2.5).
/// The noise B(k) has one column per independent unit normal of a mode:
/// for each active d the momentum face noises (d, a = x, y, z), then for
/// each active d the energy face noise, then the node noise (4D + 1 columns).
class CollocatedTheory {
 public:
  /// \brief Validates both structs (throws fluctus::Error: no active
  /// direction, Δx ≤ 0, Δt ≤ 0, bad gas).
  CollocatedTheory(const LinearizedGas& gas, const SchemeParams& params);

  /// \brief The reference state and transport coefficients.
  [[nodiscard]] const LinearizedGas& gas() const noexcept { return gas_; }
  /// \brief The discretisation parameters.
  [[nodiscard]] const SchemeParams& params() const noexcept { return params_; }
  /// \brief Number of active directions D.
  [[nodiscard]] int dimension() const noexcept { return dimension_; }
  /// \brief Number of noise columns of B(k), 4D + 1.
  [[nodiscard]] int noise_count() const noexcept { return 4 * dimension_ + 1; }

  /// \brief The discrete symbols at k.
  [[nodiscard]] ModeSymbols symbols(const Wavevector& k) const;
  /// \brief Classifies the mode (for the time-discrete scheme with params().dt).
  [[nodiscard]] ModeKind mode_kind(const Wavevector& k) const;

  /// \brief L(k): d δÛ/dt = L δÛ + noise for (ρ, j, E) (1/time).
  [[nodiscard]] Matrix5c generator(const Wavevector& k) const;
  /// \brief B(k) (5 × noise_count()), so that B B* is the noise covariance rate.
  [[nodiscard]] Eigen::MatrixXcd noise_matrix(const Wavevector& k) const;
  /// \brief B B*: momentum 2k_BT0[η Σ|g_d|² δ_ab + (η/3 + ζ) G̃_a G̃_b*],
  /// energy 2k_B κ T0² Σ|g_d|², times noise_scale² (structure-factor units per time).
  [[nodiscard]] Matrix5c noise_covariance_rate(const Wavevector& k) const;
  /// \brief The RK3 step map at k (R, Q_A, Q_B, stationary covariances).
  [[nodiscard]] LinearStochasticRK3 step_map(const Wavevector& k) const;
  /// \brief R(k), the RK3 amplification matrix.
  [[nodiscard]] Matrix5c step_matrix(const Wavevector& k) const;

  /// \brief Stationary covariance of (ρ, j, E) of the time-discrete scheme.
  /// kFrozenDensity: the ρρ, ρE, Eρ, EE entries are NaN (not determined by
  /// the dynamics); kZeroMode / kNotStationary: throws fluctus::Error.
  [[nodiscard]] Matrix5c conserved_covariance(const Wavevector& k) const;
  /// \brief Stationary covariance of (ρ, v, T) of the time-discrete scheme;
  /// kFrozenDensity: ρρ is NaN, the ρ cross terms are 0 (they decay).
  [[nodiscard]] Matrix5c primitive_covariance(const Wavevector& k) const;
  /// \brief As conserved_covariance() for Δt → 0 (L C + C L* + B B* = 0).
  [[nodiscard]] Matrix5c semi_discrete_conserved_covariance(const Wavevector& k) const;
  /// \brief As primitive_covariance() for Δt → 0.
  [[nodiscard]] Matrix5c semi_discrete_primitive_covariance(const Wavevector& k) const;

  /// \brief Dynamic structure factor of (ρ, j, E) of the semi-discrete system,
  /// S(k, ω) = ∫ dt e^{iωt} ⟨δÛ_k(t) δÛ_k(0)*⟩ = (−iω − L)⁻¹ B B* (−iω − L)⁻*,
  /// normalised so that ∫ S dω/2π = the static covariance; ω in rad/time.
  [[nodiscard]] Matrix5c semi_discrete_dynamic_structure_factor(const Wavevector& k,
                                                               double omega) const;

  /// \brief Dynamic structure factor of (ρ, j, E) of the time-discrete scheme
  /// sampled every `sample_interval` steps (τ = sample_interval·Δt):
  /// S(k, ω) = τ Σ_n C(nτ) e^{iωnτ} with C(nτ) = Rⁿ C for n ≥ 0, i.e.
  /// τ[X + X* − C], X = (I − R^s e^{iωτ})⁻¹ C; ∫ S dω/2π over (−π/τ, π/τ] = C.
  /// This is what a windowless periodogram of the solver's samples estimates.
  /// One Lyapunov solve serves all `omegas` (rad/time). Throws fluctus::Error
  /// unless mode_kind(k) is kStationary.
  [[nodiscard]] std::vector<Matrix5c> dynamic_structure_factor(const Wavevector& k,
                                                               const std::vector<double>& omegas,
                                                               int sample_interval = 1) const;

  /// \brief Eigenvalues of L(k): the dispersion relation of the semi-discrete scheme.
  [[nodiscard]] ModeSpectrum semi_discrete_spectrum(const Wavevector& k) const;
  /// \brief log(eig R(k))/Δt: the effective rates of the deterministic RK3 scheme
  /// (a mode is multiplied by e^{λΔt} per step).
  [[nodiscard]] ModeSpectrum time_discrete_spectrum(const Wavevector& k) const;

  /// \brief The linear map P from conserved (δρ, δj, δE) to primitive
  /// (δρ, δv, δT): δv = δj/ρ0, δT = (δE − e0 δρ)/(ρ0 c_v).
  [[nodiscard]] Eigen::Matrix<double, 5, 5> primitive_map() const;
  /// \brief P C P*: a conserved covariance in primitive variables.
  [[nodiscard]] Matrix5c to_primitive(const Matrix5c& conserved) const;
  /// \brief Continuum equilibrium covariance of (ρ, j, E): S_ρρ = ρ0m,
  /// S_jj = ρ0k_BT0, S_ρE = e0ρ0m, S_EE = e0²ρ0m + ρ0c_vk_BT0².
  [[nodiscard]] Matrix5c continuum_conserved_covariance() const;
  /// \brief Continuum equilibrium covariance of (ρ, v, T): diag(ρ0m, k_BT0/ρ0 ×3, k_BT0²/(ρ0c_v)).
  [[nodiscard]] Matrix5c continuum_primitive_covariance() const;

 private:
  enum class Limit { kTimeDiscrete, kSemiDiscrete };
  [[nodiscard]] Matrix5c primitive_covariance_impl(const Wavevector& k, Limit limit) const;
  [[nodiscard]] Matrix5c conserved_covariance_impl(const Wavevector& k, Limit limit) const;

  LinearizedGas gas_;
  SchemeParams params_;
  int dimension_ = 0;
};

}  // namespace fluctus::analysis
