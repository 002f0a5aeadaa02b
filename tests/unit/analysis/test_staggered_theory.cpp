// Exact discrete equilibrium theory of the staggered LLNS scheme
// (analysis::StaggeredTheory, docs/theory.md §4): the mode symbols against a
// real-space evaluation of §4's face, cell and edge stencils, the exact
// discrete fluctuation-dissipation balance, the Δt → 0 limit at every k
// (Nyquist corner included) and its order, inactive directions, the
// dispersion relation against docs/theory.md §P2.5, and the broken variants.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <iostream>
#include <numbers>
#include <vector>

#include "fluctus/analysis/landau_placzek.hpp"
#include "fluctus/analysis/staggered_theory.hpp"
#include "fluctus/core/error.hpp"

using namespace fluctus;
using namespace fluctus::analysis;
using cplx = std::complex<double>;

namespace {

constexpr double kPi = std::numbers::pi;

// A reduced-unit gas with moderate transport (as the collocated tests).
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

// The Nyquist corner k_dΔx_d = π in every active direction.
Wavevector nyquist_corner(const SchemeParams& p) {
  Wavevector k{0.0, 0.0, 0.0};
  for (int d = 0; d < 3; ++d)
    if (p.active[d]) k[d] = kPi / p.dx[d];
  return k;
}

// Largest entry of |C − C0| relative to √(C0_ii C0_jj) (C0 diagonal positive).
double max_relative_deviation(const Matrix5c& C, const Matrix5c& C0) {
  double dev = 0.0;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      const double s = std::sqrt(C0(i, i).real() * C0(j, j).real());
      dev = std::max(dev, std::abs(C(i, j) - C0(i, j)) / s);
    }
  return dev;
}

// ---------------------------------------------------------------------------
// The staggered scheme of docs/theory.md §4 in real space, linearised about
// rest, on one Fourier mode with every value at its own position: cell n at
// x_n, j_d of index n on the low d-face x_n − (Δx_d/2)e_d, the (a, b)-edge of
// index n at x_n − (Δx_a/2)e_a − (Δx_b/2)e_b (shifts only along active
// directions). Fluxes and noises are written out as §4 lists them (cell
// diagonals, edge stresses, face heat fluxes), independently of the symbols.
class RealSpaceStencils {
 public:
  RealSpaceStencils(const LinearizedGas& gas, const SchemeParams& p, const Wavevector& k)
      : gas_(gas), p_(p), k_(k) {}

  using Vec5 = Eigen::Matrix<cplx, 5, 1>;
  using Idx = std::array<int, 3>;

  // L(k) column by column: the linearised RHS of every variable at index 0
  // divided by that variable's phase there, for a unit amplitude of variable c.
  [[nodiscard]] Matrix5c generator() const {
    Matrix5c L;
    for (int c = 0; c < 5; ++c) {
      amp_ = Vec5::Zero();
      amp_(c) = 1.0;
      Vec5 r;
      r(0) = mass_rhs();
      for (int a = 0; a < 3; ++a) r(1 + a) = momentum_rhs(a);
      r(4) = energy_rhs();
      L.col(c) = r;
    }
    return L;
  }

