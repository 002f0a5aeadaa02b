// Deterministic regression tests of the staggered LLNS scheme (docs/theory.md
// §4, noise off): linear shear and sound waves against the continuum theory of
// docs/theory.md §P2.5 and against the exact linear theory of the discretisation
// (every difference has the symbol g = 2i sin(kΔx/2)/Δx when each variable's
// Fourier phase is taken at its own position: ρ, E at cell centres, j_d on the
// low d-faces; RK3), the observed orders of convergence in space (2: centred
// second-order staggered differences) and time (3), and diagonal shear waves in
// 2D and 3D (the edge stresses with two active directions). Every criterion is
// also applied to a deliberately broken run (η × 1.1, κ × 1.1, a heavier gas, a
// non-transverse wave) that must fail it.
//
// All runs are serial, periodic, ρ0 = 1, T0 = 1, m = 1, k_B = 1 (reduced units),
// constant transport coefficients; the initial waves are set with each variable
// at its own position.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/llns/gas.hpp"
#include "fluctus/llns/staggered_rk3.hpp"

using namespace fluctus;

namespace {

using Complex = std::complex<double>;
constexpr double kPi = std::numbers::pi;
constexpr double kGamma = llns::IdealGas::kGamma;
const double kSoundSpeed = std::sqrt(kGamma);  // c_s at T0 = 1, m = 1

llns::LlnsParams deterministic(double eta, double kappa, double mass = 1.0) {
  llns::LlnsParams p;
  p.gas.mass = mass;
  p.gas.hard_sphere = false;
  p.gas.eta0 = eta;
  p.gas.kappa0 = kappa;
  p.noise = false;
  return p;
}

/// One staggered solver on a fully periodic box, with its state.
class WaveRun {
 public:
  WaveRun(std::array<int, 3> cells, std::array<double, 3> length, const llns::LlnsParams& params)
      : grid_(cells, length),
        dec_(grid_, core::Comm::world(), {true, true, true}),
        solver_(dec_, params),
        U_(solver_.make_state()) {}

  /// ρ = 1 + δρ(x_c), j_d = δj_d(x_f,d) (at the face position along active d),
  /// E = ρ c_v T + ½ρ|v|² with T = 1 + δT(x_c), v the cell-centre velocity.
  /// `wave(x, out)` gives (δρ, δj_x, δj_y, δj_z, δT) at position x (length units).
  template <class Wave>
  void set_state(Wave&& wave) {
    const core::Box& b = dec_.local_box();
    const double cv = solver_.params().gas.cv();
    for (int k = 0; k < b.n[2]; ++k)
      for (int j = 0; j < b.n[1]; ++j)
        for (int i = 0; i < b.n[0]; ++i) {
          const std::array<int, 3> I{b.lo[0] + i, b.lo[1] + j, b.lo[2] + k};
          std::array<double, 3> xc{};
          for (int d = 0; d < 3; ++d) xc[d] = (I[d] + 0.5) * grid_.dx(d);
          std::array<double, 5> w{};
          wave(xc, w);
          double v2 = 0;
          for (int a = 0; a < 3; ++a) {
            std::array<double, 5> wf{};
            std::array<double, 3> xf = xc;
            if (grid_.active(a)) xf[a] -= 0.5 * grid_.dx(a);
            wave(xf, wf);
            U_(llns::kJx + a, i, j, k) = wf[1 + a];
            v2 += w[1 + a] * w[1 + a];
          }
          const double rho = 1.0 + w[0];
          U_(llns::kRho, i, j, k) = rho;
          U_(llns::kEnergy, i, j, k) = rho * cv * (1.0 + w[4]) + 0.5 * v2 / rho;
        }
  }
  void step(double dt) { solver_.advance(U_, dt, step_++); }

  [[nodiscard]] const core::Grid& grid() const { return grid_; }
  [[nodiscard]] const core::Decomposition& dec() const { return dec_; }
  [[nodiscard]] llns::StaggeredRK3& solver() { return solver_; }
  [[nodiscard]] core::Field& U() { return U_; }

