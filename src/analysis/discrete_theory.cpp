/// \file discrete_theory.cpp
/// \brief The linearised collocated LLNS scheme per Fourier mode
/// (docs/theory.md §2–3) and its exact equilibrium covariances.
#include "fluctus/analysis/discrete_theory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

namespace {

using cplx = std::complex<double>;
constexpr cplx kI{0.0, 1.0};
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// sin/cos of exact multiples of π/2 come out as ~1e-16; snap them so that
// the Nyquist mode has h = 0 exactly, as the solver's stencils give it.
constexpr double kSnap = 1e-14;

double snapped(double x) { return std::abs(x) < kSnap ? 0.0 : x; }

bool all_zero(const std::array<cplx, 3>& v) {
  return std::all_of(v.begin(), v.end(), [](cplx z) { return z == cplx{0.0, 0.0}; });
}

ModeSpectrum make_spectrum(const std::array<cplx, 5>& rates) {
  // Sort by descending Im λ, treating round-off-sized imaginary parts as 0 so
  // that the non-propagating modes come out in a stable order (descending Re λ).
  double scale = 0.0;
  for (const cplx& r : rates) scale = std::max(scale, std::abs(r));
  std::array<std::pair<double, cplx>, 5> keyed;
  for (int i = 0; i < 5; ++i)
    keyed[i] = {std::abs(rates[i].imag()) <= 1e-10 * scale ? 0.0 : rates[i].imag(), rates[i]};
  std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first > b.first;
    return a.second.real() > b.second.real();
  });
  ModeSpectrum s;
  for (int i = 0; i < 5; ++i) s.rates[i] = keyed[i].second;
  s.sound_frequency = s.rates[0].imag();
  s.sound_damping = -s.rates[0].real();
  return s;
}

}  // namespace

CollocatedTheory::CollocatedTheory(const LinearizedGas& gas, const SchemeParams& params)
    : gas_(gas), params_(params) {
  gas_.validate();
  for (int d = 0; d < 3; ++d) {
    if (!params_.active[d]) continue;
    ++dimension_;
    if (!(params_.dx[d] > 0.0)) throw Error("CollocatedTheory: dx must be positive in active directions");
  }
  if (dimension_ == 0) throw Error("CollocatedTheory: no active direction");
  if (!(params_.dt > 0.0)) throw Error("CollocatedTheory: dt must be positive");
  if (!(params_.noise_scale >= 0.0)) throw Error("CollocatedTheory: noise_scale must be non-negative");
}

ModeSymbols CollocatedTheory::symbols(const Wavevector& k) const {
  ModeSymbols sym;
  std::array<double, 3> c{1.0, 1.0, 1.0};  // inactive directions contribute no factor c
  for (int d = 0; d < 3; ++d) {
    if (!params_.active[d]) continue;
    const double half = 0.5 * k[d] * params_.dx[d];
    const double s = snapped(std::sin(half));
    c[d] = snapped(std::cos(half));
    sym.g[d] = 2.0 * kI * s / params_.dx[d];
    // (7/6)c − (1/6)cos(3θ/2) with cos 3x = 4c³ − 3c: c(5/3 − (2/3)c²), exactly 0 at c = 0.
    sym.h[d] = sym.g[d] * c[d] * (5.0 / 3.0 - (2.0 / 3.0) * c[d] * c[d]);
    sym.laplacian += (sym.g[d] * sym.g[d]).real();
  }
  for (int b = 0; b < 3; ++b) {
    if (!params_.active[b]) continue;
    cplx G = sym.g[b];
    for (int e = 0; e < 3; ++e)
      if (e != b) G *= c[e];
    sym.node_gradient[b] = G;
  }
  return sym;
}

