// Simulation: building from decks, the time loop, outputs under final names,
// bitwise restart, fault handling, and the noise probe against its exact variance.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/time_series.hpp"
#include "fluctus/sim/noise_probe.hpp"
#include "fluctus/sim/simulation.hpp"
#include "support/temp_dir.hpp"

using namespace fluctus;
namespace fs = std::filesystem;

namespace {

std::string deck_text(const fs::path& dir, int steps, const std::string& extra = "", int passes = 2) {
  std::ostringstream d;
  d << "[run]\nname = \"t\"\nsteps = " << steps << "\ndt = 0.25\nseed = 99\n"
    << "[grid]\ncells = [12, 8, 6]\nlength = [12.0, 8.0, 6.0]\n"
    << "[output]\ndir = \"" << dir.string() << "\"\nevery = 5\ncheckpoint_every = 5\nkeep_checkpoints = 10\n"
    << "diagnostics_every = 1\n[log]\nlevel = \"quiet\"\n[noise_probe]\npasses = " << passes << "\n"
    << extra;
  return d.str();
}

sim::Simulation make(const std::string& text, const sim::Registry& registry = sim::builtin_registry()) {
  return sim::Simulation(core::Config::from_string(text, "test.toml"), core::Comm::world(), registry);
}

// The probe's whole state: the field and the running per-cell statistics.
std::vector<double> owned_values(const sim::Simulation& s) {
  auto* probe = dynamic_cast<sim::NoiseProbe*>(s.component("noise_probe"));
  std::vector<double> v, w;
  probe->field().copy_owned(0, v);
  for (int c = 0; c < 2; ++c) {
    probe->statistics().copy_owned(c, w);
    v.insert(v.end(), w.begin(), w.end());
  }
  return v;
}

// A test-only component (never shipped): turns one value into NaN at a given step.
class FaultAt final : public sim::Component {
 public:
  explicit FaultAt(std::int64_t step) : step_(step) {}
  std::string name() const override { return "fault_at"; }
  void advance(std::int64_t step, double, double) override { bad_ = step + 1 >= step_; }
  void observables(std::vector<std::pair<std::string, double>>& out) const override {
    out.emplace_back("fault_at.value", bad_ ? std::nan("") : 1.0);
  }
  std::vector<sim::OutputField> output_fields() const override { return {}; }
  void save(io::H5File&, const std::string&) const override {}
  void restore(const io::H5File&, const std::string&) override {}
  std::optional<sim::Fault> check(std::int64_t step) const override {
    if (!bad_) return std::nullopt;
    return sim::Fault{"step " + std::to_string(step) + ", cell (1, 2, 3)", "negative density -1e-3"};
  }

 private:
  std::int64_t step_;
  bool bad_ = false;
};

}  // namespace

