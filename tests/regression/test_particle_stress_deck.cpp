// Shear viscosity and thermal conductivity of the DSMC hard-sphere gas from a
// deck run's output fields (particles.sample_stress), against the library
// test's values (tests/regression/test_dsmc_transport.cpp, docs/validation.md:
// η = 0.9959 ± 0.0044 and κ = 1.0076 ± 0.0042 of the Chapman–Enskog values
// times the discretisation factors), within 2%.
//
// The decks are examples/couette.toml and examples/fourier.toml (channel of
// 20 λ, 20 hydro cells of λ refined 4 times, 3200 particles, Δt = 0.3τ and
// 0.5τ) with particles.sample_stress on. Each batch of steps gives one
// estimate from its averaged fields: ρ, j_x, E from the particles_*_mean
// output fields at its two ends, P_xy or q_y of the batch's averaged moments
// (StressSampler::averages_since, what particles_Pxy_mean and particles_qy_mean
// are over the whole run; the per-step particles_Pxy, particles_qy, moments
// about each cell's own mean velocity, are biased low by (N−1)/N and
// (N−1)(N−2)/N², N = 160 particles per hydro cell: −0.6% and −1.9%). As the library
// test does: the flux averaged over the hydro cells more than 5λ from the
// walls, the gradient a least-squares line through them (Couette: u against
// s = ∫ dy/sqrt(k_B T); Fourier: T^{3/2} against y), the theory the
// Chapman–Enskog value at the fit region's mean T times the discretisation
// factors of the fit cells (Δx = λ/4 the particle cells). The result is the
// batch mean with its standard error σ (32 batches of 4000 steps after 2000
// warm-up steps, the library test's 128000 steps). Pass: the ratio within 4σ
// of the library's (σ combined with the library's) and within 2%.
//
// Broken variant: the stress and heat flux of the post-collision snapshots
// (StressSampler::averages(true)) instead of the flight between collisions:
// low by about 2r/(1+r), r = e^{−pΔt/η} (docs/theory.md), 12% at Δt = 0.3τ;
// it must fail the 2% check.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "fluctus/core/config.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/particles/stress_sampler.hpp"
#include "fluctus/sim/particles.hpp"
#include "fluctus/sim/simulation.hpp"
#include "support/temp_dir.hpp"

using namespace fluctus;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kCells = 20, kWarmUp = 2000, kBatches = 32, kPerBatch = 4000;
constexpr double kWidth = 20.0, kSkip = 5.0, kDxParticle = 0.25;

std::string deck(bool couette, const std::string& dir) {
  std::ostringstream d;
  d << "[run]\nname = \"" << (couette ? "couette" : "fourier") << "\"\nsteps = "
    << kWarmUp + kBatches * kPerBatch << "\ndt = 0.0\nseed = " << (couette ? 4242 : 2424) << "\n"
    << "[grid]\ncells = [1, 20, 1]\nlength = [1.0, 20.0, 1.0]\nperiodic = [true, false, true]\n"
    << "[output]\ndir = \"" << dir << "\"\nevery = 0\ncheckpoint_every = 0\ndiagnostics_every = 1000\n"
    << "[log]\nlevel = \"quiet\"\n"
    << "[particles]\ncollision_model = \"dsmc\"\ndensity = 0.2250790790392765\nparticles_per_cell = 40\n"
    << "temperature = 1.0\nrefinement = [1, 4, 1]\nsample_every = 1\nsample_stress = true\n"
    << "boundary_y_lo = \"diffuse\"\nboundary_y_hi = \"diffuse\"\n";
  if (couette)
    d << "velocity = [-0.8, 0.0, 0.0]\nvelocity_profile = \"linear\"\nvelocity_hi = [0.8, 0.0, 0.0]\n"
      << "profile_axis = \"y\"\nwall_velocity_y_lo = [-0.8, 0.0, 0.0]\nwall_velocity_y_hi = [0.8, 0.0, 0.0]\n"
      << "dt_over_tau = 0.3\n";
  else
    d << "wall_temperature_y_lo = 0.6\nwall_temperature_y_hi = 1.4\ndt_over_tau = 0.5\n";
  return d.str();
}

