// The [particles] component: a deck run writes fields and snapshots under final
// names and conserves mass, momentum and energy; the initial profiles are what
// the deck asks for; bad decks fail with the key named; a restart continues
// bitwise (particles, per-cell collision state, averages, diagnostics).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/time_series.hpp"
#include "fluctus/sim/particles.hpp"
#include "fluctus/sim/simulation.hpp"
#include "support/temp_dir.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {

// 8 x 6 x 4 hydro cells of size 1, 10 particles per cell at n = 1/(2√2π) (λ = 2).
std::string deck_text(const fs::path& dir, int steps, const std::string& extra = "",
                      const std::string& grid_extra = "") {
  std::ostringstream d;
  d << "[run]\nname = \"p\"\nsteps = " << steps << "\ndt = 0.4\nseed = 7\n"
    << "[grid]\ncells = [8, 6, 4]\nlength = [8.0, 6.0, 4.0]\n" << grid_extra
    << "[output]\ndir = \"" << dir.string() << "\"\nevery = 5\ncheckpoint_every = 5\nkeep_checkpoints = 10\n"
    << "diagnostics_every = 1\n[log]\nlevel = \"quiet\"\n"
    << "[particles]\ndensity = 0.1125395395196383\n" << extra;
  return d.str();
}

sim::Simulation make(const std::string& text) {
  return sim::Simulation(core::Config::from_string(text, "test.toml"), core::Comm::world());
}

const sim::Particles& particles_of(const sim::Simulation& s) {
  return *dynamic_cast<const sim::Particles*>(s.component("particles"));
}