  // Σ over the independent unit noises of b b*, b the RHS at index 0 (over
  // the variable's phase) of one noise field W(x_loc) = e^{ik·x_loc}.
  [[nodiscard]] Matrix5c noise_covariance_rate() const {
    const double kT = gas_.k_B * gas_.T0;
    const std::vector<int> act = active_dirs();
    const double D = static_cast<double>(act.size());
    const double a_dev = std::sqrt(4.0 * kT * gas_.eta);
    const double a_tr = std::sqrt(2.0 * kT * (2.0 * gas_.eta * (1.0 - D / 3.0) + D * gas_.zeta));
    const double a_edge = std::sqrt(2.0 * kT * gas_.eta);
    const double a_heat = std::sqrt(2.0 * kT * gas_.kappa * gas_.T0);
    Matrix5c S = Matrix5c::Zero();
    const Idx o{0, 0, 0};
    // Diagonal: Σ_bb = a_dev (W_b − W̄) + a_tr W̄ in each cell, W_a = e^{ik·x_n}.
    for (int a : act) {
      Vec5 b = Vec5::Zero();
      for (int c : act) {
        const double coef = a_dev * ((a == c ? 1.0 : 0.0) - 1.0 / D) + a_tr / D;
        // dj_c/dt on face 0 += (Σ_cc(cell 0) − Σ_cc(cell −e_c))/Δx_c.
        b(1 + c) = coef * (phase(cell_pos(o)) - phase(cell_pos(shift(o, c, -1)))) / p_.dx[c] /
                   phase(face_pos(o, c));
      }
      S += b * b.adjoint();
    }
    // Edges (a, b) with an active direction: Σ_ab = Σ_ba = a_edge W_ab.
    for (const auto& e : std::array<std::array<int, 2>, 3>{{{0, 1}, {0, 2}, {1, 2}}}) {
      const int a = e[0], c = e[1];
      if (!p_.active[a] && !p_.active[c]) continue;
      Vec5 b = Vec5::Zero();
      // j_a: edges n + e_c and n across c; j_c: edges n + e_a and n across a.
      if (p_.active[c])
        b(1 + a) = a_edge * (phase(edge_pos(shift(o, c, 1), a, c)) - phase(edge_pos(o, a, c))) / p_.dx[c] /
                   phase(face_pos(o, a));
      if (p_.active[a])
        b(1 + c) = a_edge * (phase(edge_pos(shift(o, a, 1), a, c)) - phase(edge_pos(o, a, c))) / p_.dx[a] /
                   phase(face_pos(o, c));
      S += b * b.adjoint();
    }
    // Heat: one normal per active d-face, into E of the two cells.
    for (int d : act) {
      Vec5 b = Vec5::Zero();
      b(4) = a_heat * (phase(face_pos(shift(o, d, 1), d)) - phase(face_pos(o, d))) / p_.dx[d] / phase(cell_pos(o));
      S += b * b.adjoint();
    }
    return S;
  }

 private:
  [[nodiscard]] std::vector<int> active_dirs() const {
    std::vector<int> v;
    for (int d = 0; d < 3; ++d)
      if (p_.active[d]) v.push_back(d);
    return v;
  }
  static Idx shift(Idx n, int d, int by) {
    n[d] += by;
    return n;
  }
  [[nodiscard]] std::array<double, 3> cell_pos(const Idx& n) const {
    return {n[0] * p_.dx[0], n[1] * p_.dx[1], n[2] * p_.dx[2]};
  }
  [[nodiscard]] std::array<double, 3> face_pos(const Idx& n, int d) const {
    auto x = cell_pos(n);
    if (p_.active[d]) x[d] -= 0.5 * p_.dx[d];
    return x;
  }
  [[nodiscard]] std::array<double, 3> edge_pos(const Idx& n, int a, int b) const {
    auto x = cell_pos(n);
    for (int d : {a, b})
      if (p_.active[d]) x[d] -= 0.5 * p_.dx[d];
    return x;
  }
  [[nodiscard]] cplx phase(const std::array<double, 3>& x) const {
    double arg = 0.0;
    for (int d : active_dirs()) arg += k_[d] * x[d];
    return std::polar(1.0, arg);
  }
  // The linearised fields of the mode.
  [[nodiscard]] cplx rho(const Idx& n) const { return amp_(0) * phase(cell_pos(n)); }
  [[nodiscard]] cplx E(const Idx& n) const { return amp_(4) * phase(cell_pos(n)); }
  [[nodiscard]] cplx j(const Idx& n, int d) const { return amp_(1 + d) * phase(face_pos(n, d)); }
  [[nodiscard]] cplx v(const Idx& n, int d) const { return j(n, d) / gas_.rho0; }  // j_d/ρ_f
  [[nodiscard]] cplx T(const Idx& n) const { return (E(n) - gas_.e0() * rho(n)) / (gas_.rho0 * gas_.cv()); }
  [[nodiscard]] cplx P(const Idx& n) const { return (gas_.gamma() - 1.0) * E(n); }

