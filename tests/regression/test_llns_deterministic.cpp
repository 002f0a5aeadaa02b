// Deterministic regression tests of the collocated LLNS solver (noise off):
// linear shear and sound waves against the continuum theory of docs/theory.md §P2.5
// and against the exact linear theory of the discretisation of docs/theory.md
// §2–3 (compact Laplacian, fourth-order interpolated hyperbolic fluxes, RK3),
// the observed orders of convergence in space and time, and diagonal shear
// waves in 2D and 3D. Every criterion is also applied to a deliberately broken
// run (η × 1.1, κ × 1.1, a heavier gas, a non-transverse wave) that must fail it.
//
// All runs are serial, periodic, ρ0 = 1, T0 = 1, m = 1, k_B = 1 (reduced units),
// constant transport coefficients. A wave of amplitude 1e-6 (1e-5 for the
// inviscid order, 1e-2 for the temporal order) stays linear to ~1e-12 relative.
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
#include "fluctus/core/rng.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/llns/gas.hpp"
#include "fluctus/llns/initial_state.hpp"

using namespace fluctus;

namespace {

using Complex = std::complex<double>;
constexpr double kPi = std::numbers::pi;
constexpr double kGamma = llns::IdealGas::kGamma;
const double kSoundSpeed = std::sqrt(kGamma);  // c_s at T0 = 1, m = 1

llns::IdealGas constant_gas(double eta, double kappa, double mass = 1.0) {
  llns::IdealGas g;
  g.mass = mass;
  g.hard_sphere = false;
  g.eta0 = eta;
  g.kappa0 = kappa;
  return g;
}

llns::LlnsParams deterministic(const llns::IdealGas& gas) {
  llns::LlnsParams p;
  p.gas = gas;
  p.noise = false;
  return p;
}

/// One solver on a fully periodic box, with its state.
class WaveRun {
 public:
  WaveRun(std::array<int, 3> cells, std::array<double, 3> length, const llns::LlnsParams& params)
      : grid_(cells, length),
        dec_(grid_, core::Comm::world(), {true, true, true}),
        solver_(dec_, params),
        U_(solver_.make_state()) {}

  void initialise(const llns::ContinuumInit& init) {
    llns::initialise_state(U_, dec_, solver_.params().gas, init, core::Rng(1));
  }
  void step(double dt) { solver_.advance(U_, dt, step_++); }

  [[nodiscard]] const core::Grid& grid() const { return grid_; }
  [[nodiscard]] const core::Decomposition& dec() const { return dec_; }
  [[nodiscard]] llns::CollocatedRK3& solver() { return solver_; }
  [[nodiscard]] core::Field& U() { return U_; }

 private:
  core::Grid grid_;
  core::Decomposition dec_;
  llns::CollocatedRK3 solver_;
  core::Field U_;
  std::int64_t step_ = 0;
};

/// ĉ = (2/N) Σ_cells q(i,j,k) e^{−ik·x}: the complex amplitude a of q = Re[a e^{ik·x}]
/// for the discrete Fourier mode `mode` (x at cell centres).
template <class Value>
Complex mode_amplitude(const core::Decomposition& dec, std::array<int, 3> mode, Value&& q) {
  const core::Grid& g = dec.grid();
  const core::Box& b = dec.local_box();
  std::vector<double> s(2, 0.0);
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i) {
        const std::array<int, 3> I{b.lo[0] + i, b.lo[1] + j, b.lo[2] + k};
        double phase = 0;
        for (int d = 0; d < 3; ++d) phase += 2 * kPi * mode[d] * (I[d] + 0.5) / g.cells(d);
        const double v = q(i, j, k);
        s[0] += v * std::cos(phase);
        s[1] -= v * std::sin(phase);
      }
  dec.comm().sum_in_place(s);
  return 2.0 / static_cast<double>(g.num_cells()) * Complex(s[0], s[1]);
}

/// Least-squares slope of y(t).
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

