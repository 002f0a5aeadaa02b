// Static structure factor of the DSMC ideal gas, sampled on the hydro cells.
//
// Theory (docs/theory.md §P3.1; derived here): each simulation particle stands for
// N_ef molecules of mass m, so a cell's density is ρ_j = m N_ef N_j / ΔV and
// its momentum density j_j = m N_ef Σ v / ΔV. With analysis::StructureFactor's
// normalisation (δÛ(k) = (ΔV/√V) Σ_j δU_j e^{-ik·x_j}, a white field of
// per-cell variance σ²/ΔV has S = σ²), N independent uniformly placed
// particles (multinomial cell counts, fixed N) give at every k ≠ 0 exactly
//     S_ρρ(k) = m N_ef ρ̄                         (Poisson: S_ρρ / (ρ̄ m N_ef) = 1),
//     S_vv(k) = N_ef k_B T / ρ̄ for each component, v = δj / ρ̄ (linearised)
// (the compound-Poisson variance of Σ v; S_vv = k_B T/ρ for N_ef = 1). The
// linearised velocity avoids the ⟨1/N_c⟩ bias of j/ρ per cell (~11% at 10
// particles per cell). Collisions conserve these equal-time statistics.
// T is the kinetic temperature of the state (energy and momentum are
// conserved exactly, so it is fixed by the initial draw to ~1/√N).
//
// Run: 12³ cells of size λ/2, 20 particles per cell (34 560 particles),
// Δt = 0.4 τ, 2000 steps, a snapshot every 2 steps (1000 snapshots, 20 batches
// of 50 = 40 time units each, ≫ the ~5 time-unit decay of the slowest sound
// modes). Checks, per pair (S_ρρ, S_vxvx, S_vyvy, S_vzvz):
//  - the average over all 1007 stored modes (independent for the ideal gas)
//    equals 1 within 4σ (σ ≈ 0.001: the sharp test);
//  - per mode, z = (S − 1)/σ_batch follows Student's t with 19 degrees of
//    freedom (20 batches), so P(|z| > 4) = 7.7e-4 and 0.77 of 1007 modes are
//    expected beyond 4σ: at most 6 may be (the Poisson bound with the
//    4σ-equivalent tail 6.3e-5), which catches any error confined to some k;
//  - the rms z is within its 4σ band around sqrt(19/17) = 1.057.
//
// Broken variant (a run that fails): every particle cloned (the same position
// and velocity: what a migration that duplicated particles would do), in free
// molecular flow so the clones stay together: S_ρρ = S_vv = 2, failing at
// (almost) every mode.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/sampling.hpp"

using namespace fluctus;
using namespace fluctus::particles;

