// Exact discrete equilibrium theory (analysis module): the generic linear
// stochastic RK3 machinery against docs/theory.md §P2.4's derived numbers, the
// LLNS mode symbols against a real-space evaluation of the stencils of
// docs/theory.md §2, the discrete fluctuation-dissipation balance, the Δt
// error, broken variants, dispersion relations, Landau-Placzek and the
// hard-sphere transport coefficients.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <iostream>
#include <numbers>
#include <vector>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/landau_placzek.hpp"
#include "fluctus/analysis/linear_stochastic_rk3.hpp"
#include "fluctus/core/error.hpp"

using namespace fluctus;
using namespace fluctus::analysis;
using cplx = std::complex<double>;
using Eigen::MatrixXcd;

namespace {

constexpr double kPi = std::numbers::pi;

// ---------------------------------------------------------------------------
// 1D advection-diffusion, docs/theory.md §P2.4: ∂t c = −a ∂x c + ν ∂x² c + √(2ν) ∂x W
// with (c_{i+1} − c_{i−1})/(2Δx), the compact 3-point Laplacian and face noise
// fluxes differenced over Δx. Structure factor units: S = 1 at equilibrium.
LinearStochasticRK3 advection_diffusion(double alpha, double beta, double kdx, double dx,
                                        const RK3Weights& w) {
  const double dt = 0.1 * dx;  // any Δt: only α = aΔt/Δx and β = νΔt/Δx² matter
  const double a = alpha * dx / dt, nu = beta * dx * dx / dt;
  const cplx I{0.0, 1.0};
  const cplx g = 2.0 * I * std::sin(0.5 * kdx) / dx;  // face difference symbol
  MatrixXcd L(1, 1), B(1, 1);
  L(0, 0) = -a * I * std::sin(kdx) / dx + nu * g * g;
  B(0, 0) = std::sqrt(2.0 * nu) * g;
  return LinearStochasticRK3(L, B, dt, w);
}

// A reduced-unit gas with moderate transport (ν = 0.2, D_T = 0.2 for Δx = 1).
LinearizedGas test_gas() {
  LinearizedGas gas;
  gas.rho0 = 1.3;
  gas.T0 = 0.9;
  gas.mass = 1.1;
  gas.k_B = 1.0;
  gas.eta = 0.26;
  gas.kappa = 0.8;
  gas.zeta = 0.05;
  return gas;
}

SchemeParams scheme(int dim, const LinearizedGas& gas, double cfl, const RK3Weights& w = RK3Weights::donev()) {
  SchemeParams p;
  p.dx = {1.0, 0.8, 1.25};
  p.active = {dim >= 1, dim >= 2, dim >= 3};
  p.dt = cfl * 0.8 / sound_speed(gas);  // c_s Δt / min Δx = cfl
  p.weights = w;
  return p;
}

// Every discrete wavevector of a periodic box of `n` cells per active direction.
std::vector<Wavevector> all_modes(const SchemeParams& p, int n) {
  std::vector<Wavevector> ks;
  const int nx = n, ny = p.active[1] ? n : 1, nz = p.active[2] ? n : 1;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int l = 0; l < nz; ++l) {
        const std::array<int, 3> m{i, j, l};
        Wavevector k{0.0, 0.0, 0.0};
        for (int d = 0; d < 3; ++d)
          if (p.active[d]) k[d] = 2.0 * kPi * (m[d] <= n / 2 ? m[d] : m[d] - n) / (n * p.dx[d]);
        ks.push_back(k);
      }
  return ks;
}

// Largest entry of |C − C0| relative to √(C0_ii C0_jj) (C0 diagonal positive).
double max_relative_deviation(const Matrix5c& C, const Matrix5c& C0, bool skip_rho = false) {
  double dev = 0.0;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      if (skip_rho && (i == 0 || j == 0)) continue;
      const double s = std::sqrt(C0(i, i).real() * C0(j, j).real());
      dev = std::max(dev, std::abs(C(i, j) - C0(i, j)) / s);
    }
  return dev;
}

// ---------------------------------------------------------------------------
// The collocated scheme written out in real space, directly from the stencils
// of docs/theory.md §2 (interpolation, face fluxes, node stress averaged over
// cell pairs and face nodes), linearised about rest and evaluated on one
// Fourier mode U_n = û e^{ik·x_n}. Independent of CollocatedTheory's symbols.
class RealSpaceStencils {
 public:
  RealSpaceStencils(const LinearizedGas& gas, const SchemeParams& p, const Wavevector& k)
      : gas_(gas), p_(p), k_(k) {}

  using Vec5 = Eigen::Matrix<cplx, 5, 1>;
  using Cell = std::array<int, 3>;

  // L(k) column by column: dU/dt at cell 0 for û = e_c.
  [[nodiscard]] Matrix5c generator() const {
    Matrix5c L;
    for (int c = 0; c < 5; ++c) {
      u_hat_ = Vec5::Zero();
      u_hat_(c) = 1.0;
      L.col(c) = rhs_at_origin();
    }
    return L;
  }