  // Face-velocity difference along d at a location whose low neighbour is n − e_d.
  [[nodiscard]] cplx dv(const Idx& n, int a, int d) const {
    if (!p_.active[d]) return 0.0;
    return (v(n, a) - v(shift(n, d, -1), a)) / p_.dx[d];
  }
  // σ_aa in cell n: 2η ∂_a v_a + (ζ − 2η/3) ∇·v, ∂_a v_a = (v_a(n + e_a) − v_a(n))/Δx_a.
  [[nodiscard]] cplx sigma_diag(const Idx& n, int a) const {
    cplx div = 0.0;
    for (int d : active_dirs()) div += dv(shift(n, d, 1), d, d);
    return 2.0 * gas_.eta * dv(shift(n, a, 1), a, a) + (gas_.zeta - 2.0 * gas_.eta / 3.0) * div;
  }
  // σ_ab on the (a, b)-edge n: η (∂_b v_a + ∂_a v_b), across the edge.
  [[nodiscard]] cplx sigma_edge(const Idx& n, int a, int b) const {
    return gas_.eta * (dv(n, a, b) + dv(n, b, a));
  }

  [[nodiscard]] cplx mass_rhs() const {
    const Idx o{0, 0, 0};
    cplx r = 0.0;
    for (int d : active_dirs()) r -= (j(shift(o, d, 1), d) - j(o, d)) / p_.dx[d];
    return r / phase(cell_pos(o));
  }
  [[nodiscard]] cplx energy_rhs() const {
    const Idx o{0, 0, 0};
    cplx r = 0.0;
    for (int d : active_dirs()) {
      const Idx hi = shift(o, d, 1);
      // h_f j_d (h_f → h0), heat flux κ (T_n − T_{n−e_d})/Δx_d on the low d-face of n.
      const auto q = [&](const Idx& n) { return gas_.kappa * (T(n) - T(shift(n, d, -1))) / p_.dx[d]; };
      r -= gas_.h0() * (j(hi, d) - j(o, d)) / p_.dx[d];
      r += (q(hi) - q(o)) / p_.dx[d];
    }
    return r / phase(cell_pos(o));
  }
  [[nodiscard]] cplx momentum_rhs(int a) const {
    const Idx o{0, 0, 0};
    cplx r = 0.0;
    if (p_.active[a]) {  // F_aa = P − σ_aa at the cells o − e_a and o
      const Idx lo = shift(o, a, -1);
      r -= ((P(o) - sigma_diag(o, a)) - (P(lo) - sigma_diag(lo, a))) / p_.dx[a];
    }
    for (int b : active_dirs()) {  // F_ab = −σ_ab at the (a, b)-edges o and o + e_b
      if (b == a) continue;
      const int lo_dir = std::min(a, b), hi_dir = std::max(a, b);
      r += (sigma_edge(shift(o, b, 1), lo_dir, hi_dir) - sigma_edge(o, lo_dir, hi_dir)) / p_.dx[b];
    }
    return r / phase(face_pos(o, a));
  }

  LinearizedGas gas_;
  SchemeParams p_;
  Wavevector k_;
  mutable Vec5 amp_ = Vec5::Zero();
};

}  // namespace

TEST(StaggeredTheory, SymbolsMatchRealSpaceStencils) {
  const LinearizedGas gas = test_gas();
  for (int dim = 1; dim <= 3; ++dim) {
    const StaggeredTheory th(gas, scheme(dim, gas, 0.2));
    std::vector<Wavevector> ks{{0.37, -1.3, 2.1}, {kPi, 0.4, -0.9}, nyquist_corner(th.params()), {2.9, kPi / 0.8, 0.0}};
    for (const Wavevector& k : ks) {
      const RealSpaceStencils rs(gas, th.params(), k);
      const Matrix5c L = th.generator(k);
      EXPECT_LT((L - rs.generator()).norm(), 1e-12 * L.norm()) << "dim " << dim << " k " << k[0] << "," << k[1];
      const Matrix5c BB = th.noise_covariance_rate(k);
      EXPECT_LT((BB - rs.noise_covariance_rate()).norm(), 1e-12 * BB.norm()) << "dim " << dim;
      EXPECT_LT((th.hyperbolic_generator(k) + th.dissipative_generator(k) - L).norm(), 1e-15 * L.norm());
    }
  }
}

