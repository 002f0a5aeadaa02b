// Logging, the progress line, the timing table and units.
#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <sstream>

#include "fluctus/core/error.hpp"
#include "fluctus/core/log.hpp"
#include "fluctus/core/timers.hpp"
#include "fluctus/core/units.hpp"

using namespace fluctus;

TEST(Log, LevelsAndWarnings) {
  std::ostringstream out, err;
  core::Log quiet(core::Comm::world(), core::LogLevel::kQuiet, out, err);
  quiet.info("hidden");
  quiet.warn("shown");
  core::Log debug(core::Comm::world(), core::LogLevel::kDebug, out, err);
  debug.debug("dbg");
  EXPECT_EQ(out.str(), "dbg\n");
  EXPECT_EQ(err.str(), "warning: shown\n");
  EXPECT_EQ(core::parse_log_level("info"), core::LogLevel::kInfo);
  EXPECT_THROW((void)core::parse_log_level("loud"), Error);
}

TEST(Progress, LineIsParseableKeyValuePairs) {
  const std::string line = core::Progress::format(200, 2.0, 1.25e-3, 12.5, {{"mass", 1.0}, {"energy", -0.5}});
  EXPECT_EQ(line,
            "progress step=200 time=2.000000e+00 wall_per_step=1.250e-03 steps_per_s=800 eta_s=12.5 "
            "mass=1.0000000000e+00 energy=-5.0000000000e-01");
  // Every field after the tag is key=value with a number.
  std::istringstream in(line.substr(9));
  const std::regex kv(R"(([a-z_.]+)=([-+0-9.e]+))");
  for (std::string field; in >> field;) EXPECT_TRUE(std::regex_match(field, kv)) << field;
}

TEST(Progress, DueEveryNAndAtTheEnd) {
  std::ostringstream out, err;
  core::Log log(core::Comm::world(), core::LogLevel::kInfo, out, err);
  core::Progress p(log, 10, 0, 25);
  EXPECT_FALSE(p.due(9));
  EXPECT_TRUE(p.due(10));
  EXPECT_TRUE(p.due(25));
  p.report(10, 1.0, {{"x", 2.0}});
  EXPECT_EQ(out.str().rfind("progress step=10 time=1.000000e+00 ", 0), 0u) << out.str();
  EXPECT_NE(out.str().find(" x=2.0000000000e+00\n"), std::string::npos);
  core::Progress off(log, 0, 0, 25);
  EXPECT_FALSE(off.due(10));
}

TEST(Timers, TableListsPartsUnderTheirPhase) {
  core::Timers t;
  t.add(t.phase("output"), 1.0);
  t.add(t.phase("llns.fluxes"), 2.0);
  t.add(t.phase("llns"), 3.0);
  { auto s = t.scope("llns.rng"); }
  EXPECT_DOUBLE_EQ(t.seconds("llns"), 3.0);
  const std::string table = t.table(core::Comm::world(), 10.0);
  const auto llns = table.find("\nllns "), fluxes = table.find("\n  .fluxes "), out = table.find("\noutput ");
  ASSERT_NE(llns, std::string::npos) << table;
  ASSERT_NE(fluxes, std::string::npos) << table;
  EXPECT_LT(llns, fluxes);
  EXPECT_LT(fluxes, out);
  EXPECT_NE(table.find("30.0"), std::string::npos) << table;  // 3 s of 10 s
  EXPECT_NE(table.find("total (wall)"), std::string::npos);
}

TEST(Units, ReducedAndSI) {
  const core::UnitSystem reduced;
  EXPECT_FALSE(reduced.has_si());
  EXPECT_EQ(reduced.name(), "reduced");
  EXPECT_EQ(reduced.unit_SI(core::dimension::kMassDensity), 1.0);
  // Argon: m = 6.63e-26 kg, d = 3.66e-10 m, T = 273 K: time unit d sqrt(m/kT) = 1.53e-12 s.
  const core::UnitSystem argon{6.63e-26, 3.66e-10, 273.0};
  EXPECT_TRUE(argon.has_si());
  EXPECT_NEAR(argon.time_SI(), 3.66e-10 * std::sqrt(6.63e-26 / (1.380649e-23 * 273.0)), 1e-24);
  EXPECT_NEAR(argon.unit_SI(core::dimension::kMassDensity), 6.63e-26 / std::pow(3.66e-10, 3), 1e-6);
  EXPECT_NEAR(argon.unit_SI(core::dimension::kVelocity), 3.66e-10 / argon.time_SI(), 1e-9);
}