  // Σ over the independent noises of b b*, each b the divergence at cell 0 of
  // one noise field with the mode's phase.
  [[nodiscard]] Matrix5c noise_covariance_rate() const {
    const double kT = gas_.k_B * gas_.T0;
    const double a_mom = std::sqrt(2.0 * kT * gas_.eta);
    const double a_heat = std::sqrt(2.0 * kT * gas_.kappa * gas_.T0);
    const double a_node = std::sqrt(2.0 * kT * (gas_.eta / 3.0 + gas_.zeta));
    Matrix5c S = Matrix5c::Zero();
    for (int d : active_dirs()) {
      for (int a = 0; a < 3; ++a) {  // W_{d,a} on the high d-face of each cell
        Vec5 b = Vec5::Zero();
        b(1 + a) = a_mom * (phase({0, 0, 0}) - phase(shift({0, 0, 0}, d, -1))) / p_.dx[d];
        S += b * b.adjoint();
      }
      Vec5 b = Vec5::Zero();  // heat-flux noise
      b(4) = a_heat * (phase({0, 0, 0}) - phase(shift({0, 0, 0}, d, -1))) / p_.dx[d];
      S += b * b.adjoint();
    }
    Vec5 b = Vec5::Zero();  // node noise Φ_m = e^{ik·x_m}, into j_d on d-faces
    for (int d : active_dirs()) {
      const auto face_flux = [&](const Cell& n) {
        cplx sum = 0.0;
        const std::vector<Cell> nodes = face_nodes(n, d);
        for (const Cell& m : nodes) sum += phase(m);
        return a_node * sum / static_cast<double>(nodes.size());
      };
      b(1 + d) += (face_flux({0, 0, 0}) - face_flux(shift({0, 0, 0}, d, -1))) / p_.dx[d];
    }
    S += b * b.adjoint();
    return S;
  }

 private:
  [[nodiscard]] std::vector<int> active_dirs() const {
    std::vector<int> v;
    for (int d = 0; d < 3; ++d)
      if (p_.active[d]) v.push_back(d);
    return v;
  }
  static Cell shift(Cell n, int d, int by) {
    n[d] += by;
    return n;
  }
  [[nodiscard]] cplx phase(const Cell& n) const {
    double arg = 0.0;
    for (int d : active_dirs()) arg += k_[d] * p_.dx[d] * n[d];
    return std::polar(1.0, arg);
  }
  [[nodiscard]] Vec5 U(const Cell& n) const { return u_hat_ * phase(n); }
  [[nodiscard]] cplx v(const Cell& n, int a) const { return U(n)(1 + a) / gas_.rho0; }
  [[nodiscard]] cplx T(const Cell& n) const {
    const Vec5 u = U(n);
    return (u(4) - gas_.e0() * u(0)) / (gas_.rho0 * gas_.cv());
  }

  // Linearised hyperbolic flux through the high d-face of cell n, from the
  // fourth-order interpolated state: F_ρ = j_d, F_ja = δ_ad (γ−1)E, F_E = h0 j_d.
  [[nodiscard]] Vec5 hyperbolic_flux(const Cell& n, int d) const {
    const Vec5 uf = (7.0 / 12.0) * (U(n) + U(shift(n, d, 1))) - (1.0 / 12.0) * (U(shift(n, d, -1)) + U(shift(n, d, 2)));
    Vec5 F = Vec5::Zero();
    F(0) = uf(1 + d);
    F(1 + d) = (gas_.gamma() - 1.0) * uf(4);
    F(4) = gas_.h0() * uf(1 + d);
    return F;
  }

  // Nodes are labelled by the cell at their low corner (node at m + ½ in each
  // active direction). G̃_b v_a: average over the cell pairs across the node along b.
  [[nodiscard]] cplx node_gradient(const Cell& m, int b, int a) const {
    if (!p_.active[b]) return 0.0;
    std::vector<Cell> lows{m};
    for (int e : active_dirs()) {
      if (e == b) continue;
      std::vector<Cell> next;
      for (const Cell& c : lows) {
        next.push_back(c);
        next.push_back(shift(c, e, 1));
      }
      lows = next;
    }
    cplx sum = 0.0;
    for (const Cell& c : lows) sum += (v(shift(c, b, 1), a) - v(c, a)) / p_.dx[b];
    return sum / static_cast<double>(lows.size());
  }
  // T_ba = η [G̃_a v_b − (2/3) δ_ab G̃·v] + ζ δ_ab G̃·v at node m.
  [[nodiscard]] cplx node_stress(const Cell& m, int b, int a) const {
    cplx div = 0.0;
    for (int c = 0; c < 3; ++c) div += node_gradient(m, c, c);
    cplx t = gas_.eta * node_gradient(m, a, b);
    if (a == b) t += (gas_.zeta - 2.0 * gas_.eta / 3.0) * div;
    return t;
  }
  // The nodes of the high d-face of cell n.
  [[nodiscard]] std::vector<Cell> face_nodes(const Cell& n, int d) const {
    std::vector<Cell> nodes{n};
    for (int e : active_dirs()) {
      if (e == d) continue;
      std::vector<Cell> next;
      for (const Cell& c : nodes) {
        next.push_back(shift(c, e, -1));
        next.push_back(c);
      }
      nodes = next;
    }
    return nodes;
  }

  [[nodiscard]] Vec5 rhs_at_origin() const {
    const Cell o{0, 0, 0};
    Vec5 r = Vec5::Zero();
    for (int d : active_dirs()) {
      const Cell lo = shift(o, d, -1);
      const double dx = p_.dx[d];
      r -= (hyperbolic_flux(o, d) - hyperbolic_flux(lo, d)) / dx;
      // Heat flux q = κ (T_{i+1} − T_i)/Δx on each face.
      const auto q = [&](const Cell& n) { return gas_.kappa * (T(shift(n, d, 1)) - T(n)) / dx; };
      r(4) += (q(o) - q(lo)) / dx;
      for (int a = 0; a < 3; ++a) {
        // Compact stress η (v_a,i+1 − v_a,i)/Δx_d on d-faces.
        const auto s = [&](const Cell& n) { return gas_.eta * (v(shift(n, d, 1), a) - v(n, a)) / dx; };
        // Node stress T_da averaged over the face's nodes.
        const auto t = [&](const Cell& n) {
          cplx sum = 0.0;
          const std::vector<Cell> nodes = face_nodes(n, d);
          for (const Cell& m : nodes) sum += node_stress(m, d, a);
          return sum / static_cast<double>(nodes.size());
        };
        r(1 + a) += (s(o) - s(lo) + t(o) - t(lo)) / dx;
      }
    }
    return r;
  }

  LinearizedGas gas_;
  SchemeParams p_;
  Wavevector k_;
  mutable Vec5 u_hat_ = Vec5::Zero();
};

}  // namespace

