// The [continuum] component keeps its solver's flux register in checkpoints:
// a run restarted from a checkpoint has the faces and every value of the
// register of the step the checkpoint was taken at, bitwise, for both schemes.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <filesystem>
#include <sstream>

#include "fluctus/core/face_set.hpp"
#include "fluctus/llns/flux_register.hpp"
#include "fluctus/sim/continuum.hpp"
#include "fluctus/sim/simulation.hpp"
#include "support/temp_dir.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {

std::string deck_text(const fs::path& dir, const std::string& scheme) {
  std::ostringstream d;
  d << "[run]\nname = \"reg\"\nsteps = 10\ndt = 2.0\nseed = 4\n"
    << "[grid]\ncells = [8, 6, 1]\nlength = [80.0, 60.0, 10.0]\n"
    << "[output]\ndir = \"" << dir.string() << "\"\nevery = 10\ncheckpoint_every = 10\n"
    << "[log]\nlevel = \"quiet\"\n"
    << "[continuum]\nscheme = \"" << scheme << "\"\ninitial = \"equilibrium\"\n";
  return d.str();
}

}  // namespace

TEST(ContinuumCheckpoint, KeepsTheFluxRegister) {
  for (const char* scheme : {"collocated", "staggered"}) {
    SCOPED_TRACE(scheme);
    const test::TempDir tmp(std::string("continuum_register_") + scheme);
    const std::string deck = deck_text(fs::path(tmp.path()), scheme);
    sim::Simulation a(core::Config::from_string(deck, "test.toml"), core::Comm::world());
    auto* ca = dynamic_cast<sim::Continuum*>(a.component("continuum"));
    ASSERT_NE(ca, nullptr);
    const core::Grid& grid = a.decomposition().grid();
    core::FaceSet faces = core::FaceSet::box_boundary(grid, core::Box{{2, 1, 0}, {3, 3, 1}}, {true, true, true});
    faces.add(core::FaceSet::plane(grid, 0, 7));
    ca->solver().flux_register().set_faces(faces);
    a.run();
    const llns::FluxRegister& ra = ca->solver().flux_register();

    sim::Simulation b(core::Config::from_string(deck, "test.toml"), core::Comm::world());
    b.restart((fs::path(tmp.path()) / "checkpoint_00000010.h5").string());
    const llns::FluxRegister& rb = dynamic_cast<sim::Continuum*>(b.component("continuum"))->solver().flux_register();
    EXPECT_EQ(rb.faces(), ra.faces());
    ASSERT_EQ(rb.size(), ra.size());
    std::size_t nonzero = 0;
    for (std::size_t n = 0; n < ra.size(); ++n) {
      ASSERT_EQ(rb.local(n), ra.local(n));
      if (!ra.local(n)) continue;
      for (int c = 0; c < llns::FluxRegister::kMaxComp; ++c) {
        EXPECT_EQ(std::bit_cast<std::uint64_t>(rb.flux(n, c)), std::bit_cast<std::uint64_t>(ra.flux(n, c)));
        nonzero += ra.flux(n, c) != 0.0;
      }
    }
    EXPECT_GT(nonzero, 0u);
  }
}