 private:
  core::Grid grid_;
  core::Decomposition dec_;
  llns::StaggeredRK3 solver_;
  core::Field U_;
  std::int64_t step_ = 0;
};

/// ĉ = (2/N) Σ q e^{−ik·x}: the complex amplitude of q = Re[a e^{ik·x}] with x
/// the cell centres, shifted by −Δx_d/2 along d = `face` (a face variable; −1: cells).
template <class Value>
Complex mode_amplitude(const core::Decomposition& dec, std::array<int, 3> mode, int face, Value&& q) {
  const core::Grid& g = dec.grid();
  const core::Box& b = dec.local_box();
  std::vector<double> s(2, 0.0);
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i) {
        const std::array<int, 3> I{b.lo[0] + i, b.lo[1] + j, b.lo[2] + k};
        double phase = 0;
        for (int d = 0; d < 3; ++d)
          phase += 2 * kPi * mode[d] * (I[d] + (d == face && g.active(d) ? 0.0 : 0.5)) / g.cells(d);
        const double v = q(i, j, k);
        s[0] += v * std::cos(phase);
        s[1] -= v * std::sin(phase);
      }
  dec.comm().sum_in_place(s);
  return 2.0 / static_cast<double>(g.num_cells()) * Complex(s[0], s[1]);
}

double slope(const std::vector<double>& t, const std::vector<double>& y) {
  const double n = static_cast<double>(t.size());
  double st = 0, sy = 0, stt = 0, sty = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    st += t[i];
    sy += y[i];
    stt += t[i] * t[i];
    sty += t[i] * y[i];
  }
  return (n * sty - st * sy) / (n * stt - st * st);
}

struct DampedOscillation {
  double damping = 0;    ///< 1/time
  double frequency = 0;  ///< rad/time; > 0 for c ∝ e^{−iωt}
};

DampedOscillation fit(const std::vector<double>& t, const std::vector<Complex>& c) {
  std::vector<double> logabs, phase;
  double prev = 0;
  for (std::size_t n = 0; n < c.size(); ++n) {
    double a = std::arg(c[n]);
    if (n > 0) a += 2 * kPi * std::round((prev - a) / (2 * kPi));
    prev = a;
    logabs.push_back(std::log(std::abs(c[n])));
    phase.push_back(a);
  }
  return {-slope(t, logabs), -slope(t, phase)};
}

Complex rk3_amplification(Complex z) { return 1.0 + z + z * z / 2.0 + z * z * z / 6.0; }
double rk3_decay_rate(double r, double dt) { return -std::log(rk3_amplification(-r * dt).real()) / dt; }

/// −Σ_d g_d² = Σ_d (4/Δx_d²) sin²(k_dΔx_d/2) (1/length²).
double laplacian_symbol(const core::Grid& g, std::array<int, 3> mode) {
  double s = 0;
  for (int d = 0; d < 3; ++d) {
    if (!g.active(d)) continue;
    const double kd = 2 * kPi * mode[d] / g.length(d), dx = g.dx(d);
    s += 4.0 / (dx * dx) * std::pow(std::sin(kd * dx / 2), 2);
  }
  return s;
}

double continuum_k2(const core::Grid& g, std::array<int, 3> mode) {
  double s = 0;
  for (int d = 0; d < 3; ++d) s += std::pow(2 * kPi * mode[d] / g.length(d), 2);
  return s;
}

bool within(double measured, double expected, double tol) { return std::abs(measured / expected - 1.0) < tol; }

std::vector<double> observed_orders(const std::vector<double>& e) {
  std::vector<double> p;
  for (std::size_t n = 0; n + 1 < e.size(); ++n) p.push_back(std::log2(e[n] / e[n + 1]));
  return p;
}

std::string join(const std::vector<double>& v, const char* fmt) {
  std::string s;
  char buf[64];
  for (double x : v) {
    std::snprintf(buf, sizeof buf, fmt, x);
    s += (s.empty() ? "" : ", ") + std::string(buf);
  }
  return s;
}

/// δj_y = A cos(kx) (a shear wave along x), nothing else.
auto shear_wave(double A, double L) {
  return [A, L](const std::array<double, 3>& x, std::array<double, 5>& w) {
    w = {0, 0, A * std::cos(2 * kPi * x[0] / L), 0, 0};
  };
}

