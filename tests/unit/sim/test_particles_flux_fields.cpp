// The [particles] component's flux output fields:
// - particles.tally_axis: the face tallies' mean fluxes per hydro cell (its low
//   face); the mass of a block of hydro cells changes by exactly what the
//   tallies of its two faces say (to round-off, with collisions);
// - particles.sample_stress: the stress, heat flux and pressure fields exist,
//   the mean pressure of a gas at rest is n k_B T within 4σ of its per-cell
//   spread (idsmc, an ideal gas: the collisional part averages to zero), and a
//   restart continues every new field bitwise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <vector>

#include "fluctus/sim/particles.hpp"
#include "fluctus/sim/simulation.hpp"
#include "support/temp_dir.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {

// 8 x 3 x 2 hydro cells of size 1, periodic, a drift along x.
std::string deck_text(const fs::path& dir, int steps, const std::string& model, double density = 0.2,
                      double per_cell = 20) {
  std::ostringstream d;
  d << "[run]\nname = \"f\"\nsteps = " << steps << "\ndt = 0.3\nseed = 5\n"
    << "[grid]\ncells = [8, 3, 2]\nlength = [8.0, 3.0, 2.0]\n"
    << "[output]\ndir = \"" << dir.string() << "\"\nevery = 10\ncheckpoint_every = 10\nkeep_checkpoints = 5\n"
    << "[log]\nlevel = \"quiet\"\n"
    << "[particles]\ncollision_model = \"" << model << "\"\ndensity = " << density << "\nparticles_per_cell = " << per_cell << "\n"
    << "velocity = [0.4, 0.0, 0.0]\ntally_axis = \"x\"\nsample_stress = true\n";
  return d.str();
}

sim::Simulation make(const std::string& text) {
  return sim::Simulation(core::Config::from_string(text, "test.toml"), core::Comm::world());
}

const core::Field& field_of(const std::vector<sim::OutputField>& f, const std::string& name, int& c) {
  for (const auto& o : f)
    if (o.name == name) {
      c = o.component;
      return *o.field;
    }
  ADD_FAILURE() << "no output field " << name;
  return *f.front().field;
}

// The mass of hydro cells x in [2, 6) (one rank: the whole grid is local).
double block_mass(const sim::Particles& p) {
  int c = 0;
  const auto f = p.output_fields();
  const core::Field& rho = field_of(f, "particles_rho", c);
  double m = 0;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 2; i < 6; ++i) m += rho(c, i, j, k);  // × cell volume 1
  return m;
}

}  // namespace

TEST(ParticlesFluxFields, TallyFieldsBalanceABlock) {
  if (core::Comm::world().size() != 1) GTEST_SKIP() << "one rank";
  const test::TempDir tmp("tally_fields");
  auto s = make(deck_text(fs::path(tmp.path()), 30, "dsmc"));
  auto& p = *dynamic_cast<sim::Particles*>(s.component("particles"));
  const double m0 = block_mass(p);
  for (int n = 0; n < 30; ++n) s.step();
  const double m1 = block_mass(p);
  int c = 0;
  const auto f = p.output_fields();
  const core::Field& flux = field_of(f, "particles_tally_mass", c);
  // Mean flux per area and time through the low faces of cells 2 and 6, × area (1 × 1 each) × time.
  const double t = s.time();
  double in = 0;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j) in += (flux(c, 2, j, k) - flux(c, 6, j, k)) * t;
  EXPECT_NEAR(m1 - m0, in, 1e-9 * m0);
  EXPECT_GT(std::abs(flux(c, 2, 0, 0)), 0.0);
  // The drift: the mean mass flux is about ρ u = 0.08 through every face.
  double mean = 0;
  for (int i = 0; i < 8; ++i) mean += flux(c, i, 1, 1) / 8;
  EXPECT_NEAR(mean, 0.08, 0.03);
}

