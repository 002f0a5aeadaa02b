// The [correlator] component from decks: it correlates an observable of an
// earlier component (the noise probe's spatial mean, white in time with the
// exact variance a²/N), writes what its correlator holds, continues bitwise
// after a restart, and turns deck mistakes into configuration errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/sim/correlator_probe.hpp"
#include "fluctus/sim/simulation.hpp"
#include "support/temp_dir.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {

// 64 cells of white noise of amplitude 0.5 (one smoothing pass); the probe
// samples noise_probe.mean every 2 steps from step 4 (dt = 0.1: lag unit 0.2).
std::string deck_text(const fs::path& dir, int steps, const std::string& series = "[\"noise_probe.mean\"]",
                      const std::string& extra = "") {
  std::ostringstream d;
  d << "[run]\nname = \"corr\"\nsteps = " << steps << "\ndt = 0.1\nseed = 9\n"
    << "[grid]\ncells = [4, 4, 4]\nlength = [4.0, 4.0, 4.0]\n"
    << "[output]\ndir = \"" << dir.string() << "\"\ncheckpoint_every = " << steps / 2
    << "\nkeep_checkpoints = 3\ndiagnostics_every = 1000\n"
    << "[log]\nlevel = \"quiet\"\nprogress_every = 0\n"
    << "[noise_probe]\namplitude = 0.5\n"
    << "[correlator]\nseries = " << series << "\nevery = 2\nstart = 4\nmax_lag = 60\npoints = 8\nblocks = 16\n"
    << extra;
  return d.str();
}

sim::Simulation make(const std::string& text) {
  return sim::Simulation(core::Config::from_string(text, "test.toml"), core::Comm::world());
}

sim::CorrelatorProbe* probe_of(sim::Simulation& s) {
  return dynamic_cast<sim::CorrelatorProbe*>(s.component("correlator"));
}

}  // namespace

// The spatial mean of the noise field is N(0, a²/N) each step (the smoothing
// keeps the sum in a periodic box) and independent between steps: C(0) =
// a²/N = 0.25/64, C(t > 0) = 0; the trapezoidal displacement over n samples
// has MSD Δ²(a²/N)(n − ½) (linear, so the block averages leave it exact), and
// the trapezoidal ∫C dt is Δ C(0)/2 from the first lag on (Δ = 2 × 0.1).
// 20000 steps: 9999 samples in 16 blocks of 624.
TEST(CorrelatorProbe, WhiteNoiseObservableHasItsExactCorrelation) {
  const test::TempDir dir_dir("corr_white");
  const fs::path dir(dir_dir.path());
  auto s = make(deck_text(dir, 20000));
  auto* probe = probe_of(s);
  ASSERT_NE(probe, nullptr);
  EXPECT_FALSE(probe->samples_step(2));
  EXPECT_TRUE(probe->samples_step(4));
  EXPECT_FALSE(probe->samples_step(5));
  s.run();
  const analysis::MultiTauCorrelator* mt = probe->correlator(0);
  ASSERT_NE(mt, nullptr);
  EXPECT_EQ(mt->samples(), 9999);
  EXPECT_EQ(mt->blocks(), 16);
  EXPECT_EQ(mt->params().sample_interval, 0.2);
  const double c0 = 0.25 / 64, delta = 0.2;
  auto z_at = [&](double scale) {
    double worst = 0;
    for (std::int64_t k = 0; k < mt->num_lags(); ++k) {
      const double n = double(mt->lag(k));
      const double c = k == 0 ? scale * c0 : 0.0;
      const double msd = k == 0 ? 0.0 : delta * delta * scale * c0 * (n - 0.5);
      const double in = k == 0 ? 0.0 : 0.5 * delta * scale * c0;
      worst = std::max(worst, std::abs(mt->correlation(k) - c) / mt->correlation_error(k));
      if (k > 0) {
        worst = std::max(worst, std::abs(mt->msd(k) - msd) / mt->msd_error(k));
        worst = std::max(worst, std::abs(mt->integral(k) - in) / mt->integral_error(k));
      }
    }
    return worst;
  };
  std::printf("  C(0) = %.6g +- %.2g (exact %.6g); max |z| over C, MSD, int C at %lld lags: %.2f\n",
              mt->correlation(0), mt->correlation_error(0), c0, static_cast<long long>(mt->num_lags()), z_at(1.0));
  EXPECT_LT(z_at(1.0), 4.0);
  // Broken: an amplitude 10% off (variance × 1.21) is far outside the error bars.
  EXPECT_GT(z_at(1.21), 4.0);

  // The file holds the correlator's values and the sampling.
  ASSERT_TRUE(fs::exists(probe->path()));
  const io::H5File f = io::H5File::open(probe->path(), core::Comm::world());
  const std::string g = "/correlator/noise_probe.mean";
  const auto c = f.read_vector_double(g + "/correlation");
  ASSERT_EQ(static_cast<std::int64_t>(c.size()), mt->num_lags());
  for (std::int64_t k = 0; k < mt->num_lags(); ++k) EXPECT_EQ(c[static_cast<std::size_t>(k)], mt->correlation(k));
  EXPECT_EQ(f.read_attribute_strings(g, "observables"), std::vector<std::string>{"noise_probe.mean"});
  EXPECT_EQ(f.read_attribute_int(g, "every"), 2);
  EXPECT_EQ(f.read_attribute_int(g, "step"), 20000);
  EXPECT_EQ(f.read_attribute_double(g, "sample_interval"), 0.2);
  EXPECT_EQ(f.read_attribute_string("/", "software"), "fluctus");
}