// ---------------------------------------------------------------------------
// Generic machinery

TEST(LinearStochasticRK3, ReproducesPhysicsSection24Numbers) {
  // docs/theory.md §P2.4: α = 0.25, β = 0.1, k̃ = π/2; S − 1 to the quoted digits.
  struct Case {
    RK3Weights w;
    double expected, half_ulp;
  };
  const Case cases[] = {{RK3Weights::single_noise(), -9.51e-3, 0.005e-3},
                        {RK3Weights::donev(), -1.018e-3, 0.0005e-3},
                        {RK3Weights::balboa(), -2.215e-3, 0.0005e-3}};
  for (const Case& c : cases) {
    for (double dx : {1.0, 0.37}) {  // unit-free: only α, β, k̃ matter
      const MatrixXcd C = advection_diffusion(0.25, 0.1, kPi / 2, dx, c.w).stationary_covariance();
      EXPECT_NEAR(C(0, 0).real() - 1.0, c.expected, c.half_ulp) << "weights " << c.w.w1 << " dx " << dx;
      EXPECT_NEAR(C(0, 0).imag(), 0.0, 1e-15);
    }
  }
  const double s_single = advection_diffusion(0.25, 0.1, kPi / 2, 1.0, RK3Weights::single_noise())
                              .stationary_covariance()(0, 0).real() - 1.0;
  const double s_donev = advection_diffusion(0.25, 0.1, kPi / 2, 1.0, RK3Weights::donev())
                             .stationary_covariance()(0, 0).real() - 1.0;
  const double s_balboa = advection_diffusion(0.25, 0.1, kPi / 2, 1.0, RK3Weights::balboa())
                              .stationary_covariance()(0, 0).real() - 1.0;
  std::cout << "theory §P2.4 advection-diffusion S-1: single " << s_single << ", donev " << s_donev
            << ", balboa " << s_balboa << "\n";
}

TEST(LinearStochasticRK3, StepMapIsTheRK3Polynomial) {
  // R = 1 + z + z²/2 + z³/6; Q_1 = (1 + z)² b/6, Q_2 = (1 + z) b/6, Q_3 = 2b/3.
  MatrixXcd L(3, 3), B(3, 2);
  L << cplx(-1.0, 0.3), cplx(0.2, 0), cplx(0, 0.5), cplx(0.1, -0.2), cplx(-0.7, 1.1), cplx(0.3, 0),
      cplx(0, 0), cplx(0.4, 0.1), cplx(-2.0, -0.5);
  B << cplx(1.0, 0), cplx(0, 0.5), cplx(0.2, 0.1), cplx(-0.3, 0), cplx(0, 0), cplx(0.7, 0.7);
  const double dt = 0.37;
  const RK3Weights w = RK3Weights::donev();
  const LinearStochasticRK3 m(L, B, dt, w);
  const MatrixXcd I = MatrixXcd::Identity(3, 3), z = dt * L, b = std::sqrt(dt) * B;
  EXPECT_LT((m.step_matrix() - (I + z + z * z / 2.0 + z * z * z / 6.0)).norm(), 1e-14);
  EXPECT_LT((m.step_increment() - (z + z * z / 2.0 + z * z * z / 6.0)).norm(), 1e-14);
  EXPECT_LT((m.stage_noise_map(0) - (I + z) * (I + z) * b / 6.0).norm(), 1e-14);
  EXPECT_LT((m.stage_noise_map(1) - (I + z) * b / 6.0).norm(), 1e-14);
  EXPECT_LT((m.stage_noise_map(2) - 2.0 * b / 3.0).norm(), 1e-14);
  const MatrixXcd QA = m.stage_noise_map(0) + m.stage_noise_map(1) + m.stage_noise_map(2);
  EXPECT_LT((m.noise_map_a() - QA).norm(), 1e-14);
  EXPECT_LT((m.noise_map_b() - (w.w1 * m.stage_noise_map(0) + w.w2 * m.stage_noise_map(1) +
                                w.w3 * m.stage_noise_map(2))).norm(), 1e-14);
  // The weight family has w1 + w2 + 4w3 = 0, so Q_B = O(Δt); single noise has Q_B = 0.
  EXPECT_NEAR(w.w1 + w.w2 + 4.0 * w.w3, 0.0, 1e-15);
  EXPECT_EQ(LinearStochasticRK3(L, B, dt, RK3Weights::single_noise()).noise_map_b().norm(), 0.0);
}

TEST(LinearStochasticRK3, LyapunovSolversMatchIndependentMethods) {
  MatrixXcd L(4, 4), B(4, 3);
  L << cplx(-0.5, 0), cplx(0, 1.0), cplx(0, 0), cplx(0.1, 0), cplx(0, 1.0), cplx(-0.2, 0), cplx(0, 0.3),
      cplx(0, 0), cplx(0, 0), cplx(0, 0.3), cplx(-1.0, 0.2), cplx(0.2, 0), cplx(0.05, 0), cplx(0, 0),
      cplx(0, 0), cplx(-0.3, 0);
  B << cplx(0.5, 0), cplx(0, 0), cplx(0.1, 0.1), cplx(0, 0.3), cplx(0.7, 0), cplx(0, 0), cplx(0, 0),
      cplx(0.2, 0), cplx(0.4, 0), cplx(0.1, 0), cplx(0, 0), cplx(0.3, 0);
  const LinearStochasticRK3 m(L, B, 0.4, RK3Weights::donev());
  ASSERT_TRUE(m.is_stationary());
  const MatrixXcd C = m.stationary_covariance();
  // Doubling: C = Σ_n Rⁿ S Rⁿ*, summed as C_{j+1} = C_j + A_j C_j A_j*, A_{j+1} = A_j².
  MatrixXcd Cd = m.step_noise_covariance(), A = m.step_matrix();
  for (int it = 0; it < 40; ++it) {
    Cd = Cd + A * Cd * A.adjoint();
    A = A * A;
  }
  EXPECT_LT((C - Cd).norm() / C.norm(), 1e-12);
  const MatrixXcd R = m.step_matrix();
  EXPECT_LT((C - R * C * R.adjoint() - m.step_noise_covariance()).norm() / C.norm(), 1e-13);
  // Continuous Lyapunov: residual, and the RK3 covariance tends to it as Δt → 0.
  const MatrixXcd C0 = m.semi_discrete_covariance();
  EXPECT_LT((L * C0 + C0 * L.adjoint() + B * B.adjoint()).norm() / C0.norm(), 1e-13);
  double previous = 1.0;
  for (double dt : {0.1, 0.05, 0.025}) {
    const double err = (LinearStochasticRK3(L, B, dt, RK3Weights::donev()).stationary_covariance() - C0).norm();
    EXPECT_LT(err, previous / 6.0) << "third order in dt";  // ratio ≈ 8 per halving
    previous = err;
  }
  // The increment form stays accurate where R − I would cancel.
  const MatrixXcd Ct = LinearStochasticRK3(L, B, 1e-9, RK3Weights::donev()).stationary_covariance();
  EXPECT_LT((Ct - C0).norm() / C0.norm(), 1e-8);
}