TEST(StaggeredTheory, NoiseIsMinusTwoKTTimesTheDissipativeOperatorExactly) {
  // Discrete FDB without interpolation: with the continuum covariance C0 of
  // (ρ, j, E), the Euler part is skew in the C0 metric, L_H C0 + C0 L_H* = 0,
  // L_D C0 is Hermitian, and B B* = −(L_D C0 + C0 L_D*) = −2 L_D C0; in the
  // momentum block that is 2k_BT0[η Σ|g_b|² δ_ab + (η/3 + ζ) g_a g_b*].
  const LinearizedGas gas = test_gas();
  const double kT = gas.k_B * gas.T0;
  for (int dim = 1; dim <= 3; ++dim) {
    const StaggeredTheory th(gas, scheme(dim, gas, 0.2));
    const Matrix5c C0 = th.continuum_conserved_covariance();
    double worst = 0.0;
    int checked = 0;
    for (const Wavevector& k : all_modes(th.params(), dim == 1 ? 16 : dim == 2 ? 6 : 4)) {
      if (th.mode_kind(k) == ModeKind::kZeroMode) continue;
      const Matrix5c LH = th.hyperbolic_generator(k), LD = th.dissipative_generator(k);
      const Matrix5c BB = th.noise_covariance_rate(k);
      const double scale = BB.norm();
      const Matrix5c skew = LH * C0 + C0 * LH.adjoint();
      const Matrix5c LDC = LD * C0;
      const Matrix5c fdb = BB + 2.0 * LDC;
      worst = std::max(worst, fdb.norm() / scale);
      EXPECT_LT(skew.norm(), 1e-14 * LH.norm() * C0.norm());
      EXPECT_LT((LDC - LDC.adjoint()).norm(), 1e-15 * scale);
      EXPECT_LT(fdb.norm(), 1e-14 * scale);
      const auto g = th.symbols(k);
      double g2 = 0.0;
      for (int d = 0; d < 3; ++d) g2 += std::norm(g[d]);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          const cplx expected = 2.0 * kT * ((a == b ? gas.eta * g2 : 0.0) + (gas.eta / 3.0 + gas.zeta) * g[a] * std::conj(g[b]));
          EXPECT_LT(std::abs(BB(1 + a, 1 + b) - expected), 1e-14 * scale);
        }
      EXPECT_NEAR(BB(4, 4).real(), 2.0 * kT * gas.kappa * gas.T0 * g2, 1e-14 * scale);
      ++checked;
    }
    std::cout << dim << "D: max |B B* + 2 L_D C0| / |B B*| over " << checked << " modes = " << worst << "\n";
    EXPECT_GT(checked, 6);
  }
  // The check can fail: noise ×√1.1 leaves a residual of 0.1 |B B*|.
  SchemeParams p = scheme(3, gas, 0.2);
  const StaggeredTheory good(gas, p);
  p.noise_scale = std::sqrt(1.1);
  const StaggeredTheory loud(gas, p);
  const Wavevector k{1.1, -0.4, 2.0};
  const Matrix5c BB = loud.noise_covariance_rate(k);
  const Matrix5c res = BB + 2.0 * good.dissipative_generator(k) * good.continuum_conserved_covariance();
  EXPECT_NEAR(res.norm() / BB.norm(), 0.1 / 1.1, 1e-12);
}

TEST(StaggeredTheory, SemiDiscreteEquilibriumIsTheContinuumAtEveryK) {
  const LinearizedGas gas = test_gas();
  for (int dim = 1; dim <= 3; ++dim) {
    const StaggeredTheory th(gas, scheme(dim, gas, 0.2));
    const Matrix5c C0 = th.continuum_primitive_covariance();
    double worst = 0.0;
    int checked = 0;
    for (const Wavevector& k : all_modes(th.params(), dim == 1 ? 16 : dim == 2 ? 6 : 4)) {
      const ModeKind kind = th.mode_kind(k);
      if (kind == ModeKind::kZeroMode) {
        EXPECT_THROW((void)th.semi_discrete_primitive_covariance(k), Error);
        continue;
      }
      ASSERT_EQ(kind, ModeKind::kStationary) << "no frozen density: at Nyquist g ≠ 0";
      worst = std::max(worst, max_relative_deviation(th.semi_discrete_primitive_covariance(k), C0));
      ++checked;
    }
    EXPECT_LT(worst, 1e-11) << "dim " << dim;
    EXPECT_EQ(checked, (dim == 1 ? 16 : dim == 2 ? 36 : 64) - 1);
  }
}