// The discretisation factor (docs/theory.md, transport) at local n, k_B T.
double correction(bool viscosity, double n, double kT, double dx, double dt) {
  const double lambda = 1.0 / (std::sqrt(2.0) * kPi * n);
  const double tau = lambda / std::sqrt(8.0 * kT / kPi);
  const double a = viscosity ? 16.0 / (75.0 * kPi) : 64.0 / (675.0 * kPi);
  const double b = viscosity ? 16.0 / (45.0 * kPi) : 32.0 / (225.0 * kPi);
  return 1.0 + a * (dt / tau) * (dt / tau) + b * (dx / lambda) * (dx / lambda);
}

double slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i] / static_cast<double>(x.size());
    my += y[i] / static_cast<double>(x.size());
  }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
  }
  return sxy / sxx;
}

// Per-cell means of ρ, j_x, E and the flux (P_xy or q_y) over some steps.
struct Profile {
  std::vector<double> rho, jx, E, flux;
  Profile() : rho(kCells), jx(kCells), E(kCells), flux(kCells) {}
};

// η/[η_CE × factors] (Couette) or κ/[κ_CE × factors] (Fourier) of a profile.
double ratio(bool couette, const Profile& p, double dt) {
  const double dy = kWidth / kCells;
  std::vector<double> x, g;
  double kT_sum = 0, corr_sum = 0, flux = 0, s = 0;
  for (int j = 0; j < kCells; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const double rho = p.rho[u], ux = p.jx[u] / rho;
    const double kT = (2.0 / 3.0) * (p.E[u] / rho - 0.5 * ux * ux);
    const double yc = (j + 0.5) * dy, ds = dy / std::sqrt(kT);
    s += 0.5 * ds;
    if (yc > kSkip && yc < kWidth - kSkip) {
      x.push_back(couette ? s : yc);
      g.push_back(couette ? ux : std::pow(kT, 1.5));
      kT_sum += kT;
      corr_sum += correction(couette, rho, kT, kDxParticle, dt);
      flux += p.flux[u];
    }
    s += 0.5 * ds;
  }
  const auto nf = static_cast<double>(x.size());
  const double kT = kT_sum / nf, corr = corr_sum / nf, grad = slope(x, g);
  flux /= nf;
  if (couette) return -flux / grad * std::sqrt(kT) / (1.016 * (5.0 / 16.0) * std::sqrt(kT / kPi) * corr);
  return -1.5 * flux / grad * std::sqrt(kT) / (1.025 * (75.0 / 64.0) / std::sqrt(kPi) * std::sqrt(kT) * corr);
}

const core::Field& field(const std::vector<sim::OutputField>& fields, const std::string& name, int& component) {
  for (const sim::OutputField& f : fields)
    if (f.name == name) {
      component = f.component;
      return *f.field;
    }
  throw Error("no output field " + name);
}

struct Measured {
  double ratio, sigma, snapshot_ratio, mean_fields_ratio;
};