TEST(LinearStochasticRK3, RejectsMarginalSystemsAndBadInput) {
  MatrixXcd L = MatrixXcd::Zero(2, 2), B = MatrixXcd::Identity(2, 2);
  L(0, 0) = -1.0;  // the second variable is marginal (zero eigenvalue)
  const LinearStochasticRK3 m(L, B, 0.1, RK3Weights::donev());
  EXPECT_FALSE(m.is_stationary());
  EXPECT_FALSE(m.is_semi_discrete_stationary());
  EXPECT_THROW((void)m.stationary_covariance(), Error);
  EXPECT_THROW((void)m.semi_discrete_covariance(), Error);
  L(1, 1) = -1.0;
  EXPECT_FALSE(LinearStochasticRK3(L, B, 3.0, RK3Weights::donev()).is_stationary());  // |R(−3)| > 1
  EXPECT_TRUE(LinearStochasticRK3(L, B, 2.0, RK3Weights::donev()).is_stationary());
  EXPECT_THROW(LinearStochasticRK3(L, B, 0.0, RK3Weights::donev()), Error);
  EXPECT_THROW(LinearStochasticRK3(L, MatrixXcd::Identity(3, 3), 0.1, RK3Weights::donev()), Error);
  EXPECT_THROW(LinearStochasticRK3(MatrixXcd::Zero(2, 3), B, 0.1, RK3Weights::donev()), Error);
}

// ---------------------------------------------------------------------------
// The collocated LLNS theory

TEST(CollocatedTheory, SymbolsMatchRealSpaceStencils) {
  const LinearizedGas gas = test_gas();
  const std::vector<Wavevector> ks{{0.7, 0.0, 0.0}, {2.1, -1.3, 0.4}, {kPi, 0.9, -2.5}, {-0.2, kPi / 0.8, 3.0}};
  for (int dim = 1; dim <= 3; ++dim) {
    const CollocatedTheory th(gas, scheme(dim, gas, 0.2));
    for (const Wavevector& k : ks) {
      const RealSpaceStencils rs(gas, th.params(), k);
      const Matrix5c L = th.generator(k), Lrs = rs.generator();
      EXPECT_LT((L - Lrs).norm(), 1e-12 * Lrs.norm()) << "dim " << dim << " k " << k[0] << "," << k[1] << "," << k[2];
      const Matrix5c S = th.noise_covariance_rate(k), Srs = rs.noise_covariance_rate();
      EXPECT_LT((S - Srs).norm(), 1e-12 * Srs.norm()) << "dim " << dim;
      // The stated closed forms of docs/theory.md §3.
      const ModeSymbols sym = th.symbols(k);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          const cplx expected = 2.0 * gas.k_B * gas.T0 *
                                (gas.eta * (a == b ? -sym.laplacian : 0.0) +
                                 (gas.eta / 3.0 + gas.zeta) * sym.node_gradient[a] * std::conj(sym.node_gradient[b]));
          EXPECT_LT(std::abs(S(1 + a, 1 + b) - expected), 1e-12 * S.norm());
        }
      EXPECT_NEAR(S(4, 4).real(), -2.0 * gas.k_B * gas.kappa * gas.T0 * gas.T0 * sym.laplacian, 1e-12 * S.norm());
      EXPECT_LT(std::abs(S(0, 0)) + std::abs(S(0, 4)) + std::abs(S(1, 4)), 1e-14 * S.norm());
    }
  }
  // The hyperbolic symbol is fourth order and vanishes at the Nyquist wavenumber.
  const CollocatedTheory th1(gas, scheme(1, gas, 0.2));
  for (double kdx : {0.1, 0.05}) {
    const cplx h = th1.symbols({kdx, 0.0, 0.0}).h[0];
    EXPECT_NEAR(h.real(), 0.0, 1e-18);
    EXPECT_NEAR(h.imag() / kdx - 1.0, -std::pow(kdx, 4) / 30.0, std::pow(kdx, 6));  // h = ik(1 − (kΔx)⁴/30 + …)
  }
  EXPECT_EQ(th1.symbols({kPi, 0.0, 0.0}).h[0], cplx(0.0, 0.0));
}