/// Right-running adiabatic sound wave along x: δρ = A cos, δj_x = A c_s cos, δT = (γ − 1) A cos.
auto sound_wave(double A, double L) {
  return [A, L](const std::array<double, 3>& x, std::array<double, 5>& w) {
    const double c = A * std::cos(2 * kPi * x[0] / L);
    w = {c, kSoundSpeed * c, 0, 0, (kGamma - 1) * c};
  };
}

// ---------------------------------------------------------------------------
// 1a. Shear wave along x (j_y is cell-centred in x; σ_xy on the x-faces).

constexpr int kShearCells = 64;
constexpr double kShearNu = 0.5;

struct ShearResult {
  double rate = 0, dt = 0, discrete = 0;
};

ShearResult measure_shear_1d(double eta) {
  const double L = kShearCells;
  WaveRun run({kShearCells, 1, 1}, {L, 1.0, 1.0}, deterministic(eta, 1.0));
  run.set_state(shear_wave(1e-6, L));
  ShearResult r;
  r.dt = run.solver().stable_dt(run.U(), 0.5);
  const std::array<int, 3> mode{1, 0, 0};
  const int steps = static_cast<int>(2.0 / (kShearNu * continuum_k2(run.grid(), mode)) / r.dt);
  std::vector<double> t;
  std::vector<Complex> c;
  const core::Field& U = run.U();
  for (int n = 0; n <= steps; ++n) {
    if (n % 10 == 0) {
      t.push_back(n * r.dt);
      c.push_back(mode_amplitude(run.dec(), mode, -1, [&](int i, int j, int k) { return U(llns::kJy, i, j, k); }));
    }
    if (n < steps) run.step(r.dt);
  }
  r.rate = fit(t, c).damping;
  r.discrete = rk3_decay_rate(eta * laplacian_symbol(run.grid(), mode), r.dt);
  return r;
}

TEST(LlnsStaggeredDeterministic, ShearWaveDecays1D) {
  const core::Grid g({kShearCells, 1, 1}, {double(kShearCells), 1.0, 1.0});
  const double continuum = kShearNu * continuum_k2(g, {1, 0, 0});
  const ShearResult ok = measure_shear_1d(kShearNu);
  const ShearResult broken = measure_shear_1d(1.1 * kShearNu);
  std::printf("staggered shear 1D: dt %.4g, rate %.10g, nu k^2 %.10g (rel %+.3e), time-discrete theory %.10g "
              "(rel %+.3e); eta x1.1: rel %+.3e\n",
              ok.dt, ok.rate, continuum, ok.rate / continuum - 1, ok.discrete, ok.rate / ok.discrete - 1,
              broken.rate / continuum - 1);
  EXPECT_TRUE(within(ok.rate, continuum, 0.01)) << ok.rate << " vs " << continuum;
  EXPECT_TRUE(within(ok.rate, ok.discrete, 1e-7)) << ok.rate << " vs " << ok.discrete;
  EXPECT_FALSE(within(broken.rate, continuum, 0.01)) << broken.rate;
  EXPECT_FALSE(within(broken.rate, ok.discrete, 1e-7)) << broken.rate;
}

// ---------------------------------------------------------------------------
// 1b. Sound wave along x: ε = Γk/c_s = 0.01, κ = 3.75 η, Δt = 0.25 Δx/c_s.

constexpr int kSoundCells = 64;
const double kSoundK = 2 * kPi / kSoundCells;
const double kSoundGamma = 0.01 * kSoundSpeed / kSoundK;
const double kSoundEta = kSoundGamma / (0.5 * (4.0 / 3.0 + (kGamma - 1) * 3.75 / 2.5));
const double kSoundKappa = 3.75 * kSoundEta;

double sound_attenuation(double eta, double kappa) { return 0.5 * (4.0 / 3.0 * eta + (kGamma - 1) * kappa / 2.5); }

/// The linearised 1D staggered scheme (docs/theory.md §4) for (δρ, δj_x, δE) of
/// a mode e^{ikx}, each at its own position: every difference is g = 2i sin(kΔx/2)/Δx.
Eigen::Matrix3cd sound_generator(double k, double dx, double eta, double kappa) {
  const Complex g(0, 2 * std::sin(k * dx / 2) / dx);
  const double rho0 = 1, T0 = 1, cv = 1.5, e0 = cv * T0, h0 = e0 + T0;
  const Complex lap = g * g;
  Eigen::Matrix3cd L;
  L << 0.0, -g, 0.0,                                                       //
      0.0, 4.0 / 3.0 * eta * lap / rho0, -g * (kGamma - 1),                 //
      -kappa * lap * e0 / (rho0 * cv), -g * h0, kappa * lap / (rho0 * cv);  //
  return L;
}

