/// \file linear_stochastic_rk3.cpp
/// \brief Step map of the stochastic RK3 on a linear system and the
/// Lyapunov solvers for its stationary covariance.
#include "fluctus/analysis/linear_stochastic_rk3.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

RK3Weights RK3Weights::donev() noexcept {
  const double r2 = std::sqrt(2.0), r3 = std::sqrt(3.0);
  return {(2.0 * r2 + r3) / 5.0, (-4.0 * r2 + 3.0 * r3) / 5.0, (r2 - 2.0 * r3) / 10.0};
}

RK3Weights RK3Weights::balboa() noexcept {
  const double r3 = std::sqrt(3.0);
  return {-r3, r3, 0.0};
}

namespace {

using Eigen::MatrixXcd;

// A stage value as an affine map of the step's inputs: U = (I + inc) Uⁿ + Σ_k w[k] W_k.
// The deviation `inc` from the identity is what is stored, so R − I never
// comes from a subtraction of nearly equal numbers.
struct StageMap {
  MatrixXcd inc;
  std::array<MatrixXcd, 3> w;
};

// U + Δt R(U, W_k) with Δt R(U, W) = z U + b W, z = ΔtL, b = √Δt B.
StageMap euler_stage(const StageMap& u, const MatrixXcd& z, const MatrixXcd& b, int k) {
  StageMap out;
  out.inc = u.inc + z + z * u.inc;
  for (int j = 0; j < 3; ++j) out.w[j] = u.w[j] + z * u.w[j];
  out.w[k] += b;
  return out;
}

// a Uⁿ + (1 − a) U: the Shu–Osher convex combination (coefficients sum to 1,
// so the identity part stays exactly I).
StageMap combine_with_start(double a, const StageMap& u) {
  StageMap out;
  out.inc = (1.0 - a) * u.inc;
  for (int j = 0; j < 3; ++j) out.w[j] = (1.0 - a) * u.w[j];
  return out;
}

// Largest modulus of the eigenvalues of a square matrix, and the eigenvalues.
Eigen::VectorXcd eigenvalues_of(const MatrixXcd& A) {
  Eigen::ComplexEigenSolver<MatrixXcd> es(A, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) throw Error("LinearStochasticRK3: eigenvalue solver failed");
  return es.eigenvalues();
}

constexpr double kStationaryMargin = 1e-10;

// Kronecker product A ⊗ B (Eigen's is in unsupported/).
MatrixXcd kron(const MatrixXcd& A, const MatrixXcd& B) {
  MatrixXcd K(A.rows() * B.rows(), A.cols() * B.cols());
  for (Eigen::Index i = 0; i < A.rows(); ++i)
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      K.block(i * B.rows(), j * B.cols(), B.rows(), B.cols()) = A(i, j) * B;
  return K;
}

// Solves M vec(C) = −vec(S) and returns the Hermitian part of C (the exact
// solution is Hermitian; this removes the round-off asymmetry).
MatrixXcd solve_vectorised(const MatrixXcd& M, const MatrixXcd& S, const char* what) {
  const Eigen::Index n = S.rows();
  const Eigen::PartialPivLU<MatrixXcd> lu(M);
  if (!(lu.rcond() > 1e-14))
    throw Error(std::string(what) + ": the Lyapunov equation is singular (a marginal mode?)");
  const Eigen::VectorXcd rhs = -Eigen::Map<const Eigen::VectorXcd>(S.data(), n * n);
  const Eigen::VectorXcd x = lu.solve(rhs);
  const MatrixXcd C = Eigen::Map<const MatrixXcd>(x.data(), n, n);
  return 0.5 * (C + C.adjoint());
}

}  // namespace