TEST(CollocatedTheory, InactiveDirectionsContributeNothing) {
  const LinearizedGas gas = test_gas();
  const CollocatedTheory th1(gas, scheme(1, gas, 0.2)), th3(gas, scheme(3, gas, 0.2));
  // A mode along x of the 3D scheme is the 1D scheme's mode, covariance and all.
  const Wavevector k{1.1, 0.0, 0.0};
  EXPECT_LT((th1.generator(k) - th3.generator(k)).norm(), 1e-14);
  EXPECT_LT((th1.conserved_covariance(k) - th3.conserved_covariance(k)).norm(), 1e-10);
  // A k component in an inactive direction is ignored.
  EXPECT_LT((th1.generator(k) - th1.generator({1.1, 5.0, -2.0})).norm(), 1e-15);
  EXPECT_EQ(th1.noise_count(), 5);
  EXPECT_EQ(th3.noise_count(), 13);  // 2 × 13 = 26 normals per cell and step in 3D
  EXPECT_EQ(th1.noise_matrix(k).cols(), 5);
}

TEST(CollocatedTheory, SemiDiscreteEquilibriumIsTheContinuumAtEveryK) {
  // Discrete fluctuation-dissipation balance: L C0 + C0 L* + B B* = 0 with the
  // continuum C0, at every discrete k, in 1D, 2D and 3D.
  const LinearizedGas gas = test_gas();
  for (int dim = 1; dim <= 3; ++dim) {
    const CollocatedTheory th(gas, scheme(dim, gas, 0.2));
    const Matrix5c C0 = th.continuum_primitive_covariance();
    const Matrix5c C0u = th.continuum_conserved_covariance();
    int frozen = 0, checked = 0;
    for (const Wavevector& k : all_modes(th.params(), dim == 1 ? 16 : dim == 2 ? 6 : 4)) {
      const ModeKind kind = th.mode_kind(k);
      if (kind == ModeKind::kZeroMode) {
        EXPECT_THROW((void)th.semi_discrete_primitive_covariance(k), Error);
        continue;
      }
      // The residual itself, in conserved variables.
      const Matrix5c L = th.generator(k);
      const Matrix5c residual = L * C0u + C0u * L.adjoint() + th.noise_covariance_rate(k);
      EXPECT_LT(residual.norm(), 1e-12 * (L.norm() * C0u.norm()));
      if (kind == ModeKind::kFrozenDensity) {
        ++frozen;
        const Matrix5c C = th.semi_discrete_primitive_covariance(k);
        EXPECT_TRUE(std::isnan(C(0, 0).real()));
        EXPECT_LT(max_relative_deviation(C, C0, /*skip_rho=*/true), 1e-11);
        const Matrix5c Cu = th.semi_discrete_conserved_covariance(k);
        EXPECT_TRUE(std::isnan(Cu(4, 4).real()));
        EXPECT_NEAR(Cu(1, 1).real(), C0u(1, 1).real(), 1e-11 * C0u(1, 1).real());
      } else {
        ASSERT_EQ(kind, ModeKind::kStationary);
        const Matrix5c Cu = th.semi_discrete_conserved_covariance(k);
        EXPECT_LT((Cu - C0u).norm(), 1e-11 * C0u.norm());
        EXPECT_LT(max_relative_deviation(th.to_primitive(Cu), C0), 1e-11)
            << "dim " << dim << " k " << k[0] << "," << k[1] << "," << k[2];
        if (checked == 1) {  // the primitive entry point, once per dimension
          EXPECT_LT(max_relative_deviation(th.semi_discrete_primitive_covariance(k), C0), 1e-11);
        }
      }
      ++checked;
    }
    EXPECT_EQ(frozen, (1 << dim) - 1) << "modes with every k_dΔx_d ∈ {0, π}";
    EXPECT_GT(checked, 6);
  }
}

TEST(CollocatedTheory, TimeDiscreteCovarianceTendsToTheContinuumAsDtVanishes) {
  const LinearizedGas gas = test_gas();
  for (int dim = 1; dim <= 3; ++dim) {
    const CollocatedTheory th(gas, scheme(dim, gas, 1e-5));
    const Matrix5c C0 = th.continuum_primitive_covariance();
    for (const Wavevector& k : all_modes(th.params(), 4)) {
      const ModeKind kind = th.mode_kind(k);
      if (kind == ModeKind::kZeroMode) continue;
      const Matrix5c C = th.primitive_covariance(k);
      EXPECT_LT(max_relative_deviation(C, C0, kind == ModeKind::kFrozenDensity), 1e-8)
          << "dim " << dim << " k " << k[0] << "," << k[1] << "," << k[2];
    }
  }
}