Eigen::Matrix3cd rk3_step(const Eigen::Matrix3cd& L, double dt) {
  const Eigen::Matrix3cd Z = dt * L, I = Eigen::Matrix3cd::Identity();
  return I + Z + Z * Z / 2.0 + Z * Z * Z / 6.0;
}

struct SoundResult {
  DampedOscillation density, eigenmode, discrete;
};

SoundResult measure_sound_1d(double eta, double kappa, double mass) {
  const double L = kSoundCells;
  WaveRun run({kSoundCells, 1, 1}, {L, 1.0, 1.0}, deterministic(eta, kappa, mass));
  run.set_state(sound_wave(1e-6, L));
  const double dt = 0.25 / kSoundSpeed;
  const double damping = sound_attenuation(kSoundEta, kSoundKappa) * kSoundK * kSoundK;
  const int steps = static_cast<int>(2.0 / damping / dt);
  const Eigen::Matrix3cd R = rk3_step(sound_generator(kSoundK, 1.0, kSoundEta, kSoundKappa), dt);
  Eigen::ComplexEigenSolver<Eigen::Matrix3cd> es(R);
  const Eigen::Matrix3cd left = es.eigenvectors().inverse();
  int fwd = 0;
  for (int m = 1; m < 3; ++m)
    if (std::arg(es.eigenvalues()(m)) < std::arg(es.eigenvalues()(fwd))) fwd = m;
  const Complex mu = es.eigenvalues()(fwd);
  const core::Field& U = run.U();
  const double E0 = 1.5;
  std::vector<double> t;
  std::vector<Complex> rho_hat, eig_hat;
  const std::array<int, 3> m{1, 0, 0};
  for (int n = 0; n <= steps; ++n) {
    if (n % 5 == 0) {
      const Complex r = mode_amplitude(run.dec(), m, -1, [&](int i, int j, int k) { return U(llns::kRho, i, j, k) - 1.0; });
      const Complex jx = mode_amplitude(run.dec(), m, 0, [&](int i, int j, int k) { return U(llns::kJx, i, j, k); });
      const Complex E =
          mode_amplitude(run.dec(), m, -1, [&](int i, int j, int k) { return U(llns::kEnergy, i, j, k) - E0; });
      t.push_back(n * dt);
      rho_hat.push_back(r);
      eig_hat.push_back(left(fwd, 0) * r + left(fwd, 1) * jx + left(fwd, 2) * E);
    }
    if (n < steps) run.step(dt);
  }
  SoundResult s;
  s.density = fit(t, rho_hat);
  s.eigenmode = fit(t, eig_hat);
  s.discrete = {-std::log(std::abs(mu)) / dt, -std::arg(mu) / dt};
  return s;
}