std::string error_of(const std::string& text) {
  try {
    make(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(ParticlesComponent, RunsConservesAndWritesFields) {
  const test::TempDir dir_dir("run");
  const fs::path dir(dir_dir.path());
  auto s = make(deck_text(dir, 10, "snapshots = true\n"));
  s.run();
  EXPECT_TRUE(fs::exists(dir / "p_00000010.h5"));
  EXPECT_TRUE(fs::exists(dir / "p_particles_00000010.h5"));
  EXPECT_TRUE(fs::exists(dir / "checkpoint_00000010.h5"));
  const auto& ts = s.diagnostics();
  const auto& n = ts.column("particles.count");
  const auto& mass = ts.column("particles.mass");
  const auto& e = ts.column("particles.energy");
  const auto& px = ts.column("particles.momentum_x");
  ASSERT_EQ(n.size(), 11u);
  EXPECT_EQ(n.front(), 1920.0);  // 10 per cell × 192 cells
  for (std::size_t i = 1; i < n.size(); ++i) {
    EXPECT_EQ(n[i], n[0]);
    EXPECT_EQ(mass[i], mass[0]);
    EXPECT_NEAR(e[i], e[0], 1e-13 * e[0]);
    EXPECT_NEAR(px[i], px[0], 1e-13 * e[0]);
  }
  // Mass = ρ V exactly up to rounding of N_ef.
  EXPECT_NEAR(mass[0], 0.1125395395196383 * 192.0, 1e-12);
  EXPECT_GT(ts.column("particles.collisions").back(), 100.0);
  // The field file holds the sampled density, whose total is the mass.
  io::H5File f = io::H5File::open((dir / "p_00000010.h5").string(), core::Comm::world());
  core::Field rho = s.decomposition().make_field({"rho"}, 0);
  f.read_field("/data/10/meshes/particles_rho", rho, 0, s.decomposition());
  std::vector<double> values;
  rho.copy_owned(0, values);
  double total = 0;
  for (double r : values) total += r;
  EXPECT_NEAR(total, mass.back(), 1e-12);
  ASSERT_TRUE(f.exists("/data/10/meshes/particles_rho_mean"));
  io::H5File snap = io::H5File::open((dir / "p_particles_00000010.h5").string(), core::Comm::world());
  EXPECT_EQ(snap.read_vector_int("/data/10/particles/gas/id").size(), 1920u);
}

TEST(ParticlesComponent, InitialProfilesAreTheDeck) {
  // Linear density 1:3 and concentration 0 -> 1 along x; a linear velocity profile in y.
  const test::TempDir dir_dir("profiles");
  const fs::path dir(dir_dir.path());
  auto s = make(deck_text(dir, 0,
                          "particles_per_cell = 200\ndensity_profile = \"linear\"\ndensity_hi = 0.3376186185589149\n"
                          "concentration_profile = \"linear\"\nconcentration_hi = 1.0\n"
                          "velocity_profile = \"linear\"\nvelocity = [0.0, -1.0, 0.0]\nvelocity_hi = [0.0, 1.0, 0.0]\n"));
  const sim::Particles& p = particles_of(s);
  const core::Field& f = p.sampled();
  const core::Box& box = s.decomposition().local_box();
  // Per x column of cells: particles and species-1 particles; expected n(s) ∝ 1 + 2s, c(s) = s.
  const double w = p.params().dsmc.n_eff * p.params().dsmc.mass;  // mass per particle (cell volume 1)
  double chi2 = 0;
  int dof = 0;
  for (int i = 0; i < box.n[0]; ++i) {
    double count = 0, count1 = 0, jy = 0;
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j) {
        count += f(0, i, j, k) / w;
        count1 += f(5, i, j, k) / w;
        jy += f(2, i, j, k) / w;
      }
    const double s0 = (box.lo[0] + i) / 8.0, s1 = (box.lo[0] + i + 1) / 8.0;
    // ∫ (1 + 2s) ds over the column / ∫₀¹ (1 + 2s) ds = 2, times all 200 × 192 particles.
    const double expect = 200.0 * 192.0 * ((s1 - s0) + (s1 * s1 - s0 * s0)) / 2.0;
    chi2 += (count - expect) * (count - expect) / expect;
    ++dof;
    // Species fraction c(s) = s weighted by n: ∫ s(1 + 2s) ds / ∫ (1 + 2s) ds.
    const double c_expect = ((s1 * s1 - s0 * s0) / 2 + 2 * (s1 * s1 * s1 - s0 * s0 * s0) / 3) /
                            ((s1 - s0) + (s1 * s1 - s0 * s0));
    EXPECT_NEAR(count1 / count, c_expect, 4 * std::sqrt(c_expect * (1 - c_expect) / count) + 1e-12) << "column " << i;
    // Velocity profile along x (the axis): u_y(s) = -1 + 2s, mean over the column.
    const double u_expect = -1 + 2 * ((s1 * s1 - s0 * s0) / 2 + 2 * (s1 * s1 * s1 - s0 * s0 * s0) / 3) /
                                     ((s1 - s0) + (s1 * s1 - s0 * s0));
    EXPECT_NEAR(jy / count, u_expect, 4 * std::sqrt(1.0 / count)) << "column " << i;
  }
  // 8 columns: χ² below its 4σ-equivalent bound (p ≈ 1e-4 for 8 dof: 30).
  EXPECT_LT(chi2, 30.0) << chi2;
  std::printf("[particles profiles] density columns chi2 = %.2f for %d dof\n", chi2, dof);
}

TEST(ParticlesComponent, RestartContinuesBitwise) {
  const test::TempDir a_dir("restart_a"), b_dir("restart_b");
  const fs::path a(a_dir.path()), b(b_dir.path());
  const std::string walls = "boundary_y_lo = \"diffuse\"\nboundary_y_hi = \"diffuse\"\nwall_temperature_y_hi = 1.5\n"
                            "wall_velocity_y_lo = [0.3, 0.0, 0.0]\nsample_every = 2\n";
  const std::string grid = "periodic = [true, false, true]\n";
  auto straight = make(deck_text(a, 10, walls, grid));
  straight.run();
  auto first = make(deck_text(b, 5, walls, grid));
  first.run();
  auto second = make(deck_text(b, 10, walls, grid));
  second.restart((b / "checkpoint_00000005.h5").string());
  second.run();
  const auto& sa = particles_of(straight).dsmc().store();
  const auto& sb = particles_of(second).dsmc().store();
  ASSERT_EQ(sa.size(), sb.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < sa.size(); ++i) {
    bool same = sa.id()[i] == sb.id()[i] && sa.species()[i] == sb.species()[i];
    for (int d = 0; d < 3; ++d) same = same && sa.x(d)[i] == sb.x(d)[i] && sa.v(d)[i] == sb.v(d)[i];
    differ += same ? 0 : 1;
  }
  EXPECT_EQ(differ, 0u);
  auto obs_a = straight.observables(), obs_b = second.observables();
  ASSERT_EQ(obs_a.size(), obs_b.size());
  for (std::size_t i = 0; i < obs_a.size(); ++i) EXPECT_EQ(obs_a[i].second, obs_b[i].second) << obs_a[i].first;
  EXPECT_EQ(straight.diagnostics().column("particles.energy"), second.diagnostics().column("particles.energy"));
  const core::Field ma = particles_of(straight).averages(), mb = particles_of(second).averages();
  std::vector<double> va, vb;
  for (int c = 0; c < 6; ++c) {
    ma.copy_owned(c, va);
    mb.copy_owned(c, vb);
    EXPECT_EQ(va, vb) << "average component " << c;
  }
  EXPECT_EQ(particles_of(straight).samples(), 5);
  EXPECT_EQ(particles_of(second).samples(), 5);
  // Broken variant: the state one step earlier differs (the comparison can fail).
  auto shorter = make(deck_text(a, 9, walls, grid));
  shorter.run();
  const auto& sc = particles_of(shorter).dsmc().store();
  std::size_t moved = 0;
  for (std::size_t i = 0; i < std::min(sa.size(), sc.size()); ++i) moved += sa.x(0)[i] != sc.x(0)[i] ? 1 : 0;
  EXPECT_GT(moved, sa.size() / 2);
}

// With run.dt = 0 the step is dt_over_tau mean collision times: λ = 2 for the
// hard spheres of the deck; the grid-free models collide at χ times that rate.
TEST(ParticlesComponent, SuggestedStepIsTheModelsCollisionTime) {
  const test::TempDir dir_dir("dt");
  const fs::path dir(dir_dir.path());
  const sim::Simulation hs = make(deck_text(dir, 1, "dt_over_tau = 0.25\n"));
  const sim::Simulation gf = make(deck_text(
      dir, 1, "dt_over_tau = 0.25\ncollision_model = \"idsmc\"\nchi = 0.5\nparticles_per_cell = 0.1125395395196383\n"));
  const double tau = 2.0 / std::sqrt(8.0 / M_PI);
  ASSERT_TRUE(particles_of(hs).suggested_dt().has_value());
  EXPECT_NEAR(*particles_of(hs).suggested_dt(), 0.25 * tau, 1e-12);
  EXPECT_NEAR(*particles_of(gf).suggested_dt(), 0.25 * tau / 0.5, 1e-12);
}

TEST(ParticlesComponent, DeckErrorsNameTheKey) {
  const test::TempDir dir_dir("errors");
  const fs::path dir(dir_dir.path());
  EXPECT_EQ(error_of(deck_text(dir, 1, "boundary_x_lo = \"specular\"\n")),
            "test.toml:19:17: particles.boundary_x_lo: \"specular\" on a periodic direction: set grid.periodic to "
            "false along x");
  EXPECT_EQ(error_of(deck_text(dir, 1, "", "periodic = [true, false, true]\n")),
            "test.toml: particles.boundary_y_lo: grid.periodic is false along y: this face needs a wall "
            "(specular, diffuse)");
  EXPECT_EQ(error_of(deck_text(dir, 1, "collision_model = \"vhs\"\n")),
            "test.toml:19:19: particles.collision_model: value 'vhs' is not allowed (expected one of 'dsmc', 'idsmc', 'shsd', 'none')");
  EXPECT_EQ(error_of(deck_text(dir, 1, "density_profile = \"linear\"\n")),
            "test.toml: particles.density_hi: must be > 0 with density_profile = \"linear\"");
  EXPECT_EQ(error_of(deck_text(dir, 1, "particles_per_cell = 0\n")),
            "test.toml:19:22: particles.particles_per_cell: value 0 out of range (expected a number > 0)");
  EXPECT_EQ(error_of(deck_text(dir, 1, "concentration = 1.5\n")),
            "test.toml:19:17: particles.concentration: value 1.5 out of range (expected a number in [0, 1])");
  EXPECT_EQ(error_of(deck_text(dir, 1, "temprature = 2.0\n")),
            "test.toml:19:1: particles.temprature: unknown key (did you mean 'particles.temperature'?)");
  EXPECT_EQ(error_of(deck_text(dir, 1, "temperature_profile = \"linear\"\ntemperature_hi = -1.0\n")),
            "test.toml:20:18: particles.temperature_hi: value -1 out of range (expected a number >= 0)");
  EXPECT_EQ(error_of(deck_text(dir, 1, "refinement = [2, 0, 1]\n")),
            "test.toml:19:18: particles.refinement[1]: value 0 out of range (expected an array of 3 integers >= 1)");
  // The model says it needs one molecule per particle (no test of its name).
  EXPECT_EQ(error_of(deck_text(dir, 1, "collision_model = \"idsmc\"\n")),
            "test.toml: particles.particles_per_cell: \"idsmc\" simulates every molecule (N_ef = 1): set "
            "particles_per_cell = n V_c = 0.112540");
}

// Particle substeps have keys of their own: (step, substep) -> step K + substep
// is one to one, K = 1 keys by the step itself (the bits of a [particles] run),
// and past 2^32 keys the engine and the deck refuse.
TEST(ParticlesComponent, SubstepKeysAreUniqueAndBounded) {
  for (std::int64_t step : {0, 1, 7, 123456})
    EXPECT_EQ(sim::particle_step_key(step, 0, 1), static_cast<std::uint64_t>(step));
  std::set<std::uint64_t> keys;
  for (std::int64_t step = 0; step < 50; ++step)
    for (int k = 0; k < 4; ++k) keys.insert(sim::particle_step_key(step, k, 4));
  EXPECT_EQ(keys.size(), 200u);
  EXPECT_EQ(*keys.rbegin(), 199u);  // and no gaps
  EXPECT_EQ(sim::particle_step_key(1073741823, 3, 4), 4294967295u);
  EXPECT_THROW((void)sim::particle_step_key(1073741824, 0, 4), Error);
  EXPECT_THROW((void)sim::particle_step_key(3, 4, 4), Error);
  // The engine refuses a count the 32-bit key cannot hold (instead of wrapping to step 0's numbers).
  const test::TempDir dir_dir("keys");
  auto s = make(deck_text(fs::path(dir_dir.path()), 1));
  auto& p = const_cast<sim::Particles&>(particles_of(s));
  p.dsmc().set_step_count(std::uint64_t{1} << 32);
  EXPECT_THROW((void)p.dsmc().stream(0.1), Error);
  // The deck check names the key that sets K.
  const auto deck = [](std::int64_t steps) {
    return core::Config::from_string("[run]\nsteps = " + std::to_string(steps) + "\n", "k.toml");
  };
  core::Schema schema;
  schema.section("run", "");
  schema.add({.path = "run.steps", .type = core::ValueType::kInt, .units = "1", .doc = ""});
  core::Config ok = deck(1073741824), bad = deck(1073741825);
  ok.validate(schema);
  bad.validate(schema);
  EXPECT_NO_THROW(sim::check_particle_step_keys(ok, 4, "run.steps"));
  try {
    sim::check_particle_step_keys(bad, 4, "run.steps");
    ADD_FAILURE() << "4 x 1073741825 particle steps accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "k.toml:2:9: run.steps: 4 particle substeps per step over run.steps = "
                                     "1073741825 steps give more than 2^32 particle steps (the random numbers key "
                                     "a particle step by 32 bits): fewer substeps or fewer steps");
  }
}

// The engine a hybrid owns, with a particle region: the gas fills the
// region only, the sampled fields hold all its mass in the region's hydro
// cells (zero elsewhere), a shift moves them, and a checkpoint restores the
// moved region, its particles and samples into a fresh engine, which then
// runs on bitwise.
TEST(ParticleEngine, RegionSamplingShiftAndCheckpoint) {
  const test::TempDir dir("engine_region");
  const core::Grid grid({6, 4, 1}, {6.0, 4.0, 1.0});
  const core::Decomposition dec(grid, core::Comm::world(), {true, true, true});
  core::Timers timers;
  sim::ParticlesParams p;
  p.dsmc.n_eff = 0.5;
  p.init.num_particles = 600;  // 50 per hydro cell of the region
  p.region = core::Box{{1, 1, 0}, {3, 2, 1}};
  const auto bc = particles::DomainBoundaries::all(particles::FaceBoundary::periodic());
  sim::ParticleEngine e(dec, timers, p, bc, 9, "patch");
  const auto mass_in = [&](const core::Field& f, const core::Box& region, double& outside) {
    double in = 0;
    outside = 0;
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 6; ++i) (region.contains(i, j, 0) ? in : outside) += f(0, i, j, 0);
    return in;
  };
  double outside = 1;
  EXPECT_NEAR(mass_in(e.sampled(), *p.region, outside), 600 * 0.5, 1e-9);
  EXPECT_EQ(outside, 0.0);
  for (int s = 0; s < 3; ++s) e.advance(sim::particle_step_key(s, 0, 1), 0.2);
  const auto n3 = e.dsmc().store().size();
  EXPECT_LT(n3, 600u);  // the open faces let particles out
  EXPECT_GT(e.shift_region({1, 0, 0}), 0u);
  const core::Box moved{{2, 1, 0}, {3, 2, 1}};
  EXPECT_EQ(e.domain().region(), moved);
  e.accumulate();
  EXPECT_NEAR(mass_in(e.sampled(), moved, outside), static_cast<double>(e.dsmc().store().size()) * 0.5, 1e-9);
  EXPECT_EQ(outside, 0.0);
  e.advance(sim::particle_step_key(3, 0, 1), 0.2);
  const std::string path = dir.path() + "/engine.h5";
  {
    io::H5File f = io::H5File::create(path, core::Comm::world());
    e.save(f, "/e");
    f.commit();
  }
  sim::ParticleEngine back(dec, timers, p, bc, 9, "patch");
  back.restore(io::H5File::open(path, core::Comm::world()), "/e");  // the region as saved: moved
  EXPECT_EQ(back.domain().region(), moved);
  ASSERT_EQ(back.dsmc().store().size(), e.dsmc().store().size());
  EXPECT_EQ(back.samples(), 1);
  for (int s = 4; s < 6; ++s) {
    e.advance(sim::particle_step_key(s, 0, 1), 0.2);
    back.advance(sim::particle_step_key(s, 0, 1), 0.2);
  }
  const auto& a = e.dsmc().store();
  const auto& b = back.dsmc().store();
  ASSERT_EQ(a.size(), b.size());
  std::map<std::uint64_t, std::size_t> at;
  for (std::size_t i = 0; i < b.size(); ++i) at[b.id()[i]] = i;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t k = at.at(a.id()[i]);
    for (int d = 0; d < 3; ++d) {
      ASSERT_EQ(a.x(d)[i], b.x(d)[k]);
      ASSERT_EQ(a.v(d)[i], b.v(d)[k]);
    }
  }
}