TEST(CollocatedTheory, FiniteDtErrorIsSmallAndThirdOrderForTheDefaultWeights) {
  const LinearizedGas gas = test_gas();
  const Wavevector k{kPi / 8.0, 0.3 / 0.8, 0.0};
  const auto deviation = [&](double cfl, const RK3Weights& w) {
    const CollocatedTheory th(gas, scheme(2, gas, cfl, w));
    return max_relative_deviation(th.primitive_covariance(k), th.continuum_primitive_covariance());
  };
  // Donev weights: O(Δt³) (ratio 8 per halving); single noise: O(Δt²) (ratio 4).
  const double d1 = deviation(0.1, RK3Weights::donev()), d2 = deviation(0.05, RK3Weights::donev());
  const double s1 = deviation(0.1, RK3Weights::single_noise()), s2 = deviation(0.05, RK3Weights::single_noise());
  EXPECT_GT(d1 / d2, 6.5);
  EXPECT_LT(d1 / d2, 9.5);
  EXPECT_GT(s1 / s2, 3.0);
  EXPECT_LT(s1 / s2, 5.0);
  EXPECT_LT(d1, s1);
  // At c_s Δt/Δx = 0.2 the deviation is small at every k of an 8² box.
  for (const RK3Weights& w : {RK3Weights::donev(), RK3Weights::balboa(), RK3Weights::single_noise()}) {
    const CollocatedTheory th(gas, scheme(2, gas, 0.2, w));
    double worst = 0.0;
    for (const Wavevector& kk : all_modes(th.params(), 8)) {
      const ModeKind kind = th.mode_kind(kk);
      if (kind == ModeKind::kZeroMode) continue;
      ASSERT_NE(kind, ModeKind::kNotStationary);
      worst = std::max(worst, max_relative_deviation(th.primitive_covariance(kk), th.continuum_primitive_covariance(),
                                                     kind == ModeKind::kFrozenDensity));
    }
    std::cout << "2D, c_s dt/dx = 0.2, weights (" << w.w1 << ", " << w.w2 << ", " << w.w3
              << "): max |S - S_continuum|/S over all k = " << worst << "\n";
    EXPECT_LT(worst, 0.1);
    EXPECT_GT(worst, 1e-5);  // finite Δt is visible: the theory is sharper than "≈ continuum"
  }
  // For the record: k Δx = π/2, c_s Δt/Δx = 0.25 (Δx = 1), 1D and 3D.
  for (int dim : {1, 3}) {
    SchemeParams p = scheme(dim, gas, 0.25);
    p.dx = {1.0, 1.0, 1.0};
    p.dt = 0.25 / sound_speed(gas);
    const CollocatedTheory th(gas, p);
    const double q = dim == 1 ? 0.0 : kPi / 2;
    const Matrix5c C = th.primitive_covariance({kPi / 2, q, q});
    const Matrix5c C0 = th.continuum_primitive_covariance();
    std::cout << dim << "D k dx = (pi/2, " << q << ", " << q << "), c_s dt/dx = 0.25: S/S0 - 1: rho "
              << C(0, 0).real() / C0(0, 0).real() - 1 << ", vx " << C(1, 1).real() / C0(1, 1).real() - 1 << ", vy "
              << C(2, 2).real() / C0(2, 2).real() - 1 << ", T " << C(4, 4).real() / C0(4, 4).real() - 1
              << "; max (incl. cross) " << max_relative_deviation(C, C0) << "\n";
    EXPECT_LT(max_relative_deviation(C, C0), 0.05);
  }
}

TEST(CollocatedTheory, BrokenNoiseVariantsAreVisible) {
  const LinearizedGas gas = test_gas();
  SchemeParams p = scheme(3, gas, 0.2);
  const CollocatedTheory good(gas, p);
  p.noise_scale = std::sqrt(1.1);
  const CollocatedTheory loud(gas, p);
  p.noise_scale = 1.0;
  p.noise_on = false;
  const CollocatedTheory silent(gas, p);
  p.noise_on = true;
  p.weights = RK3Weights{0.0, 0.0, 1.0};  // a wrong weight
  const CollocatedTheory wrong(gas, p);
  for (const Wavevector& k : {Wavevector{0.4, 0.0, 0.0}, Wavevector{1.0, -0.7, 2.2}}) {
    const Matrix5c C = good.primitive_covariance(k), Cl = loud.primitive_covariance(k);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(Cl(i, i).real() / C(i, i).real(), 1.1, 1e-12);  // S_vv, S_TT (and S_ρρ) +10%
    EXPECT_LT(silent.primitive_covariance(k).norm(), 1e-30);
    const double dev_wrong = max_relative_deviation(wrong.primitive_covariance(k), good.continuum_primitive_covariance());
    EXPECT_GT(dev_wrong, 0.05) << "a wrong stage weight is far off the continuum";
  }
}

TEST(CollocatedTheory, ModeKinds) {
  const LinearizedGas gas = test_gas();
  const CollocatedTheory th(gas, scheme(2, gas, 0.2));
  EXPECT_EQ(th.mode_kind({0.0, 0.0, 0.0}), ModeKind::kZeroMode);
  EXPECT_EQ(th.mode_kind({2.0 * kPi, 0.0, 0.0}), ModeKind::kZeroMode);
  EXPECT_EQ(th.mode_kind({kPi, 0.0, 0.0}), ModeKind::kFrozenDensity);
  EXPECT_EQ(th.mode_kind({kPi, kPi / 0.8, 0.0}), ModeKind::kFrozenDensity);
  EXPECT_EQ(th.mode_kind({kPi, 0.5, 0.0}), ModeKind::kStationary);
  EXPECT_THROW((void)th.conserved_covariance({0.0, 0.0, 0.0}), Error);
  // At the Nyquist mode δρ is exactly frozen in the step map too.
  const Matrix5c R = th.step_matrix({kPi, 0.0, 0.0});
  EXPECT_LT((R.row(0) - Matrix5c::Identity().row(0)).norm(), 1e-15);
  // Inviscid: shear modes are marginal. Too large a Δt: unstable.
  LinearizedGas inviscid = gas;
  inviscid.eta = 0.0;
  EXPECT_EQ(CollocatedTheory(inviscid, scheme(2, gas, 0.2)).mode_kind({0.5, 0.3, 0.0}), ModeKind::kNotStationary);
  EXPECT_EQ(CollocatedTheory(gas, scheme(2, gas, 3.0)).mode_kind({kPi / 2, kPi / 2, 0.0}), ModeKind::kNotStationary);
  EXPECT_THROW((void)CollocatedTheory(gas, scheme(2, gas, 3.0)).primitive_covariance({kPi / 2, kPi / 2, 0.0}), Error);
}