TEST(LlnsStaggeredDeterministic, SoundWaveFrequencyAndDamping1D) {
  const double omega = kSoundSpeed * kSoundK;
  const double damping = sound_attenuation(kSoundEta, kSoundKappa) * kSoundK * kSoundK;
  const SoundResult ok = measure_sound_1d(kSoundEta, kSoundKappa, 1.0);
  std::printf("staggered sound 1D: density fit: omega %.10g vs c_s k %.10g (rel %+.3e), damping %.10g vs Gamma k^2 "
              "%.10g (rel %+.3e)\n",
              ok.density.frequency, omega, ok.density.frequency / omega - 1, ok.density.damping, damping,
              ok.density.damping / damping - 1);
  std::printf("staggered sound 1D: eigenmode fit vs time-discrete theory: omega rel %+.3e, damping rel %+.3e "
              "(theory vs continuum: omega %+.3e, damping %+.3e)\n",
              ok.eigenmode.frequency / ok.discrete.frequency - 1, ok.eigenmode.damping / ok.discrete.damping - 1,
              ok.discrete.frequency / omega - 1, ok.discrete.damping / damping - 1);
  EXPECT_TRUE(within(ok.density.frequency, omega, 0.01));
  EXPECT_TRUE(within(ok.density.damping, damping, 0.01));
  EXPECT_TRUE(within(ok.eigenmode.frequency, ok.discrete.frequency, 1e-8));
  EXPECT_TRUE(within(ok.eigenmode.damping, ok.discrete.damping, 1e-6));
  const SoundResult eta = measure_sound_1d(1.1 * kSoundEta, kSoundKappa, 1.0);
  const SoundResult kap = measure_sound_1d(kSoundEta, 1.1 * kSoundKappa, 1.0);
  const SoundResult heavy = measure_sound_1d(kSoundEta, kSoundKappa, 1.1);
  std::printf("staggered sound 1D broken: eta x1.1 damping rel %+.3e; kappa x1.1 damping rel %+.3e; m x1.1 omega "
              "rel %+.3e\n",
              eta.density.damping / damping - 1, kap.density.damping / damping - 1,
              heavy.density.frequency / omega - 1);
  EXPECT_FALSE(within(eta.density.damping, damping, 0.01));
  EXPECT_FALSE(within(kap.density.damping, damping, 0.01));
  EXPECT_FALSE(within(heavy.density.frequency, omega, 0.01));
  EXPECT_FALSE(within(eta.eigenmode.damping, ok.discrete.damping, 1e-6));
  EXPECT_FALSE(within(kap.eigenmode.damping, ok.discrete.damping, 1e-6));
  EXPECT_FALSE(within(heavy.eigenmode.frequency, ok.discrete.frequency, 1e-8));
}

// ---------------------------------------------------------------------------
// 1c. Observed orders of convergence.

// Spatial, viscous: shear wave (L = 64, ν = 0.5), N = 16..128, up to T = 1/(νk²),
// Δt ∝ Δx² so the RK3 error is negligible.
double shear_amplitude_error(int N, double eta) {
  const double L = 64, dx = L / N, dx0 = L / 16;
  WaveRun run({N, 1, 1}, {L, 1.0, 1.0}, deterministic(eta, 1.0));
  run.set_state(shear_wave(1e-6, L));
  const std::array<int, 3> mode{1, 0, 0};
  const double k2 = continuum_k2(run.grid(), mode), T = 1.0 / (kShearNu * k2);
  const int steps = static_cast<int>(std::ceil(T / (0.4 * dx0 / kSoundSpeed * std::pow(dx / dx0, 2))));
  const double dt = T / steps;
  const core::Field& U = run.U();
  auto amp = [&] { return mode_amplitude(run.dec(), mode, -1, [&](int i, int j, int k) { return U(llns::kJy, i, j, k); }); };
  const Complex a0 = amp();
  for (int n = 0; n < steps; ++n) run.step(dt);
  return std::abs(amp() / a0 / std::exp(-kShearNu * k2 * T) - 1.0);
}

// Spatial, inviscid: a sound wave (η = κ = 0, amplitude 1e-5) over one period on
// N = 16..128 cells, Δt ∝ Δx² (CFL 0.2 at N = 16). Error |ρ̂(T)/ρ̂(0) − 1|.
double sound_phase_error(int N, double mass) {
  const double L = 64, dx = L / N, dx0 = L / 16;
  WaveRun run({N, 1, 1}, {L, 1.0, 1.0}, deterministic(0.0, 0.0, mass));
  run.set_state(sound_wave(1e-5, L));
  const double T = L / kSoundSpeed;
  const int steps = static_cast<int>(std::ceil(T / (0.2 * dx / kSoundSpeed * (dx / dx0))));
  const double dt = T / steps;
  const core::Field& U = run.U();
  const std::array<int, 3> mode{1, 0, 0};
  auto amp = [&] {
    return mode_amplitude(run.dec(), mode, -1, [&](int i, int j, int k) { return U(llns::kRho, i, j, k) - 1.0; });
  };
  const Complex a0 = amp();
  for (int n = 0; n < steps; ++n) run.step(dt);
  return std::abs(amp() / a0 - 1.0);
}