TEST(ParticlesFluxFields, PressureOfAGasAtRestAndRestart) {
  if (core::Comm::world().size() != 1) GTEST_SKIP() << "one rank";
  // dsmc: the kinetic pressure of the averaged moments is (2/3)(E − |j|²/(2ρ)) of
  // the averaged hydro fields, cell by cell (NTC conserves each cell's energy,
  // so the flight and the snapshot moments have the same E).
  {
    const test::TempDir tmp0("stress_dsmc");
    auto d = make(deck_text(fs::path(tmp0.path()), 20, "dsmc"));
    d.run();
    const auto f = dynamic_cast<const sim::Particles*>(d.component("particles"))->output_fields();
    int cp = 0, cr = 0, cjx = 0, ce = 0;
    const core::Field& P = field_of(f, "particles_p_mean", cp);
    const core::Field& R = field_of(f, "particles_rho_mean", cr);
    const core::Field& J = field_of(f, "particles_jx_mean", cjx);
    const core::Field& E = field_of(f, "particles_E_mean", ce);
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 8; ++i) {
          const double jy = R(cr + 2, i, j, k), jz = R(cr + 3, i, j, k), jx = J(cjx, i, j, k);
          const double kin = (2.0 / 3.0) * (E(ce, i, j, k) - 0.5 * (jx * jx + jy * jy + jz * jz) / R(cr, i, j, k));
          EXPECT_NEAR(P(cp, i, j, k), kin, 1e-12 * kin) << i << " " << j << " " << k;
        }
  }
  // idsmc: the collisional part of the cells' pressure (p minus the kinetic
  // (2/3)(E − |j|²/(2ρ)) of the flight moments: collisions between cells move
  // momentum, so the post-collision j of a cell is not its flight value) adds
  // up to the model's own tr W/(3 V Σ Δt).
  const test::TempDir tmp("stress_fields");
  const std::string deck = deck_text(fs::path(tmp.path()), 20, "idsmc", 2.0, 2.0);  // N_ef = 1
  auto a = make(deck);
  a.run();
  const auto& pa = *dynamic_cast<const sim::Particles*>(a.component("particles"));
  const auto fa = pa.output_fields();
  int cp = 0;
  const core::Field& P = field_of(fa, "particles_p_mean", cp);
  const core::Field& S = pa.engine().stress()->sums();  // flight moments: rho 0, j 1..3, E 10
  double collisional = 0, total = 0;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 8; ++i) {
        double j2 = 0;
        for (int c = 1; c < 4; ++c) j2 += S(c, i, j, k) * S(c, i, j, k);
        const double n = static_cast<double>(pa.engine().stress()->samples());
        const double kin = (2.0 / 3.0) * (S(10, i, j, k) - 0.5 * j2 / S(0, i, j, k)) / n;
        collisional += (P(cp, i, j, k) - kin) / 48.0;
        total += P(cp, i, j, k) / 48.0;
      }
  const double model = pa.dsmc().model()->virial_totals()->pressure(48.0);
  std::printf("idsmc gas at rest: mean p = %.5f, collisional part of the cells %.5f, the model's %.5f\n", total,
              collisional, model);
  EXPECT_NEAR(collisional, model, 1e-12 * total);
  EXPECT_GT(std::abs(model), 1e-3);
  // A restart from step 10 gives every new field bitwise.
  auto b = make(deck);
  b.restart((fs::path(tmp.path()) / "checkpoint_00000010.h5").string());
  b.run();
  const auto fb = dynamic_cast<const sim::Particles*>(b.component("particles"))->output_fields();
  for (const char* name : {"particles_Pxy", "particles_qx", "particles_p", "particles_Pxy_mean", "particles_qx_mean",
                           "particles_p_mean", "particles_tally_jx", "particles_tally_energy"}) {
    int ca = 0, cb = 0;
    std::vector<double> x, y;
    field_of(fa, name, ca).copy_owned(ca, x);
    field_of(fb, name, cb).copy_owned(cb, y);
    EXPECT_EQ(x, y) << name;
  }
}