Matrix5c CollocatedTheory::generator(const Wavevector& k) const {
  const ModeSymbols sym = symbols(k);
  const LinearizedGas& g = gas_;
  const double rcv = g.rho0 * g.cv();
  Matrix5c L = Matrix5c::Zero();
  for (int a = 0; a < 3; ++a) {
    L(0, 1 + a) = -sym.h[a];                        // dρ/dt = −h·δj
    L(1 + a, 4) = -sym.h[a] * (g.gamma() - 1.0);    // −h_a δP, δP = (γ−1)δE
    L(4, 1 + a) = -g.h0() * sym.h[a];               // −h0 h·δj
    // Viscous operator on δv = δj/ρ0: η Σ g_d² δv_a + (η/3 + ζ) G̃_a (G̃·δv).
    for (int b = 0; b < 3; ++b) {
      cplx visc = (g.eta / 3.0 + g.zeta) * sym.node_gradient[a] * sym.node_gradient[b];
      if (a == b) visc += g.eta * sym.laplacian;
      L(1 + a, 1 + b) = visc / g.rho0;
    }
  }
  // Heat: κ Σ g_d² δT with δT = (δE − e0 δρ)/(ρ0 c_v).
  L(4, 4) = g.kappa * sym.laplacian / rcv;
  L(4, 0) = -g.kappa * sym.laplacian * g.e0() / rcv;
  return L;
}

Eigen::MatrixXcd CollocatedTheory::noise_matrix(const Wavevector& k) const {
  const ModeSymbols sym = symbols(k);
  const LinearizedGas& g = gas_;
  const double scale = params_.noise_on ? params_.noise_scale : 0.0;
  // Amplitudes in structure-factor units: the face normals are scaled by
  // √(2k_B η T/(ΔV Δt)) etc.; ΔV goes into the units, 1/√Δt into the stage RHS.
  const double a_mom = scale * std::sqrt(2.0 * g.k_B * g.T0 * g.eta);
  const double a_heat = scale * std::sqrt(2.0 * g.k_B * g.kappa * g.T0 * g.T0);
  const double a_node = scale * std::sqrt(2.0 * g.k_B * g.T0 * (g.eta / 3.0 + g.zeta));
  Eigen::MatrixXcd B = Eigen::MatrixXcd::Zero(5, noise_count());
  int col = 0;
  for (int d = 0; d < 3; ++d) {
    if (!params_.active[d]) continue;
    for (int a = 0; a < 3; ++a) B(1 + a, col++) = a_mom * sym.g[d];  // compact stress Σ_da on d-faces
  }
  for (int d = 0; d < 3; ++d) {
    if (!params_.active[d]) continue;
    B(4, col++) = a_heat * sym.g[d];  // heat-flux noise Ξ_d on d-faces
  }
  // Node noise Φ: flux of j_a through a-faces averaged over the face's nodes,
  // so its divergence has the node-gradient symbol G̃_a.
  for (int a = 0; a < 3; ++a) B(1 + a, col) = a_node * sym.node_gradient[a];
  return B;
}

Matrix5c CollocatedTheory::noise_covariance_rate(const Wavevector& k) const {
  const Eigen::MatrixXcd B = noise_matrix(k);
  return B * B.adjoint();
}

LinearStochasticRK3 CollocatedTheory::step_map(const Wavevector& k) const {
  return LinearStochasticRK3(generator(k), noise_matrix(k), params_.dt, params_.weights);
}

Matrix5c CollocatedTheory::step_matrix(const Wavevector& k) const { return step_map(k).step_matrix(); }

Eigen::Matrix<double, 5, 5> CollocatedTheory::primitive_map() const {
  Eigen::Matrix<double, 5, 5> P = Eigen::Matrix<double, 5, 5>::Zero();
  const double rcv = gas_.rho0 * gas_.cv();
  P(0, 0) = 1.0;
  for (int a = 1; a <= 3; ++a) P(a, a) = 1.0 / gas_.rho0;
  P(4, 0) = -gas_.e0() / rcv;
  P(4, 4) = 1.0 / rcv;
  return P;
}

Matrix5c CollocatedTheory::to_primitive(const Matrix5c& conserved) const {
  const Matrix5c P = primitive_map().cast<cplx>();
  return P * conserved * P.adjoint();
}

Matrix5c CollocatedTheory::continuum_conserved_covariance() const {
  const LinearizedGas& g = gas_;
  Matrix5c C = Matrix5c::Zero();
  C(0, 0) = g.rho0 * g.mass;
  for (int a = 1; a <= 3; ++a) C(a, a) = g.rho0 * g.k_B * g.T0;
  C(0, 4) = C(4, 0) = g.e0() * g.rho0 * g.mass;  // δE = e0 δρ + ρ0 c_v δT
  C(4, 4) = g.e0() * g.e0() * g.rho0 * g.mass + g.rho0 * g.cv() * g.k_B * g.T0 * g.T0;
  return C;
}