TEST(CollocatedTheory, DispersionRelation) {
  const LinearizedGas gas = test_gas();
  const double cs = sound_speed(gas);
  // Inviscid 1D: ω = c_s |h| exactly (ω² = (γ−1) h0 |h|² = c_s² |h|²).
  LinearizedGas ideal = gas;
  ideal.eta = ideal.kappa = ideal.zeta = 0.0;
  const CollocatedTheory th_ideal(ideal, scheme(1, gas, 0.2));
  for (double k : {0.3, 1.7, 2.9}) {
    const ModeSpectrum s = th_ideal.semi_discrete_spectrum({k, 0.0, 0.0});
    EXPECT_NEAR(s.sound_frequency, cs * std::abs(th_ideal.symbols({k, 0.0, 0.0}).h[0]), 1e-12);
    EXPECT_NEAR(s.sound_damping, 0.0, 1e-12);
  }
  // Viscous, small k: c_s k, Γk², ν k² (shear, exactly η|g|²/ρ0), D_T k².
  const CollocatedTheory th(gas, scheme(1, gas, 0.2));
  const double k = 0.02;
  const ModeSpectrum s = th.semi_discrete_spectrum({k, 0.0, 0.0});
  EXPECT_NEAR(s.sound_frequency / (cs * k), 1.0, 1e-4);
  EXPECT_NEAR(s.sound_damping / brillouin_width(gas, k), 1.0, 1e-3);
  EXPECT_NEAR(s.rates[4].imag(), -s.sound_frequency, 1e-12);
  const double g2 = std::norm(th.symbols({k, 0.0, 0.0}).g[0]);
  int shear = 0, thermal = 0;
  for (int i = 1; i < 4; ++i) {
    EXPECT_NEAR(s.rates[i].imag(), 0.0, 1e-12);
    const double rate = -s.rates[i].real();
    if (std::abs(rate - gas.eta * g2 / gas.rho0) < 1e-12) ++shear;
    else if (std::abs(rate / rayleigh_width(gas, k) - 1.0) < 1e-3) ++thermal;
  }
  EXPECT_EQ(shear, 2);
  EXPECT_EQ(thermal, 1);
  // Time-discrete rates: e^{λΔt} are the eigenvalues of R; → semi-discrete as Δt → 0.
  const Wavevector kk{1.2, 0.0, 0.0};
  const ModeSpectrum sd = th.time_discrete_spectrum(kk), sc = th.semi_discrete_spectrum(kk);
  const Eigen::ComplexEigenSolver<Matrix5c> es(th.step_matrix(kk), false);
  for (const cplx& lam : sd.rates) {
    double best = 1e300;
    for (int i = 0; i < 5; ++i) best = std::min(best, std::abs(std::exp(lam * th.params().dt) - es.eigenvalues()(i)));
    EXPECT_LT(best, 1e-12);
  }
  EXPECT_NEAR(sd.sound_frequency / sc.sound_frequency, 1.0, 1e-2);  // RK3 phase error O((ωΔt)⁴)
  const CollocatedTheory fine(gas, scheme(1, gas, 1e-4));
  const ModeSpectrum sf = fine.time_discrete_spectrum(kk);
  for (int i = 0; i < 5; ++i) EXPECT_LT(std::abs(sf.rates[i] - sc.rates[i]), 1e-9);
}

TEST(CollocatedTheory, RejectsBadParameters) {
  const LinearizedGas gas = test_gas();
  SchemeParams p = scheme(2, gas, 0.2);
  p.dt = 0.0;
  EXPECT_THROW(CollocatedTheory(gas, p), Error);
  p = scheme(2, gas, 0.2);
  p.active = {false, false, false};
  EXPECT_THROW(CollocatedTheory(gas, p), Error);
  p = scheme(2, gas, 0.2);
  p.dx[1] = -1.0;
  EXPECT_THROW(CollocatedTheory(gas, p), Error);
  LinearizedGas bad = gas;
  bad.kappa = -1.0;
  EXPECT_THROW(CollocatedTheory(bad, scheme(2, gas, 0.2)), Error);
}

// ---------------------------------------------------------------------------
// Continuum theory

TEST(LandauPlaczek, LinesStaticFactorsAndNormalisation) {
  const LinearizedGas gas = test_gas();
  const double g = gas.gamma();
  EXPECT_NEAR(sound_speed(gas), std::sqrt(g * gas.k_B * gas.T0 / gas.mass), 1e-15);
  EXPECT_NEAR(thermal_diffusivity(gas), gas.kappa / (gas.rho0 * 2.5 * gas.k_B / gas.mass), 1e-15);
  EXPECT_NEAR(sound_attenuation(gas),
              0.5 * ((4.0 * gas.eta / 3.0 + gas.zeta) / gas.rho0 + (2.0 / 3.0) * thermal_diffusivity(gas)), 1e-15);
  const StaticStructureFactors S = continuum_structure_factors(gas);
  EXPECT_NEAR(S.rho_rho, gas.rho0 * gas.mass, 1e-15);
  EXPECT_NEAR(S.v_v, gas.k_B * gas.T0 / gas.rho0, 1e-15);
  EXPECT_NEAR(S.T_T, gas.k_B * gas.T0 * gas.T0 / (gas.rho0 * gas.cv()), 1e-15);
  // The same numbers as the discrete theory's continuum covariance.
  const CollocatedTheory th(gas, scheme(1, gas, 0.2));
  const Matrix5c C0 = th.continuum_conserved_covariance();
  EXPECT_NEAR(C0(4, 4).real(), S.E_E, 1e-12);
  EXPECT_NEAR(C0(0, 4).real(), S.rho_E, 1e-12);
  EXPECT_NEAR(C0(1, 1).real(), S.j_j, 1e-12);

  const double k = 0.05;
  const LandauPlaczekLines l = landau_placzek_lines(gas, k);
  EXPECT_NEAR(l.rayleigh_intensity / (2.0 * l.brillouin_intensity), g - 1.0, 1e-14);
  EXPECT_NEAR(l.rayleigh_intensity + 2.0 * l.brillouin_intensity, S.rho_rho, 1e-14);
  // ∫ S(k, ω) dω/2π = S_ρρ (ω = W tan θ puts the Lorentzian tails on a finite interval).
  const double W = l.brillouin_shift;
  const int n = 40000;
  double integral = 0.0;
  for (int i = 0; i < n; ++i) {
    const double th_i = -0.5 * kPi + kPi * (i + 0.5) / n;
    const double c = std::cos(th_i);
    integral += landau_placzek_density(gas, k, W * std::tan(th_i)) * W / (c * c) * (kPi / n);
  }
  EXPECT_NEAR(integral / (2.0 * kPi), S.rho_rho, 1e-6 * S.rho_rho);
  EXPECT_THROW((void)landau_placzek_density(gas, 0.0, 1.0), Error);
}