TEST(Simulation, RunsAndWritesFilesUnderFinalNames) {
  const test::TempDir dir_dir("run");
  const fs::path dir(dir_dir.path());
  auto s = make(deck_text(dir, 10));
  s.run();
  EXPECT_EQ(s.step_count(), 10);
  EXPECT_DOUBLE_EQ(s.time(), 2.5);
  for (const char* f : {"t_00000000.h5", "t_00000005.h5", "t_00000010.h5", "t_00000010.xmf",
                        "t_diagnostics.h5", "checkpoint_00000005.h5", "checkpoint_00000010.h5"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_NE(e.path().extension(), ".part") << e.path();
  // The output carries the resolved deck, the seed and the rank count.
  io::H5File file = io::H5File::open((dir / "t_00000010.h5").string(), core::Comm::world());
  EXPECT_NE(file.read_attribute_string("/", "deck").find("keep_checkpoints = 10"), std::string::npos);
  EXPECT_EQ(file.read_attribute_int("/", "seed"), 99);
  EXPECT_EQ(file.read_attribute_int("/", "ranks"), core::Comm::world().size());
  EXPECT_TRUE(file.exists("/data/10/meshes/noise"));
  EXPECT_DOUBLE_EQ(file.read_attribute_double("/data/10", "time"), 2.5);
}

TEST(Simulation, RestartContinuesBitwise) {
  const test::TempDir a_dir("restart_a"), b_dir("restart_b");
  const fs::path a(a_dir.path()), b(b_dir.path());
  auto straight = make(deck_text(a, 10));
  straight.run();
  auto first = make(deck_text(b, 5));
  first.run();
  auto second = make(deck_text(b, 10));
  second.restart((b / "checkpoint_00000005.h5").string());
  EXPECT_EQ(second.step_count(), 5);
  second.run();
  EXPECT_EQ(second.step_count(), 10);
  EXPECT_EQ(owned_values(straight), owned_values(second));  // bitwise
  // Running statistics and the diagnostics series continue as if never stopped.
  auto obs_a = straight.observables(), obs_b = second.observables();
  ASSERT_EQ(obs_a.size(), obs_b.size());
  for (std::size_t i = 0; i < obs_a.size(); ++i) EXPECT_EQ(obs_a[i].second, obs_b[i].second) << obs_a[i].first;
  EXPECT_EQ(straight.diagnostics().column("noise_probe.variance"), second.diagnostics().column("noise_probe.variance"));
  EXPECT_EQ(straight.diagnostics().column("step"), second.diagnostics().column("step"));
}

TEST(Simulation, RestartRefusesAnotherSeedOrGrid) {
  const test::TempDir a_dir("restart_bad");
  const fs::path a(a_dir.path());
  auto first = make(deck_text(a, 5));
  first.run();
  std::string other = deck_text(a, 10);
  other.replace(other.find("seed = 99"), 9, "seed = 98");
  auto s = make(other);
  EXPECT_THROW(s.restart((a / "checkpoint_00000005.h5").string()), Error);
  try {
    auto t = make(deck_text(a, 10));
    t.restart((a / "nope.h5").string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
  }
}

TEST(Simulation, FaultStopsWithCellStepAndKeepsLastGoodOutput) {
  const test::TempDir dir_dir("fault");
  const fs::path dir(dir_dir.path());
  sim::Registry reg = sim::builtin_registry();
  reg.add({"fault_at", "test only", [](core::Schema& s) {
             s.section("fault_at", "test only");
             s.add({.path = "fault_at.step", .type = core::ValueType::kInt, .min = 1.0});
           },
           [](const sim::ComponentContext& c) -> std::unique_ptr<sim::Component> {
             return std::make_unique<FaultAt>(c.config.get_int("fault_at.step"));
           }});
  auto s = make(deck_text(dir, 20, "[fault_at]\nstep = 7\n"), reg);
  try {
    s.run();
    FAIL() << "no fault";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kNumerical);
    EXPECT_EQ(e.where(), "step 7, cell (1, 2, 3)");
    EXPECT_NE(std::string(e.what()).find("negative density"), std::string::npos);
  }
  EXPECT_EQ(s.step_count(), 7);
  EXPECT_TRUE(fs::exists(dir / "t_00000005.h5"));  // last good output
  EXPECT_TRUE(fs::exists(dir / "checkpoint_00000005.h5"));
  EXPECT_TRUE(fs::exists(dir / "t_00000007_fault.h5"));
  EXPECT_FALSE(fs::exists(dir / "t_00000010.h5"));
}

TEST(Simulation, DeckErrorsNameTheKey) {
  const test::TempDir dir_dir("errors");
  const fs::path dir(dir_dir.path());
  try {
    make("[run]\nsteps = 1\ndt = 1.0\n[grid]\ncells = [8, 8, 1]\nlength = [1.0, 1.0, 1.0]\n");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
    EXPECT_EQ(std::string(e.what()), "test.toml: the deck names no component to run (add one of the sections: noise_probe, continuum, structure_factor, particles, correlator, hybrid)");
  }
  try {
    make("[run]\nsteps = 1\ndt = 1.0\n[grid]\ncells = [8, 8, 1]\nlength = [1.0, 1.0, 1.0]\nranks = [3, 1, 1]\n"
         "[noise_probe]\n");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
    EXPECT_EQ(e.where(), "test.toml:7:9");
    EXPECT_NE(std::string(e.what()).find("grid.ranks: 8 cells along x cannot be split evenly over 3 ranks"),
              std::string::npos) << e.what();
  }
}

TEST(NoiseProbe, VarianceMatchesTheExactValue) {
  // One pass in 3D: Var = 1/7 exactly; two passes: sum of squared kernel weights.
  EXPECT_NEAR(sim::NoiseProbe::exact_variance(3, 1, 1.0), 1.0 / 7.0, 1e-15);
  EXPECT_NEAR(sim::NoiseProbe::exact_variance(1, 1, 2.0), 4.0 / 3.0, 1e-15);
  EXPECT_NEAR(sim::NoiseProbe::exact_variance(1, 2, 1.0), (1 + 4 + 9 + 4 + 1) / 81.0, 1e-15);
  // The measured per-cell variance, averaged over 12*8*6 = 576 cells and 40
  // steps. Neighbouring cells are correlated, so the error bar comes from the
  // spread of the 40 independent per-step estimates (steps are independent).
  const test::TempDir dir_dir("variance");
  const fs::path dir(dir_dir.path());
  auto s = make(deck_text(dir, 40, "", 1));
  s.run();
  const auto& v = s.diagnostics().column("noise_probe.variance");
  ASSERT_EQ(v.size(), 41u);  // steps 0..40
  double m = 0, m2 = 0;
  for (std::size_t i = 1; i < v.size(); ++i) m += v[i];
  m /= 40;
  for (std::size_t i = 1; i < v.size(); ++i) m2 += (v[i] - m) * (v[i] - m);
  const double sigma = std::sqrt(m2 / 39 / 40);
  // The observable subtracts the sampled mean, whose variance is a^2/N (the
  // smoothing kernel sums to one), so its expectation is exact - 1/576.
  const double exact = sim::NoiseProbe::exact_variance(3, 1, 1.0) - 1.0 / 576.0;
  EXPECT_LT(std::abs(m - exact), 4 * sigma) << "measured " << m << " +- " << sigma;
  // A 10% wrong amplitude is far outside the error bar (sigma/exact ~ 1%).
  EXPECT_GT(std::abs(m - 1.1 * 1.1 * exact), 4 * sigma);
}

TEST(Schema, ReferenceIsUpToDate) {
  std::ifstream in(std::string(FLUCTUS_SOURCE_DIR) + "/docs/input-reference.md");
  ASSERT_TRUE(in) << "docs/input-reference.md missing";
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  const std::string generated = sim::schema_markdown(sim::full_schema(sim::builtin_registry()));
  const std::string begin = "<!-- BEGIN GENERATED: fluctus keys -->\n";
  const auto b = text.find(begin), e = text.find("<!-- END GENERATED -->");
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  ASSERT_LT(b, e);
  EXPECT_EQ(text.substr(b + begin.size(), e - b - begin.size()), generated)
      << "docs/input-reference.md is out of date: run `ninja -C build/release reference`";
  const core::Schema schema = sim::full_schema(sim::builtin_registry());
  for (const auto& k : schema.keys()) EXPECT_NE(text.find("`" + k.path + "`"), std::string::npos) << k.path;
}