LinearStochasticRK3::LinearStochasticRK3(Eigen::MatrixXcd generator, Eigen::MatrixXcd noise,
                                         double dt, const RK3Weights& weights)
    : L_(std::move(generator)), B_(std::move(noise)), dt_(dt) {
  if (L_.rows() != L_.cols() || L_.rows() == 0)
    throw Error("LinearStochasticRK3: the generator must be a non-empty square matrix");
  if (B_.rows() != L_.rows())
    throw Error("LinearStochasticRK3: the noise matrix needs one row per variable");
  if (!(dt_ > 0.0)) throw Error("LinearStochasticRK3: dt must be positive");
  const Eigen::Index n = L_.rows(), m = B_.cols();
  const MatrixXcd z = dt_ * L_;
  const MatrixXcd b = std::sqrt(dt_) * B_;  // Δt · B W/√Δt

  StageMap u0{MatrixXcd::Zero(n, n), {MatrixXcd::Zero(n, m), MatrixXcd::Zero(n, m), MatrixXcd::Zero(n, m)}};
  // docs/theory.md §P2.1: U¹ = Uⁿ + ΔtR(Uⁿ,W₁); U² = ¾Uⁿ + ¼[U¹ + ΔtR(U¹,W₂)];
  // Uⁿ⁺¹ = ⅓Uⁿ + ⅔[U² + ΔtR(U²,W₃)].
  const StageMap u1 = euler_stage(u0, z, b, 0);
  const StageMap u2 = combine_with_start(0.75, euler_stage(u1, z, b, 1));
  const StageMap u3 = combine_with_start(1.0 / 3.0, euler_stage(u2, z, b, 2));

  E_ = u3.inc;
  R_ = MatrixXcd::Identity(n, n) + E_;
  Qk_ = u3.w;
  QA_ = Qk_[0] + Qk_[1] + Qk_[2];
  QB_ = weights.w1 * Qk_[0] + weights.w2 * Qk_[1] + weights.w3 * Qk_[2];
}

Eigen::MatrixXcd LinearStochasticRK3::step_noise_covariance() const {
  return QA_ * QA_.adjoint() + QB_ * QB_.adjoint();
}

bool LinearStochasticRK3::is_stationary() const {
  // λ_R = 1 + μ with μ an eigenvalue of E; 1 − |λ_R|² = −(2 Re μ + |μ|²),
  // evaluated from μ so that it stays accurate for small Δt.
  const Eigen::VectorXcd mu = eigenvalues_of(E_);
  double scale = 0.0;
  for (Eigen::Index i = 0; i < mu.size(); ++i) scale = std::max(scale, std::abs(mu(i)));
  if (scale == 0.0) return false;
  for (Eigen::Index i = 0; i < mu.size(); ++i) {
    const double decay = -(2.0 * mu(i).real() + std::norm(mu(i)));
    if (!(decay > kStationaryMargin * scale)) return false;
  }
  return true;
}

Eigen::MatrixXcd LinearStochasticRK3::stationary_covariance() const {
  if (!is_stationary())
    throw Error("LinearStochasticRK3: the step map has an eigenvalue on or outside the unit circle");
  return solve_discrete_lyapunov_increment(E_, step_noise_covariance());
}

bool LinearStochasticRK3::is_semi_discrete_stationary() const {
  const Eigen::VectorXcd lam = eigenvalues_of(L_);
  double scale = 0.0;
  for (Eigen::Index i = 0; i < lam.size(); ++i) scale = std::max(scale, std::abs(lam(i)));
  if (scale == 0.0) return false;
  for (Eigen::Index i = 0; i < lam.size(); ++i)
    if (!(-lam(i).real() > kStationaryMargin * scale)) return false;
  return true;
}

Eigen::MatrixXcd LinearStochasticRK3::semi_discrete_covariance() const {
  if (!is_semi_discrete_stationary())
    throw Error("LinearStochasticRK3: the generator has an eigenvalue with non-negative real part");
  return solve_continuous_lyapunov(L_, noise_covariance_rate());
}

Eigen::MatrixXcd solve_discrete_lyapunov_increment(const Eigen::MatrixXcd& E,
                                                   const Eigen::MatrixXcd& S) {
  if (E.rows() != E.cols() || S.rows() != E.rows() || S.cols() != E.cols())
    throw Error("solve_discrete_lyapunov_increment: E and S must be square of one size");
  // C − (I+E)C(I+E)* = S  ⇔  E C + C E* + E C E* + S = 0; column-major
  // vec(A X B) = (Bᵀ ⊗ A) vec X.
  const Eigen::Index n = E.rows();
  const MatrixXcd I = MatrixXcd::Identity(n, n);
  const MatrixXcd Ec = E.conjugate();
  const MatrixXcd M = kron(I, E) + kron(Ec, I) + kron(Ec, E);
  return solve_vectorised(M, S, "solve_discrete_lyapunov_increment");
}

Eigen::MatrixXcd solve_continuous_lyapunov(const Eigen::MatrixXcd& L, const Eigen::MatrixXcd& S) {
  if (L.rows() != L.cols() || S.rows() != L.rows() || S.cols() != L.cols())
    throw Error("solve_continuous_lyapunov: L and S must be square of one size");
  const Eigen::Index n = L.rows();
  const MatrixXcd I = MatrixXcd::Identity(n, n);
  const MatrixXcd M = kron(I, L) + kron(L.conjugate(), I);
  return solve_vectorised(M, S, "solve_continuous_lyapunov");
}

}  // namespace fluctus::analysis