Matrix5c CollocatedTheory::continuum_primitive_covariance() const {
  const LinearizedGas& g = gas_;
  Matrix5c C = Matrix5c::Zero();
  C(0, 0) = g.rho0 * g.mass;
  for (int a = 1; a <= 3; ++a) C(a, a) = g.k_B * g.T0 / g.rho0;
  C(4, 4) = g.k_B * g.T0 * g.T0 / (g.rho0 * g.cv());
  return C;
}

ModeKind CollocatedTheory::mode_kind(const Wavevector& k) const {
  const ModeSymbols sym = symbols(k);
  if (all_zero(sym.g)) return ModeKind::kZeroMode;
  if (all_zero(sym.h)) {
    // δρ decouples; the (v, T) block must be stationary on its own.
    const Matrix5c P = primitive_map().cast<cplx>();
    const Matrix5c Lp = P * generator(k) * P.inverse();
    const Eigen::MatrixXcd Bp = (P * noise_matrix(k)).bottomRows(4);
    const LinearStochasticRK3 sub(Lp.bottomRightCorner(4, 4), Bp, params_.dt, params_.weights);
    return sub.is_stationary() ? ModeKind::kFrozenDensity : ModeKind::kNotStationary;
  }
  return step_map(k).is_stationary() ? ModeKind::kStationary : ModeKind::kNotStationary;
}

Matrix5c CollocatedTheory::primitive_covariance_impl(const Wavevector& k, Limit limit) const {
  const ModeSymbols sym = symbols(k);
  if (all_zero(sym.g))
    throw Error("CollocatedTheory: k = 0 has no equilibrium covariance (conserved totals)");
  const auto solve = [&](const LinearStochasticRK3& map) -> Eigen::MatrixXcd {
    return limit == Limit::kTimeDiscrete ? map.stationary_covariance() : map.semi_discrete_covariance();
  };
  if (!all_zero(sym.h)) return to_primitive(solve(step_map(k)));
  // Frozen density (every active k_dΔx_d ∈ {0, π}): in primitive variables
  // the ρ row and column of L vanish, so solve the (v, T) block alone.
  const Matrix5c P = primitive_map().cast<cplx>();
  const Matrix5c Lp = P * generator(k) * P.inverse();
  const Eigen::MatrixXcd Bp = (P * noise_matrix(k)).bottomRows(4);
  const LinearStochasticRK3 sub(Lp.bottomRightCorner(4, 4), Bp, params_.dt, params_.weights);
  Matrix5c C = Matrix5c::Zero();
  C.bottomRightCorner(4, 4) = solve(sub);
  C(0, 0) = kNaN;
  return C;
}

Matrix5c CollocatedTheory::conserved_covariance_impl(const Wavevector& k, Limit limit) const {
  const ModeSymbols sym = symbols(k);
  if (!all_zero(sym.g) && !all_zero(sym.h)) {
    const LinearStochasticRK3 map = step_map(k);
    return limit == Limit::kTimeDiscrete ? map.stationary_covariance() : map.semi_discrete_covariance();
  }
  Matrix5c Cp = primitive_covariance_impl(k, limit);  // throws for k = 0
  Cp(0, 0) = 0.0;
  const Matrix5c Pinv = primitive_map().inverse().cast<cplx>();
  Matrix5c C = Pinv * Cp * Pinv.adjoint();
  // δE = e0 δρ + ρ0 c_v δT involves the undetermined δρ.
  C(0, 0) = C(0, 4) = C(4, 0) = C(4, 4) = kNaN;
  return C;
}

