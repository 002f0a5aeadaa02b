/// \file linear_stochastic_rk3.hpp
/// \brief Exact step map and stationary covariance of the three-stage
/// stochastic RK3 (docs/theory.md §P2.1) applied to a linear system with additive
/// noise, one Fourier mode at a time (docs/theory.md §P2.4).
#pragma once

#include <Eigen/Dense>

#include <array>
#include <complex>

namespace fluctus::analysis {

/// \brief Stage noise weights of the RK3: stage k uses W_k = W_A + w_k W_B
/// (docs/theory.md §2, docs/theory.md §P2.1).
struct RK3Weights {
  double w1 = 0.0;  ///< weight of W_B in stage 1 (dimensionless)
  double w2 = 0.0;  ///< weight of W_B in stage 2
  double w3 = 0.0;  ///< weight of W_B in stage 3

  /// \brief The weakly second-order weights of Donev et al. (2010):
  /// ((2√2 + √3)/5, (−4√2 + 3√3)/5, (√2 − 2√3)/10), the fluctus default.
  [[nodiscard]] static RK3Weights donev() noexcept;
  /// \brief RK3 with a single noise per step, W_k = W_A in every stage, so
  /// Q_B = 0 (docs/theory.md §P2.4 "RK3 with a single noise").
  [[nodiscard]] static RK3Weights single_noise() noexcept { return {0.0, 0.0, 0.0}; }
  /// \brief (−√3, √3, 0), the t = 0 member of the family (4t ± √3, −8t ∓ √3, t)
  /// used by Balboa et al. (2012).
  [[nodiscard]] static RK3Weights balboa() noexcept;
};

/// \brief One Fourier mode of a linear stochastic system dU = L U dt + B dW
/// (U ∈ ℂⁿ, W ∈ ℝᵐ independent unit Wiener processes) advanced by the
/// Shu–Osher RK3 of docs/theory.md §P2.1 with stage right-hand side
/// R(U, W_k) = L U + B W_k/√Δt and W_k = W_A + w_k W_B.
///
/// One step is exactly Uⁿ⁺¹ = R Uⁿ + Q_A W_A + Q_B W_B; the class builds R,
/// Q_A, Q_B by applying the three stages to the coefficient matrices (not
/// from hand-expanded polynomials), keeping R − I separately so that nothing
/// cancels as Δt → 0. Covariances are in the units of B Bᵀ·time (for the
/// LLNS theory: structure-factor units).
class LinearStochasticRK3 {
 public:
  /// \brief `generator` L (n×n, 1/time), `noise` B (n×m, amplitude per
  /// √time), time step `dt` (time), stage weights. Throws fluctus::Error on
  /// mismatched sizes or dt ≤ 0.
  LinearStochasticRK3(Eigen::MatrixXcd generator, Eigen::MatrixXcd noise, double dt,
                      const RK3Weights& weights);

  /// \brief Number of variables n.
  [[nodiscard]] int size() const noexcept { return static_cast<int>(L_.rows()); }
  /// \brief Number of independent unit noises m per set (W_A or W_B).
  [[nodiscard]] int noise_count() const noexcept { return static_cast<int>(B_.cols()); }
  /// \brief Time step Δt.
  [[nodiscard]] double dt() const noexcept { return dt_; }
  /// \brief L (1/time).
  [[nodiscard]] const Eigen::MatrixXcd& generator() const noexcept { return L_; }
  /// \brief B (n×m).
  [[nodiscard]] const Eigen::MatrixXcd& noise() const noexcept { return B_; }
  /// \brief Noise covariance per unit time B B*.
  [[nodiscard]] Eigen::MatrixXcd noise_covariance_rate() const { return B_ * B_.adjoint(); }

  /// \brief The amplification matrix R = I + ΔtL + (ΔtL)²/2 + (ΔtL)³/6.
  [[nodiscard]] const Eigen::MatrixXcd& step_matrix() const noexcept { return R_; }
  /// \brief R − I, computed without cancellation.
  [[nodiscard]] const Eigen::MatrixXcd& step_increment() const noexcept { return E_; }
  /// \brief The n×m map of stage k's noise W_k (k = 0, 1, 2) onto Uⁿ⁺¹.
  [[nodiscard]] const Eigen::MatrixXcd& stage_noise_map(int k) const { return Qk_.at(k); }
  /// \brief Q_A = Σ_k Q_k (the map of W_A).
  [[nodiscard]] const Eigen::MatrixXcd& noise_map_a() const noexcept { return QA_; }
  /// \brief Q_B = Σ_k w_k Q_k (the map of W_B); zero for single_noise().
  [[nodiscard]] const Eigen::MatrixXcd& noise_map_b() const noexcept { return QB_; }
  /// \brief Q_A Q_A* + Q_B Q_B*, the covariance the noise adds per step.
  [[nodiscard]] Eigen::MatrixXcd step_noise_covariance() const;

  /// \brief True if every eigenvalue of R lies strictly inside the unit
  /// circle (relative margin 1e-10 of the largest |eigenvalue of R − I|).
  [[nodiscard]] bool is_stationary() const;
  /// \brief The stationary covariance C = R C R* + Q_A Q_A* + Q_B Q_B* of the
  /// time-discrete scheme. Throws fluctus::Error if !is_stationary().
  [[nodiscard]] Eigen::MatrixXcd stationary_covariance() const;

  /// \brief True if every eigenvalue of L has a negative real part (relative
  /// margin 1e-10 of the largest |eigenvalue|).
  [[nodiscard]] bool is_semi_discrete_stationary() const;
  /// \brief The Δt → 0 limit: L C + C L* + B B* = 0. Throws fluctus::Error if
  /// !is_semi_discrete_stationary().
  [[nodiscard]] Eigen::MatrixXcd semi_discrete_covariance() const;

 private:
  Eigen::MatrixXcd L_, B_;
  double dt_;
  Eigen::MatrixXcd R_, E_, QA_, QB_;
  std::array<Eigen::MatrixXcd, 3> Qk_;
};

/// \brief Solves C = (I + E) C (I + E)* + S for C (the discrete Lyapunov
/// equation written with the increment E = R − I, which keeps it accurate
/// when R → I). Kronecker n²×n² LU; throws fluctus::Error if singular.
[[nodiscard]] Eigen::MatrixXcd solve_discrete_lyapunov_increment(const Eigen::MatrixXcd& E,
                                                                 const Eigen::MatrixXcd& S);

/// \brief Solves L C + C L* + S = 0 for C (continuous Lyapunov equation).
/// Kronecker n²×n² LU; throws fluctus::Error if singular.
[[nodiscard]] Eigen::MatrixXcd solve_continuous_lyapunov(const Eigen::MatrixXcd& L,
                                                         const Eigen::MatrixXcd& S);

}  // namespace fluctus::analysis
