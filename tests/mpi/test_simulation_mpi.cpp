// The same deck on 1, 2 and 4 ranks gives bitwise identical fields and
// diagnostics: the run on the world communicator is compared, on rank 0, with a
// serial run of the same deck on MPI_COMM_SELF.
#include <gtest/gtest.h>

#include <filesystem>

#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"
#include "fluctus/io/time_series.hpp"
#include "fluctus/sim/noise_probe.hpp"
#include "fluctus/sim/simulation.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {
std::string deck(const fs::path& dir) {
  return "[run]\nname = \"m\"\nsteps = 12\ndt = 0.1\nseed = 5\n"
         "[grid]\ncells = [16, 8, 4]\nlength = [16.0, 8.0, 4.0]\nperiodic = [true, false, true]\n"
         "[output]\ndir = \"" + dir.string() + "\"\ndiagnostics_every = 3\n[log]\nlevel = \"quiet\"\n"
         "[noise_probe]\npasses = 2\n";
}
}  // namespace

TEST(SimulationMpi, DecompositionIndependentBitwise) {
  const core::Comm world = core::Comm::world();
  const fs::path root = fs::path(FLUCTUS_BINARY_DIR) / "test_scratch" / ("sim_mpi_np" + std::to_string(world.size()));
  if (world.is_root()) fs::remove_all(root);
  world.barrier();
  sim::Simulation par(core::Config::from_string(deck(root / "par"), "mpi.toml"), world);
  par.run();
  const std::string out = par.output_path(12);

  if (world.is_root()) {
    sim::Simulation ser(core::Config::from_string(deck(root / "ser"), "mpi.toml"), core::Comm(MPI_COMM_SELF));
    ser.run();
    const auto* probe = dynamic_cast<const sim::NoiseProbe*>(ser.component("noise_probe"));
    ASSERT_NE(probe, nullptr);
    io::H5File file = io::H5File::open(out, core::Comm(MPI_COMM_SELF));
    core::Field parallel = ser.decomposition().make_field({"noise", "noise_mean", "noise_var"}, 0);
    int c = 0;
    for (const char* name : {"noise", "noise_mean", "noise_var"}) io::read_mesh(file, 12, name, parallel, c++, ser.decomposition());
    std::vector<double> a, b;
    for (int comp = 0; comp < 3; ++comp) {
      parallel.copy_owned(comp, a);
      if (comp == 0)
        probe->field().copy_owned(0, b);
      else
        probe->statistics().copy_owned(comp - 1, b);
      ASSERT_EQ(a.size(), b.size());
      std::size_t differ = 0;
      for (std::size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i];
      EXPECT_EQ(differ, 0u) << "component " << comp << " on " << world.size() << " ranks";
    }
    // Observables are global sums: equal to round-off, not bitwise (the sum order differs).
    const auto& vp = par.diagnostics().column("noise_probe.variance");
    const auto& vs = ser.diagnostics().column("noise_probe.variance");
    ASSERT_EQ(vp.size(), vs.size());
    for (std::size_t i = 0; i < vp.size(); ++i) EXPECT_NEAR(vp[i], vs[i], 1e-13);
  }
  world.barrier();
}