TEST(LandauPlaczek, SemiDiscreteDynamicStructureFactor) {
  const LinearizedGas gas = test_gas();
  const CollocatedTheory th(gas, scheme(1, gas, 0.2));
  const double k = 0.05;  // kΔx ≪ 1: the discrete scheme is the continuum here
  const Wavevector kv{k, 0.0, 0.0};
  const LandauPlaczekLines l = landau_placzek_lines(gas, k);
  // Peaks: within the O(Γk/c_s) asymmetric correction the three-Lorentzian form omits.
  for (double w : {0.0, l.brillouin_shift, -l.brillouin_shift}) {
    const double s = th.semi_discrete_dynamic_structure_factor(kv, w)(0, 0).real();
    EXPECT_NEAR(s / landau_placzek_density(gas, k, w), 1.0, 0.02) << "omega " << w;
  }
  // ∫ S(k, ω) dω/2π is the static covariance, every entry.
  const double W = l.brillouin_shift;
  const int n = 2000;
  Matrix5c integral = Matrix5c::Zero();
  for (int i = 0; i < n; ++i) {
    const double t = -0.5 * kPi + kPi * (i + 0.5) / n;
    const double c = std::cos(t);
    integral += th.semi_discrete_dynamic_structure_factor(kv, W * std::tan(t)) * (W / (c * c) * (kPi / n) / (2.0 * kPi));
  }
  const Matrix5c C = th.semi_discrete_conserved_covariance(kv);
  EXPECT_LT((integral - C).norm(), 1e-4 * C.norm());
}

TEST(CollocatedTheory, TimeDiscreteDynamicStructureFactor) {
  const LinearizedGas gas = test_gas();
  const Wavevector k{1.0, 0.4 / 0.8, 0.0};
  for (int interval : {1, 3}) {
    const CollocatedTheory th(gas, scheme(2, gas, 0.2));
    const double tau = interval * th.params().dt;
    // ∫ S dω/2π over one period (−π/τ, π/τ] is the static covariance (the
    // integrand is periodic and smooth, so the midpoint rule converges fast).
    const int n = 1500;
    std::vector<double> omegas(n);
    for (int i = 0; i < n; ++i) omegas[i] = -kPi / tau + (2.0 * kPi / tau) * (i + 0.5) / n;
    Matrix5c integral = Matrix5c::Zero();
    for (const Matrix5c& S : th.dynamic_structure_factor(k, omegas, interval)) integral += S * (1.0 / (n * tau));
    const Matrix5c C = th.conserved_covariance(k);
    EXPECT_LT((integral - C).norm(), 1e-8 * C.norm()) << "interval " << interval;
  }
  // Δt → 0: the semi-discrete S(k, ω).
  const CollocatedTheory fine(gas, scheme(2, gas, 1e-4));
  const std::vector<double> omegas{0.0, 0.5, 1.3, -2.0};
  const std::vector<Matrix5c> Sd = fine.dynamic_structure_factor(k, omegas);
  for (std::size_t i = 0; i < omegas.size(); ++i) {
    const Matrix5c Sc = fine.semi_discrete_dynamic_structure_factor(k, omegas[i]);
    EXPECT_LT((Sd[i] - Sc).norm(), 1e-6 * Sc.norm()) << "omega " << omegas[i];
  }
  EXPECT_THROW((void)fine.dynamic_structure_factor({kPi, 0.0, 0.0}, {0.1}), Error);  // frozen density
  EXPECT_THROW((void)fine.dynamic_structure_factor(k, {0.1}, 0), Error);
}

TEST(LandauPlaczek, HardSphereTransport) {
  // docs/theory.md §P1 in reduced units m = k_B = T = d = 1.
  EXPECT_NEAR(hard_sphere_viscosity(1.0, 1.0, 1.0), 0.17913019277641265, 1e-15);
  EXPECT_NEAR(hard_sphere_conductivity(1.0, 1.0, 1.0), 0.6776886599255276, 1e-15);
  EXPECT_NEAR(hard_sphere_mean_free_path(0.1, 1.0), 2.2507907903927653, 1e-14);
  // The two forms of κ in docs/theory.md (appendix P) agree: κ = 1.025 (15 k_B/(4m)) η/1.016.
  for (double T : {0.5, 2.0})
    for (double m : {1.0, 3.0})
      for (double d : {1.0, 0.7}) {
        const double eta = hard_sphere_viscosity(T, m, d, 1.3);
        EXPECT_NEAR(hard_sphere_conductivity(T, m, d, 1.3), 1.025 * (15.0 * 1.3 / (4.0 * m)) * eta / 1.016, 1e-13);
      }
  EXPECT_NEAR(hard_sphere_viscosity(4.0, 1.0, 1.0) / hard_sphere_viscosity(1.0, 1.0, 1.0), 2.0, 1e-14);  // ∝ √T
  EXPECT_NEAR(hard_sphere_viscosity(1.0, 4.0, 1.0) / hard_sphere_viscosity(1.0, 1.0, 1.0), 2.0, 1e-14);  // ∝ √m
  EXPECT_NEAR(hard_sphere_viscosity(1.0, 1.0, 2.0) / hard_sphere_viscosity(1.0, 1.0, 1.0), 0.25, 1e-14);  // ∝ 1/d²
  const LinearizedGas hs = hard_sphere_gas(0.3, 1.0, 1.0, 1.0);
  EXPECT_EQ(hs.eta, hard_sphere_viscosity(1.0, 1.0, 1.0));
  EXPECT_EQ(hs.zeta, 0.0);
  // Prandtl number c_p η/κ = (2/3)(1.016/1.025).
  EXPECT_NEAR(hs.cp() * hs.eta / hs.kappa, (2.0 / 3.0) * 1.016 / 1.025, 1e-14);
}