Matrix5c CollocatedTheory::conserved_covariance(const Wavevector& k) const {
  return conserved_covariance_impl(k, Limit::kTimeDiscrete);
}
Matrix5c CollocatedTheory::primitive_covariance(const Wavevector& k) const {
  return primitive_covariance_impl(k, Limit::kTimeDiscrete);
}
Matrix5c CollocatedTheory::semi_discrete_conserved_covariance(const Wavevector& k) const {
  return conserved_covariance_impl(k, Limit::kSemiDiscrete);
}
Matrix5c CollocatedTheory::semi_discrete_primitive_covariance(const Wavevector& k) const {
  return primitive_covariance_impl(k, Limit::kSemiDiscrete);
}

Matrix5c CollocatedTheory::semi_discrete_dynamic_structure_factor(const Wavevector& k,
                                                                 double omega) const {
  const Matrix5c A = -kI * omega * Matrix5c::Identity() - generator(k);
  const Eigen::PartialPivLU<Matrix5c> lu(A);
  const Matrix5c X = lu.solve(noise_covariance_rate(k));  // A⁻¹ BB*
  // BB* is Hermitian, so X* = BB* A⁻* and A⁻¹ X* = A⁻¹ BB* A⁻*.
  const Matrix5c S = lu.solve(Matrix5c(X.adjoint()));
  return 0.5 * (S + S.adjoint());
}

std::vector<Matrix5c> CollocatedTheory::dynamic_structure_factor(const Wavevector& k,
                                                                const std::vector<double>& omegas,
                                                                int sample_interval) const {
  if (sample_interval < 1) throw Error("CollocatedTheory: sample_interval must be at least 1");
  const ModeSymbols sym = symbols(k);
  if (all_zero(sym.g) || all_zero(sym.h))
    throw Error("CollocatedTheory: dynamic_structure_factor needs a stationary mode (k = 0 or frozen density)");
  const LinearStochasticRK3 map = step_map(k);
  const Matrix5c C = map.stationary_covariance();  // throws if not stationary
  // R^s − I without cancellation: (I + A)(I + E) − I = A + E + A E.
  const Matrix5c E = map.step_increment();
  Matrix5c Es = E;
  for (int i = 1; i < sample_interval; ++i) Es = Es + E + Es * E;
  const double tau = sample_interval * params_.dt;
  std::vector<Matrix5c> out;
  out.reserve(omegas.size());
  for (const double omega : omegas) {
    const double phi = omega * tau;
    // I − (I + E_s) e^{iφ} = (1 − e^{iφ}) I − E_s e^{iφ}, with 1 − e^{iφ} = −2i sin(φ/2) e^{iφ/2}.
    const cplx one_minus = -2.0 * kI * std::sin(0.5 * phi) * std::polar(1.0, 0.5 * phi);
    const Matrix5c A = one_minus * Matrix5c::Identity() - std::polar(1.0, phi) * Es;
    const Matrix5c X = Eigen::PartialPivLU<Matrix5c>(A).solve(C);
    const Matrix5c S = tau * (X + X.adjoint() - C);
    out.push_back(0.5 * (S + S.adjoint()));
  }
  return out;
}

ModeSpectrum CollocatedTheory::semi_discrete_spectrum(const Wavevector& k) const {
  const Eigen::ComplexEigenSolver<Matrix5c> es(generator(k), false);
  if (es.info() != Eigen::Success) throw Error("CollocatedTheory: eigenvalue solver failed");
  std::array<cplx, 5> rates;
  for (int i = 0; i < 5; ++i) rates[i] = es.eigenvalues()(i);
  return make_spectrum(rates);
}

ModeSpectrum CollocatedTheory::time_discrete_spectrum(const Wavevector& k) const {
  // Eigenvalues μ of R − I give λ_R = 1 + μ; log(1 + μ) from μ stays accurate for small Δt.
  const LinearStochasticRK3 map = step_map(k);
  const Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(map.step_increment(), false);
  if (es.info() != Eigen::Success) throw Error("CollocatedTheory: eigenvalue solver failed");
  std::array<cplx, 5> rates;
  for (int i = 0; i < 5; ++i) {
    const cplx mu = es.eigenvalues()(i);
    const double re = 0.5 * std::log1p(2.0 * mu.real() + std::norm(mu));
    const double im = std::atan2(mu.imag(), 1.0 + mu.real());
    rates[i] = cplx{re, im} / params_.dt;
  }
  return make_spectrum(rates);
}

}  // namespace fluctus::analysis