namespace {

constexpr double kLambda = 2.0, kPerCell = 20.0;

struct Outcome {
  int modes = 0;
  int beyond[4] = {0, 0, 0, 0};  // modes beyond 4σ per pair
  double mean[4] = {0, 0, 0, 0}, mean_se[4] = {0, 0, 0, 0};  // all-mode average of S/theory and its error
  double rms_z[4] = {0, 0, 0, 0};
  std::int64_t snapshots = 0;
};

Outcome run(int steps, bool collisions, bool clone) {
  const core::Grid hydro({12, 12, 12}, {12.0, 12.0, 12.0});
  const core::Decomposition dec(hydro, core::Comm::world(), {true, true, true});
  const ParticleDomain domain(dec);
  DsmcParams p;
  const double n_phys = 1.0 / (std::sqrt(2.0) * std::numbers::pi * kLambda);
  p.n_eff = n_phys * hydro.cell_volume() / kPerCell;
  const core::Rng rng(2024);
  Dsmc dsmc(domain, DomainBoundaries::all(FaceBoundary::periodic()), p,
            collisions ? std::make_unique<NtcHardSphere>(p, domain.local_cells()) : nullptr, rng);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(kPerCell * static_cast<double>(hydro.num_cells()));
  const auto r = static_cast<std::uint64_t>(dec.rank()), P = static_cast<std::uint64_t>(dec.size());
  init_gas(dsmc.store(), domain.global_cells(), g, p.mass, rng, g.num_particles * r / P,
           g.num_particles * (r + 1) / P);
  if (clone) {
    ParticleStore& s = dsmc.store();
    const std::size_t n = s.size();
    for (std::size_t i = 0; i < n; ++i)
      s.add({s.x(0)[i], s.x(1)[i], s.x(2)[i]}, {s.v(0)[i], s.v(1)[i], s.v(2)[i]}, s.id()[i] + (1ull << 40));
  }
  dsmc.sort();
  // ρ̄ and the kinetic temperature of the state (exactly conserved).
  const core::Comm comm = dec.comm();
  const ParticleTotals tot = totals(dsmc.store(), p.mass);
  const double N = static_cast<double>(comm.sum(static_cast<std::int64_t>(tot.count)));
  std::vector<double> P3{tot.momentum[0], tot.momentum[1], tot.momentum[2], tot.kinetic_energy};
  comm.sum_in_place(P3);
  const double kT = 2.0 / 3.0 * (P3[3] - (P3[0] * P3[0] + P3[1] * P3[1] + P3[2] * P3[2]) / (2 * N * p.mass)) / N;
  const double rho_bar = N * p.n_eff * p.mass / hydro.volume();
  const double theory[4] = {rho_bar * p.mass * p.n_eff, p.n_eff * kT / rho_bar, p.n_eff * kT / rho_bar,
                            p.n_eff * kT / rho_bar};

  const int every = 2;
  analysis::StructureFactorParams sp;
  sp.pairs = {{"rho", "rho"}, {"vx", "vx"}, {"vy", "vy"}, {"vz", "vz"}};
  sp.expected_snapshots = steps / every;
  analysis::StructureFactor sk(dec, sp);
  core::Field f = dec.make_field(hydro_species_component_names(), 0);
  core::Field v = dec.make_field({"vx", "vy", "vz"}, 0);
  const double dt = 0.4 * kLambda / std::sqrt(8.0 / std::numbers::pi);
  for (int s = 1; s <= steps; ++s) {
    dsmc.step(dt);
    if (s % every) continue;
    sample_onto_hydro(dsmc.store(), dsmc.cells(), domain.refinement(), p.mass, p.n_eff, f);
    const core::Box& b = dec.local_box();
    for (int k = 0; k < b.n[2]; ++k)
      for (int j = 0; j < b.n[1]; ++j)
        for (int i = 0; i < b.n[0]; ++i)
          for (int a = 0; a < 3; ++a) v(a, i, j, k) = f(1 + a, i, j, k) / rho_bar;
    sk.add_snapshot({analysis::ScalarVariable("rho", f, 0), analysis::ScalarVariable("vx", v, 0),
                     analysis::ScalarVariable("vy", v, 1), analysis::ScalarVariable("vz", v, 2)});
  }
  const analysis::StructureFactorEstimate est = sk.estimate();
  Outcome o;
  o.modes = static_cast<int>(est.num_modes());
  o.snapshots = est.snapshots();
  for (int q = 0; q < 4; ++q) {
    double z2 = 0, sum = 0, sum_var = 0;
    for (std::size_t m = 0; m < est.num_modes(); ++m) {
      const double s = est.mean(q, m).real() / theory[q];
      const double se = est.standard_error(q, m) / theory[q];
      const double z = (s - 1.0) / se;
      z2 += z * z;
      o.beyond[q] += std::fabs(z) > 4.0 ? 1 : 0;
      sum += s;
      sum_var += se * se;
    }
    // Modes are independent for the ideal gas; the average's error adds in quadrature.
    o.mean[q] = sum / o.modes;
    o.mean_se[q] = std::sqrt(sum_var) / o.modes;
    o.rms_z[q] = std::sqrt(z2 / o.modes);
  }
  return o;
}

void print(const char* what, const Outcome& o) {
  static const char* kNames[4] = {"S_rho_rho/(rho m N_ef)", "S_vxvx rho/(N_ef kT)", "S_vyvy rho/(N_ef kT)",
                                  "S_vzvz rho/(N_ef kT)"};
  std::printf("[dsmc S(k)] %s: %lld snapshots, %d modes\n", what, static_cast<long long>(o.snapshots), o.modes);
  for (int q = 0; q < 4; ++q)
    std::printf("  %-24s all-mode mean %.5f +- %.5f, rms z %.3f, %d modes beyond 4 sigma\n", kNames[q], o.mean[q],
                o.mean_se[q], o.rms_z[q], o.beyond[q]);
}

}  // namespace

TEST(DsmcStructureFactor, IdealGasIsPoissonAndEquipartitioned) {
  const Outcome o = run(2000, true, false);
  print("DSMC, collisions on", o);
  // rms of t_19 is sqrt(19/17); its spread over 1007 modes: Var(z²) = 2ν²(ν−1)/((ν−2)²(ν−4)),
  // so σ(rms z) ≈ sqrt(Var(z²)/1007) / (2 rms).
  const double nu = 19, rms = std::sqrt(nu / (nu - 2));
  const double sd_rms = std::sqrt(2 * nu * nu * (nu - 1) / ((nu - 2) * (nu - 2) * (nu - 4)) / o.modes) / (2 * rms);
  for (int q = 0; q < 4; ++q) {
    EXPECT_LE(o.beyond[q], 6) << "pair " << q;
    EXPECT_LT(std::fabs(o.mean[q] - 1.0), 4 * o.mean_se[q]) << "pair " << q;
    EXPECT_LT(std::fabs(o.rms_z[q] - rms), 4 * sd_rms) << "pair " << q << ", expected rms z " << rms << " +- " << sd_rms;
  }
}

TEST(DsmcStructureFactor, ClonedParticlesFail) {
  const Outcome o = run(400, false, true);
  print("broken: every particle cloned, free flight", o);
  for (int q = 0; q < 4; ++q) {
    EXPECT_GT(o.beyond[q], o.modes / 2) << "pair " << q;
    EXPECT_GT(std::fabs(o.mean[q] - 1.0), 4 * o.mean_se[q]) << "pair " << q;
  }
}
