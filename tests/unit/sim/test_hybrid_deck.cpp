// The [hybrid] deck section (sim/hybrid_deck.hpp): a good deck gives the
// patch, K, the particle fluid's gas for the continuum (noise x sqrt(N_ef))
// and an empty initial gas; each bad deck fails at the key to change with
// `test.toml:LINE:COL: key: ...`; a deck that sets the continuum's gas gets a warning.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/sim/hybrid_deck.hpp"
#include "fluctus/sim/simulation.hpp"

using namespace fluctus;

namespace {

struct Deck {
  std::string hybrid = "patch_lo = [6, 2, 0]\npatch_n = [4, 4, 1]\n";
  std::string continuum, particles, grid;
  double dt = 0.05;
  double particles_per_cell = 20;
  [[nodiscard]] std::string text() const {
    return "[run]\nsteps = 10\ndt = " + std::to_string(dt) +
           "\n[grid]\ncells = [16, 8, 1]\nlength = [16.0, 8.0, 1.0]\n" + grid + "[continuum]\n" + continuum +
           "[particles]\nparticles_per_cell = " + std::to_string(particles_per_cell) + "\n" + particles + "[hybrid]\n" + hybrid;
  }
};

sim::HybridDeck read(const Deck& d) {
  core::Config c = core::Config::from_string(d.text(), "test.toml");
  core::Schema s;
  sim::declare_core_keys(s);
  sim::declare_continuum_keys(s);
  sim::declare_particles_keys(s);
  sim::declare_hybrid_keys(s);
  c.validate(s);
  const core::Decomposition dec(core::Grid(c.get_int3("grid.cells"), c.get_double3("grid.length")),
                                core::Comm::world(), c.get_bool3("grid.periodic"), {1, 1, 1});
  return sim::read_hybrid_keys(c, dec);
}

// Expects `d` to fail at `key` with the deck position.
void expect_failure(const Deck& d, const std::string& key) {
  try {
    (void)read(d);
    ADD_FAILURE() << "no error, expected one at " << key;
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("test.toml:", 0), 0u) << msg;
    EXPECT_NE(msg.find(key + ": "), std::string::npos) << msg;
  }
}

TEST(HybridDeck, GoodDeck) {
  Deck deck;
  deck.hybrid += "substeps = 2\n";
  const sim::HybridDeck d = read(deck);
  EXPECT_EQ(d.hybrid.patch.lo, (std::array<int, 3>{6, 2, 0}));
  EXPECT_EQ(d.hybrid.patch.n, (std::array<int, 3>{4, 4, 1}));
  EXPECT_EQ(d.hybrid.substeps, 2);
  EXPECT_EQ(d.hybrid.reservoir_width, 1);
  EXPECT_EQ(d.hybrid.gradients, coupling::ReservoirGradients::kMean);  // auto, fluctuating
  EXPECT_EQ(d.particles.params.init.num_particles, 0u);
  const double n_eff = 1.0 / 20.0;  // n V_c / particles_per_cell
  EXPECT_DOUBLE_EQ(d.particles.params.dsmc.n_eff, n_eff);
  EXPECT_DOUBLE_EQ(d.continuum.params.noise_scale, std::sqrt(n_eff));
  EXPECT_TRUE(d.continuum.params.gas.hard_sphere);
  EXPECT_TRUE(d.warnings.empty());
  // Deterministic mode is the continuum's noise off; auto gradients then come from the state.
  Deck quiet;
  quiet.continuum = "noise = false\n";
  EXPECT_EQ(read(quiet).hybrid.gradients, coupling::ReservoirGradients::kState);
}

TEST(HybridDeck, OverridingTheGasWarns) {
  Deck deck;
  deck.continuum = "diameter = 0.9\n";
  const sim::HybridDeck d = read(deck);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_NE(d.warnings[0].find("continuum.diameter"), std::string::npos) << d.warnings[0];
  EXPECT_EQ(d.continuum.params.gas.diameter, 0.9);  // the deck's value is used
  Deck same;
  same.continuum = "diameter = 1.0\n";  // the particle fluid's: nothing to warn about
  EXPECT_TRUE(read(same).warnings.empty());
}

TEST(HybridDeck, BadDecksFailAtTheKey) {
  Deck d;
  d.hybrid = "patch_lo = [14, 2, 0]\npatch_n = [4, 4, 1]\n";  // leaves the grid
  expect_failure(d, "hybrid.patch_n");
  d.hybrid = "patch_lo = [6, 2, 0]\npatch_n = [4, 4, 2]\n";  // z is inactive
  expect_failure(d, "hybrid.patch_n");
  Deck fast;
  fast.dt = 0.25;  // K = 1: particle Courant number 3 sqrt(2) 0.25 = 1.06
  expect_failure(fast, "hybrid.substeps");
  fast.hybrid += "substeps = 2\n";
  EXPECT_NO_THROW((void)read(fast));
  Deck shsd;
  shsd.particles = "collision_model = \"shsd\"\n";
  shsd.particles_per_cell = 1;
  expect_failure(shsd, "particles.collision_model");
  Deck staggered;
  staggered.continuum = "scheme = \"staggered\"\n";
  expect_failure(staggered, "continuum.scheme");
  Deck dens;
  dens.particles = "density = 1.5\n";
  expect_failure(dens, "particles.density");
  Deck conc;
  conc.continuum = "concentration = true\nchi = 0.1\n";
  expect_failure(conc, "continuum.concentration");
  // A patch on a wall needs the particles' wall to be the continuum's.
  Deck wall;
  wall.grid = "periodic = [true, false, true]\n";
  wall.continuum = "boundary_y_lo = \"slip_adiabatic\"\nboundary_y_hi = \"slip_adiabatic\"\n";
  wall.particles = "boundary_y_lo = \"diffuse\"\nboundary_y_hi = \"diffuse\"\n";
  wall.hybrid = "patch_lo = [6, 0, 0]\npatch_n = [4, 4, 1]\n";
  expect_failure(wall, "particles.boundary_y_lo");
  wall.particles = "boundary_y_lo = \"specular\"\nboundary_y_hi = \"diffuse\"\n";
  EXPECT_NO_THROW((void)read(wall));  // the high wall is away from the patch
}

}  // namespace