TEST(StaggeredTheory, TimeDiscreteCovarianceTendsToTheContinuumAtEveryKIncludingNyquist) {
  // (a) c_s Δt/Δx = 1e-3: the stationary C of the RK3 map is the continuum
  // one at every k of a 4^D box (the Nyquist corner included) to ~1e-6; the
  // error falls as a power of Δt (measured below, both weights).
  const LinearizedGas gas = test_gas();
  for (int dim = 1; dim <= 3; ++dim) {
    const StaggeredTheory th(gas, scheme(dim, gas, 1e-3));
    const Matrix5c C0 = th.continuum_primitive_covariance();
    double worst = 0.0;
    for (const Wavevector& k : all_modes(th.params(), 4)) {
      if (th.mode_kind(k) == ModeKind::kZeroMode) continue;
      worst = std::max(worst, max_relative_deviation(th.primitive_covariance(k), C0));
    }
    const double corner = max_relative_deviation(th.primitive_covariance(nyquist_corner(th.params())), C0);
    std::cout << dim << "D, c_s dt/dx = 1e-3: max |S - S_continuum|/S over all k " << worst << ", Nyquist corner "
              << corner << "\n";
    EXPECT_LT(worst, 1e-8);
    EXPECT_LT(corner, 1e-8);
  }
  // Order: the deviation at the 3D Nyquist corner and at a generic k for
  // c_s Δt/Δx = 0.1, 0.05, 0.025.
  for (const RK3Weights& w : {RK3Weights::donev(), RK3Weights::single_noise()}) {
    for (const Wavevector& k : {nyquist_corner(scheme(3, gas, 0.1)), Wavevector{kPi / 4, 0.3, -1.1}}) {
      double dev[3];
      const double cfl[3] = {0.1, 0.05, 0.025};
      for (int i = 0; i < 3; ++i) {
        const StaggeredTheory th(gas, scheme(3, gas, cfl[i], w));
        dev[i] = max_relative_deviation(th.primitive_covariance(k), th.continuum_primitive_covariance());
      }
      const double p1 = std::log2(dev[0] / dev[1]), p2 = std::log2(dev[1] / dev[2]);
      std::cout << "3D weights (" << w.w1 << "," << w.w2 << "," << w.w3 << ") k = (" << k[0] << "," << k[1] << ","
                << k[2] << "): dev " << dev[0] << ", " << dev[1] << ", " << dev[2] << "; observed order " << p1
                << ", " << p2 << "\n";
      // Donev weights: third order; single noise: second order (as the collocated scheme).
      const double expected = w.w1 == 0.0 ? 2.0 : 3.0;
      EXPECT_NEAR(p2, expected, 0.25);
    }
  }
}