Measured measure(bool couette) {
  const test::TempDir tmp(couette ? "stress_couette" : "stress_fourier");
  sim::Simulation s(core::Config::from_string(deck(couette, tmp.path()), "test.toml"), core::Comm::world());
  auto* parts = dynamic_cast<sim::Particles*>(s.component("particles"));
  if (parts == nullptr) throw Error("no particles component");
  const std::string flux_name = couette ? "particles_Pxy" : "particles_qy";
  for (int n = 0; n < kWarmUp; ++n) s.step();
  const double dt = s.time() / static_cast<double>(s.step_count());
  const particles::StressSampler& st = *parts->engine().stress();
  const int fc = couette ? 1 : 7;  // Pxy or qy among the stress components
  std::vector<double> ratios;
  for (int b = 0; b < kBatches; ++b) {
    // The batch's means: of the hydro fields from the running averages, of
    // the stress from the sums of the moments (P, q of the batch's averaged moments).
    const core::Field sums0 = st.sums();
    const std::int64_t n0 = st.samples();
    const core::Field avg0 = parts->averages();
    for (int n = 0; n < kPerBatch; ++n) s.step();
    const auto fields = parts->output_fields();  // the _mean fields: the averages since the start
    int cr = 0, cj = 0, ce = 0;
    const core::Field& rho = field(fields, "particles_rho_mean", cr);
    const core::Field& jx = field(fields, "particles_jx_mean", cj);
    const core::Field& E = field(fields, "particles_E_mean", ce);
    const core::Field flux = st.averages_since(sums0, n0);
    const double n1 = static_cast<double>(st.samples()), nb = n1 - static_cast<double>(n0);
    const auto batch = [&](const core::Field& f, int c, int j) {
      return (f(c, 0, j, 0) * n1 - avg0(c, 0, j, 0) * static_cast<double>(n0)) / nb;
    };
    Profile p;
    for (int j = 0; j < kCells; ++j) {
      const auto u = static_cast<std::size_t>(j);
      p.rho[u] = batch(rho, cr, j);
      p.jx[u] = batch(jx, cj, j);
      p.E[u] = batch(E, ce, j);
      p.flux[u] = flux(fc, 0, j, 0);
    }
    ratios.push_back(ratio(couette, p, dt));
  }
  Measured m{};
  for (double r : ratios) m.ratio += r / kBatches;
  double var = 0;
  for (double r : ratios) var += (r - m.ratio) * (r - m.ratio) / (kBatches - 1);
  m.sigma = std::sqrt(var / kBatches);
  // The averaged output fields (every step since the start, warm-up included),
  // and the broken variant from the same averages.
  const auto fields = parts->output_fields();
  int cr = 0, cj = 0, ce = 0, cf = 0;
  const core::Field& rho = field(fields, "particles_rho_mean", cr);
  const core::Field& jx = field(fields, "particles_jx_mean", cj);
  const core::Field& E = field(fields, "particles_E_mean", ce);
  const core::Field& F = field(fields, flux_name + "_mean", cf);
  const core::Field snap = st.averages(true);
  Profile pf, ps;
  for (int j = 0; j < kCells; ++j) {
    const auto u = static_cast<std::size_t>(j);
    pf.rho[u] = ps.rho[u] = rho(cr, 0, j, 0);
    pf.jx[u] = ps.jx[u] = jx(cj, 0, j, 0);
    pf.E[u] = ps.E[u] = E(ce, 0, j, 0);
    pf.flux[u] = F(cf, 0, j, 0);
    ps.flux[u] = snap(fc, 0, j, 0);
  }
  m.mean_fields_ratio = ratio(couette, pf, dt);
  m.snapshot_ratio = ratio(couette, ps, dt);
  return m;
}

void check(bool couette, double library, double library_sigma) {
  const Measured m = measure(couette);
  const double sigma = std::hypot(m.sigma, library_sigma);
  std::printf("%s from the deck's output fields: %.4f +- %.4f of the theory (library test %.4f +- %.4f: "
              "difference %+.2f%%, %+.1f sigma); the _mean fields give %.4f; post-collision snapshots "
              "(broken) %.4f\n",
              couette ? "eta" : "kappa", m.ratio, m.sigma, library, library_sigma,
              100 * (m.ratio / library - 1), (m.ratio - library) / sigma, m.mean_fields_ratio, m.snapshot_ratio);
  EXPECT_LT(m.sigma, 0.005);
  EXPECT_LT(std::abs(m.ratio - library), 4 * sigma);
  EXPECT_LT(std::abs(m.ratio / library - 1), 0.02);
  EXPECT_GT(std::abs(m.snapshot_ratio / library - 1), 0.02);  // the snapshot stress fails
}

}  // namespace

TEST(ParticleStressDeck, CouetteViscosityFromOutputFields) { check(true, 0.9959, 0.0044); }

TEST(ParticleStressDeck, FourierConductivityFromOutputFields) { check(false, 1.0076, 0.0042); }