/// A complex amplitude c(t) ≈ c0 e^{(−damping − i frequency) t}: log|c| and the
/// unwrapped arg c fitted by straight lines.
struct DampedOscillation {
  double damping = 0;    ///< 1/time
  double frequency = 0;  ///< rad/time; > 0 for a wave running towards +x (c ∝ e^{−iωt})
};

DampedOscillation fit(const std::vector<double>& t, const std::vector<Complex>& c) {
  std::vector<double> logabs, phase;
  double prev = 0;
  for (std::size_t n = 0; n < c.size(); ++n) {
    double a = std::arg(c[n]);
    if (n > 0) a += 2 * kPi * std::round((prev - a) / (2 * kPi));  // unwrap: samples are < π apart
    prev = a;
    logabs.push_back(std::log(std::abs(c[n])));
    phase.push_back(a);
  }
  return {-slope(t, logabs), -slope(t, phase)};
}

/// Runs `steps` steps of dt, sampling `sample()` every `every` steps (step 0 included).
template <class Sample>
void run_sampled(WaveRun& run, double dt, int steps, int every, std::vector<double>& t, std::vector<Complex>& c,
                 Sample&& sample) {
  for (int n = 0; n <= steps; ++n) {
    if (n % every == 0) {
      t.push_back(n * dt);
      c.push_back(sample());
    }
    if (n < steps) run.step(dt);
  }
}

/// Stability polynomial of the three-stage RK3: e^z + O(z⁴).
Complex rk3_amplification(Complex z) { return 1.0 + z + z * z / 2.0 + z * z * z / 6.0; }

/// Decay rate per unit time of a mode with semi-discrete rate −r (r > 0) under RK3 with step dt.
double rk3_decay_rate(double r, double dt) { return -std::log(rk3_amplification(-r * dt).real()) / dt; }