TEST(LlnsStaggeredDeterministic, SpatialOrderViscous) {
  std::vector<double> e, broken;
  for (int N : {16, 32, 64, 128}) e.push_back(shear_amplitude_error(N, kShearNu));
  const std::vector<double> p = observed_orders(e);
  std::printf("staggered spatial order, viscous (shear, N = 16..128): errors %s; orders %s\n",
              join(e, "%.3e").c_str(), join(p, "%.3f").c_str());
  for (double q : p) EXPECT_NEAR(q, 2.0, 0.3);
  for (int N : {16, 32, 64}) broken.push_back(shear_amplitude_error(N, 1.1 * kShearNu));
  const std::vector<double> pb = observed_orders(broken);
  std::printf("staggered spatial order, viscous, eta x1.1: orders %s\n", join(pb, "%.3f").c_str());
  for (double q : pb) EXPECT_FALSE(std::abs(q - 2.0) < 0.3) << q;
}

TEST(LlnsStaggeredDeterministic, SpatialOrderInviscid) {
  std::vector<double> e, broken;
  for (int N : {16, 32, 64, 128}) e.push_back(sound_phase_error(N, 1.0));
  const std::vector<double> p = observed_orders(e);
  std::printf("staggered spatial order, inviscid (sound, N = 16..128): errors %s; orders %s\n",
              join(e, "%.3e").c_str(), join(p, "%.3f").c_str());
  for (double q : p) EXPECT_NEAR(q, 2.0, 0.3);
  for (int N : {16, 32, 64}) broken.push_back(sound_phase_error(N, 1.01));
  const std::vector<double> pb = observed_orders(broken);
  std::printf("staggered spatial order, inviscid, m x1.01: orders %s\n", join(pb, "%.3f").c_str());
  for (double q : pb) EXPECT_FALSE(std::abs(q - 2.0) < 0.3) << q;
}