TEST(StaggeredTheory, InactiveDirectionsContributeNothing) {
  const LinearizedGas gas = test_gas();
  const StaggeredTheory th1(gas, scheme(1, gas, 0.2)), th2(gas, scheme(2, gas, 0.2)), th3(gas, scheme(3, gas, 0.2));
  EXPECT_EQ(th1.noise_count(), 4);  // W_x, edges (x,y), (x,z), heat
  EXPECT_EQ(th2.noise_count(), 7);
  EXPECT_EQ(th3.noise_count(), 9);  // 9 normals per cell per set in 3D (docs/theory.md §4)
  EXPECT_EQ(th3.noise_matrix({0.3, 0.2, 0.1}).cols(), 9);
  // A mode along x of the 3D scheme is the 1D scheme's mode: generator, noise
  // covariance and the finite-Δt covariance (the D-dependent diagonal noise
  // has the same covariance 2k_BT(4η/3 + ζ) for Σ_xx in both).
  for (double kx : {0.7, kPi}) {
    const Wavevector k{kx, 0.0, 0.0};
    EXPECT_LT((th1.generator(k) - th3.generator(k)).norm(), 1e-14);
    EXPECT_LT((th1.noise_covariance_rate(k) - th3.noise_covariance_rate(k)).norm(), 1e-14);
    EXPECT_LT((th1.conserved_covariance(k) - th3.conserved_covariance(k)).norm(), 1e-11);
    EXPECT_GT((th1.noise_matrix(k) * th1.noise_matrix(k).adjoint() - th3.noise_covariance_rate({kx, 0.5, 0.0})).norm(),
              1e-3);  // the transverse k matters in 3D
  }
  // A (k_x, k_y) mode of the 3D scheme is the 2D scheme's mode.
  const Wavevector kxy{1.3, -2.0, 0.0};
  EXPECT_LT((th2.generator(kxy) - th3.generator(kxy)).norm(), 1e-14);
  EXPECT_LT((th2.conserved_covariance(kxy) - th3.conserved_covariance(kxy)).norm(), 1e-11);
  // k components and Δx in inactive directions are ignored.
  EXPECT_LT((th1.generator({1.1, 0.0, 0.0}) - th1.generator({1.1, 5.0, -2.0})).norm(), 1e-15);
  SchemeParams p = scheme(1, gas, 0.2);
  p.dx[1] = 7.0;
  p.dx[2] = -1.0;  // not validated in an inactive direction
  const StaggeredTheory th1b(gas, p);
  EXPECT_LT((th1b.conserved_covariance({0.9, 0.0, 0.0}) - th1.conserved_covariance({0.9, 0.0, 0.0})).norm(), 1e-15);
  // In 1D the transverse momenta feel σ_xy, σ_xz on the x-faces: they decay at
  // exactly η|g_x|²/ρ0 and are in equilibrium at S_vv = k_BT0/ρ0.
  const Matrix5c L = th1.generator({0.9, 0.0, 0.0});
  const double g2 = std::norm(th1.symbols({0.9, 0.0, 0.0})[0]);
  EXPECT_NEAR(L(2, 2).real(), -gas.eta * g2 / gas.rho0, 1e-14);
  EXPECT_NEAR(L(3, 3).real(), -gas.eta * g2 / gas.rho0, 1e-14);
  EXPECT_NEAR(th1.semi_discrete_primitive_covariance({0.9, 0.0, 0.0})(2, 2).real(), gas.k_B * gas.T0 / gas.rho0, 1e-13);
}