/// −(compact Laplacian symbol) Σ_d (4/Δx_d²) sin²(k_dΔx_d/2) (1/length²).
double compact_laplacian(const core::Grid& g, std::array<int, 3> mode) {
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

/// v_y = j_y/ρ of a cell.
double transverse_velocity(const core::Field& U, int i, int j, int k) {
  return U(llns::kJy, i, j, k) / U(llns::kRho, i, j, k);
}

/// |measured/expected − 1| < tol.
bool within(double measured, double expected, double tol) { return std::abs(measured / expected - 1.0) < tol; }

// ---------------------------------------------------------------------------
// 1a. Shear wave along x.

// 64 cells, Δx = 1, kΔx = 2π/64: the compact Laplacian differs from −k² by
// (kΔx)²/12 = 8.0e-4 relative, well inside the 1% band of the continuum check.
constexpr int kShearCells = 64;
constexpr double kShearNu = 0.5;  // ν = η/ρ0 (length²/time)

struct ShearResult {
  double rate = 0;      ///< measured decay rate of the v_y mode (1/time)
  double dt = 0;
  double discrete = 0;  ///< exact rate of the time-discrete scheme (1/time)
};

ShearResult measure_shear_1d(double eta_in_solver) {
  WaveRun run({kShearCells, 1, 1}, {double(kShearCells), 1.0, 1.0}, deterministic(constant_gas(eta_in_solver, 1.0)));
  llns::ContinuumInit init;
  init.kind = "shear_wave";
  init.amplitude = 1e-6;
  init.mode = {1, 0, 0};
  run.initialise(init);
  ShearResult r;
  r.dt = run.solver().stable_dt(run.U(), 0.5);
  const double k2 = continuum_k2(run.grid(), init.mode);
  const int steps = static_cast<int>(2.0 / (kShearNu * k2) / r.dt);  // two e-foldings
  std::vector<double> t;
  std::vector<Complex> c;
  const core::Field& U = run.U();
  run_sampled(run, r.dt, steps, 10, t, c, [&] {
    return mode_amplitude(run.dec(), init.mode, [&](int i, int j, int k) { return transverse_velocity(U, i, j, k); });
  });
  r.rate = fit(t, c).damping;
  r.discrete = rk3_decay_rate(eta_in_solver * compact_laplacian(run.grid(), init.mode), r.dt);
  return r;
}

TEST(LlnsDeterministic, ShearWaveDecays1D) {
  const core::Grid g({kShearCells, 1, 1}, {double(kShearCells), 1.0, 1.0});
  const double continuum = kShearNu * continuum_k2(g, {1, 0, 0});
  const ShearResult ok = measure_shear_1d(kShearNu);
  const ShearResult broken = measure_shear_1d(1.1 * kShearNu);
  std::printf("shear 1D: dt %.4g, rate %.10g, nu k^2 %.10g (rel %+.3e), time-discrete theory %.10g (rel %+.3e);"
              " eta x1.1: rel %+.3e\n",
              ok.dt, ok.rate, continuum, ok.rate / continuum - 1, ok.discrete, ok.rate / ok.discrete - 1,
              broken.rate / continuum - 1);
  // Measured: rate/(νk²) − 1 = −8.0e-4 (the (kΔx)²/12 of the compact Laplacian);
  // rate/(exact time-discrete rate) − 1 = −9e-16.
  EXPECT_TRUE(within(ok.rate, continuum, 0.01)) << ok.rate << " vs " << continuum;
  EXPECT_TRUE(within(ok.rate, ok.discrete, 1e-7)) << ok.rate << " vs " << ok.discrete;
  // η × 1.1 in the solver: 10% faster decay, outside both bands (the discrete
  // theory of the broken variant is still computed with the true η).
  EXPECT_FALSE(within(broken.rate, continuum, 0.01)) << broken.rate;
  EXPECT_FALSE(within(broken.rate, ok.discrete, 1e-7)) << broken.rate;
}

// ---------------------------------------------------------------------------
// 1b. Sound wave along x.

// Transport chosen so that ε = Γk/c_s = 0.01 (the mixing with the entropy
// and the backward mode is O(ε), the correction to Γk² and c_s k is O(ε²)),
// with a hard-sphere-like ratio κ = 3.75 η; Δt = 0.25 Δx/c_s so the RK3
// numerical damping ω(ωΔt)³/24 is 6e-5 of Γk².
constexpr int kSoundCells = 64;
const double kSoundK = 2 * kPi / kSoundCells;  // Δx = 1
const double kSoundGamma = 0.01 * kSoundSpeed / kSoundK;  // Γ (length²/time)
const double kSoundEta = kSoundGamma / (0.5 * (4.0 / 3.0 + (kGamma - 1) * 3.75 / 2.5));
const double kSoundKappa = 3.75 * kSoundEta;

/// Γ = ½[(4η/3 + ζ)/ρ + (γ − 1) κ/(ρ c_p)], ρ = 1, c_p = 5/2 (docs/theory.md §P2.5).
double sound_attenuation(double eta, double kappa) { return 0.5 * (4.0 / 3.0 * eta + (kGamma - 1) * kappa / 2.5); }

/// The linearised 1D scheme (docs/theory.md §3) for the longitudinal variables
/// (δρ, δj_x, δE) of a mode e^{ikx}: dÛ/dt = L Û, and the RK3 step map R(ΔtL).
Eigen::Matrix3cd sound_generator(double k, double dx, double eta, double kappa) {
  const double th = k * dx;
  const Complex g(0, 2 * std::sin(th / 2) / dx);
  const Complex h = g * (7.0 / 6.0 * std::cos(th / 2) - 1.0 / 6.0 * std::cos(1.5 * th));
  const double rho0 = 1, T0 = 1, cv = 1.5, e0 = cv * T0, h0 = e0 + T0;  // enthalpy per mass
  const Complex lap = g * g;                                           // −4 sin²/Δx²
  Eigen::Matrix3cd L;
  L << 0.0, -h, 0.0,                                                   // ∂ρ = −D j
      0.0, 4.0 / 3.0 * eta * lap / rho0, -h * (kGamma - 1),            // ∂j = −D P + (4/3)η Δ v
      -kappa * lap * e0 / (rho0 * cv), -h * h0, kappa * lap / (rho0 * cv);  // ∂E = −D (E+P)v + κ Δ T
  return L;
}

Eigen::Matrix3cd rk3_step(const Eigen::Matrix3cd& L, double dt) {
  const Eigen::Matrix3cd Z = dt * L, I = Eigen::Matrix3cd::Identity();
  return I + Z + Z * Z / 2.0 + Z * Z * Z / 6.0;
}

struct SoundResult {
  DampedOscillation density;     ///< fit of the density mode (all modes mixed)
  DampedOscillation eigenmode;   ///< fit of the forward sound eigenmode of the discrete theory
  DampedOscillation discrete;    ///< the time-discrete theory of that eigenmode
};

SoundResult measure_sound_1d(double eta, double kappa, double mass) {
  WaveRun run({kSoundCells, 1, 1}, {double(kSoundCells), 1.0, 1.0}, deterministic(constant_gas(eta, kappa, mass)));
  llns::ContinuumInit init;
  init.kind = "sound_wave";
  init.amplitude = 1e-6;
  run.initialise(init);
  const double dt = 0.25 / kSoundSpeed;
  const double damping = sound_attenuation(kSoundEta, kSoundKappa) * kSoundK * kSoundK;
  const int steps = static_cast<int>(2.0 / damping / dt);  // two e-foldings, ~16 periods

  // Left eigenvectors of the theory's step map (rows of V⁻¹) give the exact
  // eigenmode amplitudes ℓ·Û, each multiplied by its eigenvalue per step.
  const Eigen::Matrix3cd R = rk3_step(sound_generator(kSoundK, 1.0, kSoundEta, kSoundKappa), dt);
  Eigen::ComplexEigenSolver<Eigen::Matrix3cd> es(R);
  const Eigen::Matrix3cd left = es.eigenvectors().inverse();
  int fwd = 0;  // the right-running sound mode: e^{−iωt}, the most negative arg μ
  for (int m = 1; m < 3; ++m)
    if (std::arg(es.eigenvalues()(m)) < std::arg(es.eigenvalues()(fwd))) fwd = m;
  const Complex mu = es.eigenvalues()(fwd);

  const core::Field& U = run.U();
  const double E0 = 1.5;  // ρ0 c_v T0: subtracted so that round-off of Σ e^{−ikx} does not enter
  std::vector<double> t;
  std::vector<Complex> rho_hat, eig_hat;
  for (int n = 0; n <= steps; ++n) {
    if (n % 5 == 0) {
      const std::array<int, 3> m{1, 0, 0};
      const Complex r = mode_amplitude(run.dec(), m, [&](int i, int j, int k) { return U(llns::kRho, i, j, k) - 1.0; });
      const Complex jx = mode_amplitude(run.dec(), m, [&](int i, int j, int k) { return U(llns::kJx, i, j, k); });
      const Complex E =
          mode_amplitude(run.dec(), m, [&](int i, int j, int k) { return U(llns::kEnergy, i, j, k) - E0; });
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

TEST(LlnsDeterministic, SoundWaveFrequencyAndDamping1D) {
  const double omega = kSoundSpeed * kSoundK;
  const double damping = sound_attenuation(kSoundEta, kSoundKappa) * kSoundK * kSoundK;
  const SoundResult ok = measure_sound_1d(kSoundEta, kSoundKappa, 1.0);
  std::printf("sound 1D: density fit: omega %.10g vs c_s k %.10g (rel %+.3e), damping %.10g vs Gamma k^2 %.10g "
              "(rel %+.3e)\n",
              ok.density.frequency, omega, ok.density.frequency / omega - 1, ok.density.damping, damping,
              ok.density.damping / damping - 1);
  std::printf("sound 1D: eigenmode fit vs time-discrete theory: omega rel %+.3e, damping rel %+.3e "
              "(theory vs continuum: omega %+.3e, damping %+.3e)\n",
              ok.eigenmode.frequency / ok.discrete.frequency - 1, ok.eigenmode.damping / ok.discrete.damping - 1,
              ok.discrete.frequency / omega - 1, ok.discrete.damping / damping - 1);
  // Measured: density fit ω/(c_s k) − 1 = −6.0e-5, damping/(Γk²) − 1 = −5.9e-4
  // (the theory of the scheme: −5.9e-5 and −7.5e-4); the eigenmode agrees with
  // the time-discrete theory to +4e-11 (ω) and +7.7e-8 (damping: round-off of
  // the 1e-6 wave, ∝ 1/amplitude; at amplitude 1e-4 the O(amplitude²)
  // nonlinearity gives 2.9e-6).
  EXPECT_TRUE(within(ok.density.frequency, omega, 0.01));
  EXPECT_TRUE(within(ok.density.damping, damping, 0.01));
  EXPECT_TRUE(within(ok.eigenmode.frequency, ok.discrete.frequency, 1e-8));
  EXPECT_TRUE(within(ok.eigenmode.damping, ok.discrete.damping, 1e-6));

  // Broken variants, each judged against the true theory: η × 1.1 and κ × 1.1
  // change Γ by 5.7% and 4.3%; a gas of mass 1.1 has c_s smaller by 4.7%.
  const SoundResult eta = measure_sound_1d(1.1 * kSoundEta, kSoundKappa, 1.0);
  const SoundResult kap = measure_sound_1d(kSoundEta, 1.1 * kSoundKappa, 1.0);
  const SoundResult heavy = measure_sound_1d(kSoundEta, kSoundKappa, 1.1);
  std::printf("sound 1D broken: eta x1.1 damping rel %+.3e; kappa x1.1 damping rel %+.3e; m x1.1 omega rel %+.3e\n",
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

/// Observed orders log2(e_n/e_{n+1}) of a sequence of errors at halved steps.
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

// Spatial, viscous: a shear wave (L = 64, mode 1, ν = 0.5) on N = 16..128 cells
// up to T = 1/(νk²); Δt ∝ Δx² (CFL 0.4 at N = 16) so the RK3 error, O(Δt³) =
// O(Δx⁶), is negligible. Error: relative amplitude vs e^{−νk²T}.
double shear_amplitude_error(int N, double eta) {
  const double L = 64, dx = L / N, dx0 = L / 16;
  WaveRun run({N, 1, 1}, {L, 1.0, 1.0}, deterministic(constant_gas(eta, 1.0)));
  llns::ContinuumInit init;
  init.kind = "shear_wave";
  init.amplitude = 1e-6;
  run.initialise(init);
  const double k2 = continuum_k2(run.grid(), init.mode), T = 1.0 / (kShearNu * k2);
  const int steps = static_cast<int>(std::ceil(T / (0.4 * dx0 / kSoundSpeed * std::pow(dx / dx0, 2))));
  const double dt = T / steps;
  const core::Field& U = run.U();
  auto amp = [&] {
    return mode_amplitude(run.dec(), init.mode, [&](int i, int j, int k) { return transverse_velocity(U, i, j, k); });
  };
  const Complex a0 = amp();
  for (int n = 0; n < steps; ++n) run.step(dt);
  return std::abs(amp() / a0 / std::exp(-kShearNu * k2 * T) - 1.0);
}

// Spatial, inviscid: a sound wave (η = κ = 0, L = 64, mode 1, amplitude 1e-5)
// over one period T = L/c_s on N = 16..128 cells, Δt ∝ Δx² (CFL 0.2 at N = 16:
// the RK3 amplitude error ωT(ωΔt)³/24 is then ≤ 3% of the spatial one at N = 16
// and falls as Δx⁶). Error: |ĉ(T)/ĉ(0) − e^{−ic_s kT}| (phase and amplitude).
double sound_phase_error(int N, double mass) {
  const double L = 64, dx = L / N, dx0 = L / 16;
  WaveRun run({N, 1, 1}, {L, 1.0, 1.0}, deterministic(constant_gas(0.0, 0.0, mass)));
  llns::ContinuumInit init;
  init.kind = "sound_wave";
  init.amplitude = 1e-5;
  run.initialise(init);
  const double T = L / kSoundSpeed;
  const int steps = static_cast<int>(std::ceil(T / (0.2 * dx / kSoundSpeed * (dx / dx0))));
  const double dt = T / steps;
  const core::Field& U = run.U();
  auto amp = [&] {
    return mode_amplitude(run.dec(), init.mode, [&](int i, int j, int k) { return U(llns::kRho, i, j, k) - 1.0; });
  };
  const Complex a0 = amp();
  for (int n = 0; n < steps; ++n) run.step(dt);
  return std::abs(amp() / a0 - 1.0);  // e^{−i 2π} = 1
}

TEST(LlnsDeterministic, SpatialOrderViscous) {
  std::vector<double> e, broken;
  for (int N : {16, 32, 64, 128}) e.push_back(shear_amplitude_error(N, kShearNu));
  const std::vector<double> p = observed_orders(e);
  std::printf("spatial order, viscous (shear, N = 16..128): errors %s; orders %s\n", join(e, "%.3e").c_str(),
              join(p, "%.3f").c_str());
  // Measured: errors 1.28e-2 .. 2.0e-4, orders 2.00, 2.00, 2.00 (the compact
  // Laplacian's (kΔx)²/12).
  for (double q : p) EXPECT_NEAR(q, 2.0, 0.3);
  // Broken: η × 1.1 leaves an O(1) error that does not converge (order ≈ 0).
  for (int N : {16, 32, 64}) broken.push_back(shear_amplitude_error(N, 1.1 * kShearNu));
  const std::vector<double> pb = observed_orders(broken);
  std::printf("spatial order, viscous, eta x1.1: orders %s\n", join(pb, "%.3f").c_str());
  for (double q : pb) EXPECT_FALSE(std::abs(q - 2.0) < 0.3) << q;
}

TEST(LlnsDeterministic, SpatialOrderInviscid) {
  std::vector<double> e, broken;
  for (int N : {16, 32, 64, 128}) e.push_back(sound_phase_error(N, 1.0));
  const std::vector<double> p = observed_orders(e);
  std::printf("spatial order, inviscid (sound, N = 16..128): errors %s; orders %s\n", join(e, "%.3e").c_str(),
              join(p, "%.3f").c_str());
  for (double q : p) EXPECT_NEAR(q, 4.0, 0.3);
  // Broken: a gas of mass 1.01 (c_s off by 0.5%) does not converge to the
  // exact solution of the m = 1 gas.
  for (int N : {16, 32, 64}) broken.push_back(sound_phase_error(N, 1.01));
  const std::vector<double> pb = observed_orders(broken);
  std::printf("spatial order, inviscid, m x1.01: orders %s\n", join(pb, "%.3f").c_str());
  for (double q : pb) EXPECT_FALSE(q > 4.0 - 0.3) << q;
}

// Temporal: a nonlinear sound wave (amplitude 1e-2, η = 0.05, κ = 0.2) on 32
// cells (Δx = 1) over one period, n = 40..320 steps (CFL 0.8..0.1), against a
// reference of 2560 steps. Error: max over cells of |ρ − ρ_ref|/amplitude.
std::vector<double> density_after(int steps, double eta, double kappa) {
  const int N = 32;
  WaveRun run({N, 1, 1}, {double(N), 1.0, 1.0}, deterministic(constant_gas(eta, kappa)));
  llns::ContinuumInit init;
  init.kind = "sound_wave";
  init.amplitude = 1e-2;
  run.initialise(init);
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

TEST(LlnsDeterministic, TemporalOrder) {
  const std::vector<double> ref = density_after(2560, 0.05, 0.2);
  std::vector<double> e;
  for (int n : {40, 80, 160, 320}) e.push_back(max_difference(density_after(n, 0.05, 0.2), ref) / 1e-2);
  const std::vector<double> p = observed_orders(e);
  std::printf("temporal order (nonlinear sound, n = 40..320 vs 2560): errors %s; orders %s\n",
              join(e, "%.3e").c_str(), join(p, "%.3f").c_str());
  for (double q : p) EXPECT_NEAR(q, 3.0, 0.3);
  // Broken: comparing with a reference of the wrong physics (η × 1.1) leaves an
  // error that does not fall with Δt.
  const std::vector<double> wrong = density_after(2560, 0.055, 0.2);
  std::vector<double> eb;
  for (int n : {40, 80, 160}) eb.push_back(max_difference(density_after(n, 0.05, 0.2), wrong) / 1e-2);
  const std::vector<double> pb = observed_orders(eb);
  std::printf("temporal order vs a reference with eta x1.1: orders %s\n", join(pb, "%.3f").c_str());
  for (double q : pb) EXPECT_FALSE(std::abs(q - 3.0) < 0.3) << q;
}

// ---------------------------------------------------------------------------
// 1d. Diagonal shear waves in 2D and 3D.

/// ρ0 = 1, T0 = 1 with v = amplitude · ê cos(k·x) for the given mode.
void set_plane_wave(WaveRun& run, std::array<int, 3> mode, std::array<double, 3> e, double amplitude) {
  const core::Grid& g = run.grid();
  const core::Box& b = run.dec().local_box();
  core::Field& U = run.U();
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i) {
        const std::array<int, 3> I{b.lo[0] + i, b.lo[1] + j, b.lo[2] + k};
        double phase = 0;
        for (int d = 0; d < 3; ++d) phase += 2 * kPi * mode[d] * (I[d] + 0.5) / g.cells(d);
        const double f = amplitude * std::cos(phase);
        U(llns::kRho, i, j, k) = 1.0;
        U(llns::kJx, i, j, k) = f * e[0];
        U(llns::kJy, i, j, k) = f * e[1];
        U(llns::kJz, i, j, k) = f * e[2];
        U(llns::kEnergy, i, j, k) = 1.5 + 0.5 * f * f * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
      }
}

struct DiagonalResult {
  double rate = 0;         ///< measured decay of the v·ê mode (1/time)
  double discrete = 0;     ///< νΣ_d(4/Δx_d²)sin²(k_dΔx_d/2), semi-discrete (1/time)
  double time_discrete = 0;
  double leakage = 0;      ///< max over samples of |longitudinal v·k̂ mode| / initial |v·ê mode|
};

DiagonalResult measure_diagonal(std::array<int, 3> cells, std::array<int, 3> mode, std::array<double, 3> e,
                                double eta) {
  const std::array<double, 3> length{double(cells[0]), double(cells[1]), double(cells[2])};  // Δx = 1
  WaveRun run(cells, length, deterministic(constant_gas(eta, 1.0)));
  set_plane_wave(run, mode, e, 1e-6 * kSoundSpeed);
  std::array<double, 3> khat{};
  double kn = 0;
  for (int d = 0; d < 3; ++d) kn += mode[d] * mode[d];
  for (int d = 0; d < 3; ++d) khat[d] = mode[d] / std::sqrt(kn);
  const std::array<double, 3> shear = [&] {  // ê minus its longitudinal part, normalised
    double ek = 0, n2 = 0;
    std::array<double, 3> s{};
    for (int d = 0; d < 3; ++d) ek += e[d] * khat[d];
    for (int d = 0; d < 3; ++d) s[d] = e[d] - ek * khat[d], n2 += s[d] * s[d];
    for (double& x : s) x /= std::sqrt(n2);
    return s;
  }();
  const double dt = run.solver().stable_dt(run.U(), 0.5);
  const double lap = compact_laplacian(run.grid(), mode);
  const int steps = static_cast<int>(2.0 / (kShearNu * lap) / dt);
  const core::Field& U = run.U();
  auto along = [&](const std::array<double, 3>& a) {
    return mode_amplitude(run.dec(), mode, [&](int i, int j, int k) {
      return (a[0] * U(llns::kJx, i, j, k) + a[1] * U(llns::kJy, i, j, k) + a[2] * U(llns::kJz, i, j, k)) /
             U(llns::kRho, i, j, k);
    });
  };
  std::vector<double> t;
  std::vector<Complex> c;
  DiagonalResult r;
  const double a0 = std::abs(along(shear));
  run_sampled(run, dt, steps, 2, t, c, [&] {
    r.leakage = std::max(r.leakage, std::abs(along(khat)) / a0);
    return along(shear);
  });
  r.rate = fit(t, c).damping;
  r.discrete = kShearNu * lap;
  r.time_discrete = rk3_decay_rate(eta * lap, dt);
  std::printf("  %dD mode (%d,%d,%d): dt %.4g, %d steps, rate %.10g, discrete %.10g (rel %+.3e), time-discrete "
              "(rel %+.3e), continuum nu|k|^2 (rel %+.3e), longitudinal leakage %.2e\n",
              run.grid().dimension(), mode[0], mode[1], mode[2], dt, steps, r.rate, r.discrete,
              r.rate / r.discrete - 1, r.rate / r.time_discrete - 1,
              r.rate / (kShearNu * continuum_k2(run.grid(), mode)) - 1, r.leakage);
  return r;
}

void check_diagonal(std::array<int, 3> cells, std::array<int, 3> mode, std::array<double, 3> transverse,
                    std::array<double, 3> not_transverse) {
  const DiagonalResult ok = measure_diagonal(cells, mode, transverse, kShearNu);
  // Measured (2D 32², 3D 16³): rate/discrete − 1 ≈ −1e-5 (the RK3 error) and
  // rate/(time-discrete rate) − 1 ≈ 1e-12; leakage ≤ 1e-10.
  EXPECT_TRUE(within(ok.rate, ok.discrete, 0.01));
  EXPECT_TRUE(within(ok.rate, ok.time_discrete, 1e-7));
  EXPECT_LT(ok.leakage, 1e-6);
  // Broken: η × 1.1 decays 10% faster; a wave that is not transverse (v along
  // x) is half longitudinal and leaks into sound.
  const DiagonalResult fast = measure_diagonal(cells, mode, transverse, 1.1 * kShearNu);
  EXPECT_FALSE(within(fast.rate, ok.discrete, 0.01));
  EXPECT_FALSE(within(fast.rate, ok.time_discrete, 1e-7));
  const DiagonalResult mixed = measure_diagonal(cells, mode, not_transverse, kShearNu);
  EXPECT_FALSE(mixed.leakage < 1e-6) << mixed.leakage;
}

TEST(LlnsDeterministic, DiagonalShearWave2D) {
  const double s = 1 / std::sqrt(2.0);
  check_diagonal({32, 32, 1}, {1, 1, 0}, {-s, s, 0}, {1, 0, 0});
}

TEST(LlnsDeterministic, DiagonalShearWave3D) {
  const double s = 1 / std::sqrt(2.0);
  check_diagonal({16, 16, 16}, {1, 1, 1}, {s, -s, 0}, {1, 0, 0});
}

// initialise_state's "shear_wave" must give a transverse wave (k·v = 0) for
// every mode. It puts the velocity along y whenever k_x ≠ 0
// (src/llns/initial_state.cpp: `const int t = std::abs(kv[0]) > 0 ? 1 : 0;`),
// which is orthogonal to k only if k_y = 0: for mode (1,1,0) half of the wave
// is a sound wave. Disabled until the initial state is fixed (reported).
TEST(LlnsDeterministic, ShearWaveInitialStateIsTransverse) {
  for (const std::array<int, 3> mode : {std::array<int, 3>{1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 1, 0}, {1, 1, 1}}) {
    WaveRun run({8, 8, 8}, {8.0, 8.0, 8.0}, deterministic(constant_gas(0.5, 1.0)));
    llns::ContinuumInit init;
    init.kind = "shear_wave";
    init.amplitude = 1e-3;
    init.mode = mode;
    run.initialise(init);
    const core::Field& U = run.U();
    double kn = 0;
    for (int d = 0; d < 3; ++d) kn += mode[d] * mode[d];
    const Complex longitudinal = mode_amplitude(run.dec(), mode, [&](int i, int j, int k) {
      return (mode[0] * U(llns::kJx, i, j, k) + mode[1] * U(llns::kJy, i, j, k) + mode[2] * U(llns::kJz, i, j, k)) /
             std::sqrt(kn) / U(llns::kRho, i, j, k);
    });
    EXPECT_LT(std::abs(longitudinal), 1e-12 * init.amplitude)
        << "mode (" << mode[0] << "," << mode[1] << "," << mode[2] << ")";
  }
}

}  // namespace