// Temporal: a nonlinear sound wave (amplitude 1e-2, η = 0.05, κ = 0.2) on 32
// cells over one period, n = 60..480 steps, against a reference of 3840 steps.
// Error: max over cells of |ρ − ρ_ref|/amplitude.
std::vector<double> density_after(int steps, double eta, double kappa) {
  const int N = 32;
  WaveRun run({N, 1, 1}, {double(N), 1.0, 1.0}, deterministic(eta, kappa));
  run.set_state(sound_wave(1e-2, N));
  const double dt = N / kSoundSpeed / steps;
  for (int n = 0; n < steps; ++n) run.step(dt);
  std::vector<double> rho;
  run.U().copy_owned(llns::kRho, rho);
  return rho;
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

TEST(LlnsStaggeredDeterministic, TemporalOrder) {
  const std::vector<double> ref = density_after(3840, 0.05, 0.2);
  std::vector<double> e;
  for (int n : {60, 120, 240, 480}) e.push_back(max_difference(density_after(n, 0.05, 0.2), ref) / 1e-2);
  const std::vector<double> p = observed_orders(e);
  std::printf("staggered temporal order (nonlinear sound, n = 60..480 vs 3840): errors %s; orders %s\n",
              join(e, "%.3e").c_str(), join(p, "%.3f").c_str());
  for (double q : p) EXPECT_NEAR(q, 3.0, 0.3);
  const std::vector<double> wrong = density_after(3840, 0.055, 0.2);
  std::vector<double> eb;
  for (int n : {60, 120, 240}) eb.push_back(max_difference(density_after(n, 0.05, 0.2), wrong) / 1e-2);
  const std::vector<double> pb = observed_orders(eb);
  std::printf("staggered temporal order vs a reference with eta x1.1: orders %s\n", join(pb, "%.3f").c_str());
  for (double q : pb) EXPECT_FALSE(std::abs(q - 3.0) < 0.3) << q;
}

// ---------------------------------------------------------------------------
// 1d. Diagonal shear waves in 2D and 3D: the velocity ê ⊥ (g_x, g_y, g_z) is
// discretely divergence-free and decays at η Σ_d |g_d|² exactly.

struct DiagonalResult {
  double rate = 0, discrete = 0, time_discrete = 0, leakage = 0;
};

DiagonalResult measure_diagonal(std::array<int, 3> cells, std::array<int, 3> mode, std::array<double, 3> e,
                                double eta) {
  const std::array<double, 3> length{double(cells[0]), double(cells[1]), double(cells[2])};
  WaveRun run(cells, length, deterministic(eta, 1.0));
  const double A = 1e-6 * kSoundSpeed;
  run.set_state([&](const std::array<double, 3>& x, std::array<double, 5>& w) {
    double phase = 0;
    for (int d = 0; d < 3; ++d) phase += 2 * kPi * mode[d] * x[d] / length[d];
    const double f = A * std::cos(phase);
    w = {0, f * e[0], f * e[1], f * e[2], 0};
  });
  std::array<double, 3> khat{};
  double kn = 0;
  for (int d = 0; d < 3; ++d) kn += mode[d] * mode[d];
  for (int d = 0; d < 3; ++d) khat[d] = mode[d] / std::sqrt(kn);
  const std::array<double, 3> shear = [&] {
    double ek = 0, n2 = 0;
    std::array<double, 3> s{};
    for (int d = 0; d < 3; ++d) ek += e[d] * khat[d];
    for (int d = 0; d < 3; ++d) s[d] = e[d] - ek * khat[d], n2 += s[d] * s[d];
    for (double& x : s) x /= std::sqrt(n2);
    return s;
  }();
  const double dt = run.solver().stable_dt(run.U(), 0.5);
  const double lap = laplacian_symbol(run.grid(), mode);
  const int steps = static_cast<int>(2.0 / (kShearNu * lap) / dt);
  const core::Field& U = run.U();
  // Σ_a a_a ĵ_a with each ĵ_a at its own faces.
  auto along = [&](const std::array<double, 3>& a) {
    Complex s = 0;
    for (int c = 0; c < 3; ++c)
      s += a[c] * mode_amplitude(run.dec(), mode, c, [&](int i, int j, int k) { return U(llns::kJx + c, i, j, k); });
    return s;
  };
  std::vector<double> t;
  std::vector<Complex> c;
  DiagonalResult r;
  const double a0 = std::abs(along(shear));
  for (int n = 0; n <= steps; ++n) {
    if (n % 2 == 0) {
      t.push_back(n * dt);
      r.leakage = std::max(r.leakage, std::abs(along(khat)) / a0);
      c.push_back(along(shear));
    }
    if (n < steps) run.step(dt);
  }
  r.rate = fit(t, c).damping;
  r.discrete = kShearNu * lap;
  r.time_discrete = rk3_decay_rate(eta * lap, dt);
  std::printf("  staggered %dD mode (%d,%d,%d): dt %.4g, %d steps, rate %.10g, discrete %.10g (rel %+.3e), "
              "time-discrete (rel %+.3e), continuum nu|k|^2 (rel %+.3e), longitudinal leakage %.2e\n",
              run.grid().dimension(), mode[0], mode[1], mode[2], dt, steps, r.rate, r.discrete,
              r.rate / r.discrete - 1, r.rate / r.time_discrete - 1,
              r.rate / (kShearNu * continuum_k2(run.grid(), mode)) - 1, r.leakage);
  return r;
}

void check_diagonal(std::array<int, 3> cells, std::array<int, 3> mode, std::array<double, 3> transverse,
                    std::array<double, 3> not_transverse) {
  const DiagonalResult ok = measure_diagonal(cells, mode, transverse, kShearNu);
  EXPECT_TRUE(within(ok.rate, ok.discrete, 0.01));
  EXPECT_TRUE(within(ok.rate, ok.time_discrete, 1e-7));
  EXPECT_LT(ok.leakage, 1e-6);
  const DiagonalResult fast = measure_diagonal(cells, mode, transverse, 1.1 * kShearNu);
  EXPECT_FALSE(within(fast.rate, ok.discrete, 0.01));
  EXPECT_FALSE(within(fast.rate, ok.time_discrete, 1e-7));
  const DiagonalResult mixed = measure_diagonal(cells, mode, not_transverse, kShearNu);
  EXPECT_FALSE(mixed.leakage < 1e-6) << mixed.leakage;
}

TEST(LlnsStaggeredDeterministic, DiagonalShearWave2D) {
  const double s = 1 / std::sqrt(2.0);
  check_diagonal({32, 32, 1}, {1, 1, 0}, {-s, s, 0}, {1, 0, 0});
}

TEST(LlnsStaggeredDeterministic, DiagonalShearWave3D) {
  const double s = 1 / std::sqrt(2.0);
  check_diagonal({16, 16, 16}, {1, 1, 1}, {s, -s, 0}, {1, 0, 0});
}

}  // namespace