TEST(StaggeredTheory, DispersionRelation) {
  const LinearizedGas gas = test_gas();
  const double cs = sound_speed(gas);
  // Inviscid: ω = c_s |g| exactly (ω² = (γ−1) h0 Σ|g_d|²), along an axis and a diagonal.
  LinearizedGas ideal = gas;
  ideal.eta = ideal.kappa = ideal.zeta = 0.0;
  const StaggeredTheory th_ideal(ideal, scheme(3, gas, 0.2));
  for (const Wavevector& k : {Wavevector{0.3, 0.0, 0.0}, Wavevector{1.7, -2.1, 0.4}, nyquist_corner(th_ideal.params())}) {
    const auto g = th_ideal.symbols(k);
    const double gn = std::sqrt(std::norm(g[0]) + std::norm(g[1]) + std::norm(g[2]));
    const ModeSpectrum s = th_ideal.semi_discrete_spectrum(k);
    EXPECT_NEAR(s.sound_frequency, cs * gn, 1e-12 * cs * gn);
    EXPECT_NEAR(s.sound_damping, 0.0, 1e-12);
  }
  // Viscous, small k along x (1D) and along a diagonal (3D): c_s k and Γk² for
  // sound, D_T k² (Rayleigh), and the shear modes at exactly η|g|²/ρ0 (any k:
  // a velocity with g·v = 0 is an eigenvector).
  for (int dim : {1, 3}) {
    const StaggeredTheory th(gas, scheme(dim, gas, 0.2));
    const double q = 0.02;
    const Wavevector k = dim == 1 ? Wavevector{q, 0.0, 0.0} : Wavevector{q / std::sqrt(3.0), q / std::sqrt(3.0), q / std::sqrt(3.0)};
    const ModeSpectrum s = th.semi_discrete_spectrum(k);
    std::cout << dim << "D |k| = " << q << ": omega/(c_s k) - 1 = " << s.sound_frequency / (cs * q) - 1
              << ", damping/(Gamma k^2) - 1 = " << s.sound_damping / brillouin_width(gas, q) - 1 << "\n";
    EXPECT_NEAR(s.sound_frequency / (cs * q), 1.0, 1e-4);
    EXPECT_NEAR(s.sound_damping / brillouin_width(gas, q), 1.0, 1e-3);
    EXPECT_NEAR(s.rates[4].imag(), -s.sound_frequency, 1e-12);
    const auto g = th.symbols(k);
    const double g2 = std::norm(g[0]) + std::norm(g[1]) + std::norm(g[2]);
    int shear = 0, thermal = 0;
    for (int i = 1; i < 4; ++i) {
      EXPECT_NEAR(s.rates[i].imag(), 0.0, 1e-12);
      const double rate = -s.rates[i].real();
      if (std::abs(rate - gas.eta * g2 / gas.rho0) < 1e-13) ++shear;
      else if (std::abs(rate / rayleigh_width(gas, q) - 1.0) < 1e-3) ++thermal;
    }
    EXPECT_EQ(shear, 2);
    EXPECT_EQ(thermal, 1);
    EXPECT_NEAR(gas.eta * g2 / gas.rho0 / shear_decay_rate(gas, q), 1.0, 1e-4);
  }
  // Shear rate exactly η|g|²/ρ0 at a large k too (3D, k = (2.5, -1.0, 0.8)).
  const StaggeredTheory th3(gas, scheme(3, gas, 0.2));
  const Wavevector kk{2.5, -1.0, 0.8};
  const auto g = th3.symbols(kk);
  const double g2 = std::norm(g[0]) + std::norm(g[1]) + std::norm(g[2]);
  const ModeSpectrum s = th3.semi_discrete_spectrum(kk);
  int shear = 0;
  for (const cplx& r : s.rates) shear += std::abs(r + gas.eta * g2 / gas.rho0) < 1e-12;
  EXPECT_EQ(shear, 2);
  // Time-discrete rates → semi-discrete ones as Δt → 0.
  const StaggeredTheory fine(gas, scheme(3, gas, 1e-4));
  const ModeSpectrum sf = fine.time_discrete_spectrum(kk), sc = fine.semi_discrete_spectrum(kk);
  for (int i = 0; i < 5; ++i) EXPECT_LT(std::abs(sf.rates[i] - sc.rates[i]), 1e-8);
}

TEST(StaggeredTheory, BrokenNoiseVariantsAreVisible) {
  // (e) noise ×√1.1 scales C by 1.1 exactly; the single-noise RK3 weights give
  // a different C at finite Δt (larger errors, except near the stability limit).
  const LinearizedGas gas = test_gas();
  SchemeParams p = scheme(3, gas, 0.5);
  const StaggeredTheory good(gas, p);
  p.noise_scale = std::sqrt(1.1);
  const StaggeredTheory loud(gas, p);
  p.noise_scale = 1.0;
  p.noise_on = false;
  const StaggeredTheory silent(gas, p);
  p.noise_on = true;
  p.weights = RK3Weights::single_noise();
  const StaggeredTheory single(gas, p);
  const Matrix5c C0 = good.continuum_primitive_covariance();
  for (const Wavevector& k : {Wavevector{0.4, 0.0, 0.0}, Wavevector{1.0, -0.7, 2.2}, nyquist_corner(p)}) {
    const Matrix5c C = good.primitive_covariance(k), Cl = loud.primitive_covariance(k);
    EXPECT_LT((Cl - 1.1 * C).norm(), 1e-13 * C.norm());
    EXPECT_LT(silent.primitive_covariance(k).norm(), 1e-30);
    const Matrix5c Cs = single.primitive_covariance(k);
    const double dev_good = max_relative_deviation(C, C0), dev_single = max_relative_deviation(Cs, C0);
    const double diff = max_relative_deviation(Cs, C);
    std::cout << "3D c_s dt/dx = 0.5, k = (" << k[0] << "," << k[1] << "," << k[2] << "): max |S/S0 - 1| donev "
              << dev_good << ", single noise " << dev_single << "; max |S_single - S_donev|/S0 " << diff << "\n";
    EXPECT_GT(diff, 2e-3);
  }
}