TEST(CorrelatorProbe, RestartContinuesBitwise) {
  const test::TempDir dir_dir("corr_restart");
  const fs::path dir(dir_dir.path());
  // A vector series of two observables, and a scalar one.
  const std::string deck =
      deck_text(dir, 3000, "[\"noise_probe.mean, noise_probe.variance\", \"noise_probe.variance\"]");
  auto whole = make(deck);
  whole.run();
  const std::string path = probe_of(whole)->path();
  auto read = [&](const std::string& ds) {
    return io::H5File::open(path, core::Comm::world()).read_vector_double(ds);
  };
  const std::string g = "/correlator/noise_probe.mean,noise_probe.variance";
  const auto c = read(g + "/correlation"), e = read(g + "/correlation_error"), m = read(g + "/msd");
  const auto i = read(g + "/integral_error"), v = read("/correlator/noise_probe.variance/correlation");
  EXPECT_EQ(probe_of(whole)->correlator(0)->params().components, 2);

  auto again = make(deck);
  again.restart((dir / "checkpoint_00001500.h5").string());
  again.run();
  EXPECT_EQ(read(g + "/correlation"), c);
  EXPECT_EQ(read(g + "/correlation_error"), e);
  EXPECT_EQ(read(g + "/msd"), m);
  EXPECT_EQ(read(g + "/integral_error"), i);
  EXPECT_EQ(read("/correlator/noise_probe.variance/correlation"), v);

  // A restart that runs longer keeps the checkpoint's block length.
  auto longer = make(deck_text(dir, 6000, "[\"noise_probe.mean, noise_probe.variance\", \"noise_probe.variance\"]"));
  longer.restart((dir / "checkpoint_00003000.h5").string());
  longer.run();
  EXPECT_EQ(probe_of(longer)->correlator(0)->params().block_length,
            probe_of(whole)->correlator(0)->params().block_length);
  EXPECT_EQ(probe_of(longer)->correlator(0)->samples(), 2999);
}

TEST(CorrelatorProbe, DeckMistakesAreConfigErrors) {
  const test::TempDir dir_dir("corr_errors");
  const fs::path dir(dir_dir.path());
  auto message_of = [](const std::string& text) -> std::string {
    try {
      make(text);
    } catch (const Error& e) {
      return e.kind() == ErrorKind::kConfig ? e.what() : "not a config error: " + std::string(e.what());
    }
    return "accepted";
  };
  // An unknown observable names the deck line, the key, and what there is.
  const std::string unknown = message_of(deck_text(dir, 20000, "[\"bead0.vx\"]"));
  EXPECT_NE(unknown.find("test.toml:20"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("correlator.series: unknown observable \"bead0.vx\""), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("noise_probe.mean"), std::string::npos) << unknown;
  // [correlator] before the component it observes.
  std::string base = deck_text(dir, 20000);
  const auto npos = base.find("[noise_probe]"), cpos = base.find("[correlator]");
  const std::string swapped = base.substr(0, npos) + base.substr(cpos) + base.substr(npos, cpos - npos);
  EXPECT_NE(message_of(swapped).find("unknown observable \"noise_probe.mean\""), std::string::npos);
  EXPECT_NE(message_of(deck_text(dir, 20000, "[\"noise_probe.mean,,noise_probe.variance\"]"))
                .find("is not a list of observable names"),
            std::string::npos);
  EXPECT_NE(message_of(deck_text(dir, 20000, "[]")).find("needs at least one series"), std::string::npos);
  EXPECT_NE(message_of(deck_text(dir, 20000, "[\"noise_probe.mean\"]", "average = 3\n")).find("multiple of average"),
            std::string::npos);
  // Too short for two error blocks of at least 2 × 112 (the top lag) samples.
  EXPECT_NE(message_of(deck_text(dir, 500)).find("fewer than two error blocks"), std::string::npos);
}
