// The [correlator] component on 1, 2 and 4 ranks: every rank holds the same
// correlator (bitwise), its file equals a serial run's (MPI_COMM_SELF) to
// round-off (the observables are global sums, whose order depends on the
// decomposition) with the same counts, and a restart on the same ranks
// continues bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "fluctus/io/h5_file.hpp"
#include "fluctus/sim/correlator_probe.hpp"
#include "fluctus/sim/simulation.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {

std::string deck(const fs::path& dir) {
  return "[run]\nname = \"c\"\nsteps = 1200\ndt = 0.1\nseed = 3\n"
         "[grid]\ncells = [8, 8, 4]\nlength = [8.0, 8.0, 4.0]\n"
         "[output]\ndir = \"" + dir.string() + "\"\ncheckpoint_every = 600\ndiagnostics_every = 1000\n"
         "[log]\nlevel = \"quiet\"\nprogress_every = 0\n[noise_probe]\npasses = 1\n"
         "[correlator]\nseries = [\"noise_probe.mean, noise_probe.variance\"]\nmax_lag = 40\npoints = 8\nblocks = 8\n";
}

const analysis::MultiTauCorrelator& correlator_of(sim::Simulation& s) {
  return *dynamic_cast<sim::CorrelatorProbe*>(s.component("correlator"))->correlator(0);
}

std::vector<double> values(const analysis::MultiTauCorrelator& mt) {
  std::vector<double> v;
  for (std::int64_t k = 0; k < mt.num_lags(); ++k)
    for (double x : {mt.correlation(k), mt.correlation_error(k), mt.msd(k), mt.integral(k), double(mt.count(k))})
      v.push_back(x);
  return v;
}

}  // namespace

TEST(CorrelatorMpi, SameOnEveryRankAndAsASerialRun) {
  const core::Comm world = core::Comm::world();
  const fs::path root = fs::path(FLUCTUS_BINARY_DIR) / "test_scratch" / ("corr_mpi_np" + std::to_string(world.size()));
  if (world.is_root()) fs::remove_all(root);
  world.barrier();
  sim::Simulation par(core::Config::from_string(deck(root / "par"), "mpi.toml"), world);
  par.run();
  const std::vector<double> mine = values(correlator_of(par));
  std::size_t differ = 0;
  for (double x : mine) differ += world.min(x) != world.max(x) ? 1 : 0;
  EXPECT_EQ(differ, 0u) << "the ranks' correlators differ";

  if (world.is_root()) {
    sim::Simulation ser(core::Config::from_string(deck(root / "ser"), "mpi.toml"), core::Comm(MPI_COMM_SELF));
    ser.run();
    const std::vector<double> serial = values(correlator_of(ser));
    ASSERT_EQ(serial.size(), mine.size());
    for (std::size_t i = 0; i < mine.size(); ++i)
      EXPECT_NEAR(mine[i], serial[i], 1e-11 * std::abs(serial[i]) + 1e-15) << "value " << i;
  }

  // Restart from the middle on the same ranks: bitwise.
  sim::Simulation again(core::Config::from_string(deck(root / "par"), "mpi.toml"), world);
  again.restart((root / "par" / "checkpoint_00000600.h5").string());
  again.run();
  EXPECT_EQ(values(correlator_of(again)), mine);
}