TEST(StaggeredTheory, ModeKindsAndErrors) {
  const LinearizedGas gas = test_gas();
  const StaggeredTheory th(gas, scheme(2, gas, 0.2));
  EXPECT_EQ(th.mode_kind({0.0, 0.0, 0.0}), ModeKind::kZeroMode);
  EXPECT_EQ(th.mode_kind({2.0 * kPi, 0.0, 0.0}), ModeKind::kZeroMode);
  EXPECT_EQ(th.mode_kind({kPi, 0.0, 0.0}), ModeKind::kStationary);  // collocated: frozen density
  EXPECT_EQ(th.mode_kind({kPi, kPi / 0.8, 0.0}), ModeKind::kStationary);
  EXPECT_THROW((void)th.conserved_covariance({0.0, 0.0, 0.0}), Error);
  EXPECT_THROW((void)th.dynamic_structure_factor({0.0, 0.0, 0.0}, {0.1}), Error);
  LinearizedGas inviscid = gas;
  inviscid.eta = 0.0;
  EXPECT_EQ(StaggeredTheory(inviscid, scheme(2, gas, 0.2)).mode_kind({0.5, 0.3, 0.0}), ModeKind::kNotStationary);
  EXPECT_EQ(StaggeredTheory(gas, scheme(2, gas, 3.0)).mode_kind({kPi, kPi / 0.8, 0.0}), ModeKind::kNotStationary);
  EXPECT_THROW((void)StaggeredTheory(gas, scheme(2, gas, 3.0)).primitive_covariance({kPi, kPi / 0.8, 0.0}), Error);
  SchemeParams p = scheme(2, gas, 0.2);
  p.dt = 0.0;
  EXPECT_THROW(StaggeredTheory(gas, p), Error);
  p = scheme(2, gas, 0.2);
  p.active = {false, false, false};
  EXPECT_THROW(StaggeredTheory(gas, p), Error);
  p = scheme(2, gas, 0.2);
  p.dx[1] = -1.0;
  EXPECT_THROW(StaggeredTheory(gas, p), Error);
  LinearizedGas bad = gas;
  bad.kappa = -1.0;
  EXPECT_THROW(StaggeredTheory(bad, scheme(2, gas, 0.2)), Error);
}

TEST(StaggeredTheory, DynamicStructureFactorIntegratesToTheStaticOne) {
  // Over the N frequencies of a length-N periodogram, (1/(Nτ)) Σ S(ω_m) = Σ_n C(nNτ)
  // = C + O(|R|^{Ns}): the static covariance, and the semi-discrete S(k, ω) at
  // small ωΔt is the time-discrete one to O(Δt²).
  const LinearizedGas gas = test_gas();
  const StaggeredTheory th(gas, scheme(2, gas, 0.2));
  const Wavevector k{1.2, kPi / 0.8, 0.0};  // the Nyquist y-plane
  const int s = 2, N = 4096;
  const double tau = s * th.params().dt;
  std::vector<double> omegas;
  for (int m = 0; m < N; ++m) omegas.push_back(2.0 * kPi * (m - N / 2) / (N * tau));
  const std::vector<Matrix5c> S = th.dynamic_structure_factor(k, omegas, s);
  Matrix5c sum = Matrix5c::Zero();
  for (const Matrix5c& x : S) sum += x;
  sum /= N * tau;
  const Matrix5c C = th.conserved_covariance(k);
  EXPECT_LT((sum - C).norm(), 1e-9 * C.norm());
  const StaggeredTheory fine(gas, scheme(2, gas, 1e-3));
  const double w = 0.3;
  const Matrix5c Sd = fine.dynamic_structure_factor(k, {w}, 1)[0], Sc = fine.semi_discrete_dynamic_structure_factor(k, w);
  EXPECT_LT((Sd - Sc).norm(), 1e-4 * Sc.norm());
}
