// Deck configuration: schema declaration, parsing, validation messages (exact
// text, line and column), command-line overrides, defaults, resolved deck.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "fluctus/core/config.hpp"
#include "fluctus/core/error.hpp"

using fluctus::Error;
using fluctus::ErrorKind;
using fluctus::core::Config;
using fluctus::core::KeySpec;
using fluctus::core::Schema;
using fluctus::core::ValueType;

namespace {

// A schema shaped like the driver's: every value type, required keys,
// inclusive and exclusive ranges, choices.
Schema make_schema() {
  Schema s;
  s.section("run", "time stepping").section("grid", "the mesh").section("output", "files written");
  s.add({.path = "run.steps", .type = ValueType::kInt, .min = 0, .units = "1", .doc = "steps to run"});
  s.add({.path = "run.dt",
         .type = ValueType::kDouble,
         .default_value = 0.01,
         .min = 0.0,
         .min_exclusive = true,
         .units = "time",
         .doc = "time step"});
  s.add({.path = "run.seed", .type = ValueType::kInt, .default_value = std::int64_t{42}, .min = 0});
  s.add({.path = "run.scheme",
         .type = ValueType::kString,
         .default_value = std::string("collocated"),
         .choices = {"collocated", "staggered"}});
  s.add({.path = "run.verbose", .type = ValueType::kBool, .default_value = false});
  s.add({.path = "grid.cells", .type = ValueType::kInt3, .min = 1, .units = "1"});
  s.add({.path = "grid.length",
         .type = ValueType::kDouble3,
         .default_value = std::array<double, 3>{1.0, 1.0, 1.0},
         .min = 0.0,
         .min_exclusive = true,
         .units = "length"});
  s.add({.path = "grid.periodic",
         .type = ValueType::kBool3,
         .default_value = std::array<bool, 3>{true, true, true}});
  s.add({.path = "grid.cfl", .type = ValueType::kDouble, .default_value = 0.5, .min = 0.0, .max = 1.0});
  s.add({.path = "output.dir", .type = ValueType::kString, .default_value = std::string("out")});
  s.add({.path = "output.fields",
         .type = ValueType::kStringArray,
         .default_value = std::vector<std::string>{"rho", "u"}});
  s.add({.path = "output.every", .type = ValueType::kInt, .default_value = std::int64_t{100}, .min = 1});
  return s;
}

constexpr const char* kGoodDeck = R"(# fluctus test deck
[run]
steps = 1000
dt = 0.005
scheme = "staggered"

[grid]
cells = [16, 8, 1]
length = [2, 1.5, 1]

[output]
fields = ["rho", "T"]
)";

// The smallest valid deck: the two required keys.
constexpr const char* kMinimal = "[run]\nsteps = 10\n[grid]\ncells = [4, 4, 4]\n";
// Its two sections, to build bad decks from.
const std::string kRun = "[run]\nsteps = 10\n";
const std::string kGrid = "[grid]\ncells = [4, 4, 4]\n";

// Parses, applies overrides, validates; returns the full what() of the first
// error (which must be a kConfig error), or "no error".
std::string deck_error(const std::string& deck, const std::vector<std::string>& sets = {}) {
  try {
    Config c = Config::from_string(deck, "deck.toml");
    for (const auto& s : sets) c.set(s);
    c.validate(make_schema());
  } catch (const Error& e) {
    if (e.kind() != ErrorKind::kConfig) return std::string("wrong kind: ") + e.what();
    return e.what();
  }
  return "no error";
}

Config good_config() {
  Config c = Config::from_string(kGoodDeck, "deck.toml");
  c.validate(make_schema());
  return c;
}

}  // namespace

TEST(ConfigSchema, Expectations) {
  const Schema s = make_schema();
  EXPECT_EQ(s.find("run.steps")->expectation(), "an integer >= 0");
  EXPECT_EQ(s.find("run.dt")->expectation(), "a number > 0");
  EXPECT_EQ(s.find("grid.cfl")->expectation(), "a number in [0, 1]");
  EXPECT_EQ(s.find("run.verbose")->expectation(), "a boolean");
  EXPECT_EQ(s.find("output.dir")->expectation(), "a string");
  EXPECT_EQ(s.find("run.scheme")->expectation(), "one of 'collocated', 'staggered'");
  EXPECT_EQ(s.find("grid.cells")->expectation(), "an array of 3 integers >= 1");
  EXPECT_EQ(s.find("grid.length")->expectation(), "an array of 3 numbers > 0");
  EXPECT_EQ(s.find("grid.periodic")->expectation(), "an array of 3 booleans");
  EXPECT_EQ(s.find("output.fields")->expectation(), "an array of strings");
  const KeySpec exclusive{.path = "a.b", .type = ValueType::kDouble, .min = 0.0, .max = 2.5,
                          .min_exclusive = true};
  EXPECT_EQ(exclusive.expectation(), "a number in (0, 2.5]");
  const KeySpec at_most{.path = "a.b", .type = ValueType::kInt, .max = 8};
  EXPECT_EQ(at_most.expectation(), "an integer <= 8");
  EXPECT_TRUE(s.find("grid.cells")->required());
  EXPECT_FALSE(s.find("grid.cfl")->required());
  EXPECT_EQ(s.find("grid.nope"), nullptr);
  EXPECT_TRUE(s.has_section("output"));
  EXPECT_FALSE(s.has_section("Output"));
}

TEST(ConfigSchema, DeclarationErrors) {
  Schema s;
  s.section("run", "time stepping");
  // A key before its section, a duplicate, a key that is also a table, a
  // default of the wrong type or outside its own range: programming errors.
  EXPECT_THROW(s.add({.path = "grid.cells", .type = ValueType::kInt3}), Error);
  s.add({.path = "run.steps", .type = ValueType::kInt});
  EXPECT_THROW(s.add({.path = "run.steps", .type = ValueType::kInt}), Error);
  EXPECT_THROW(s.add({.path = "run.steps.x", .type = ValueType::kInt}), Error);
  EXPECT_THROW(s.add({.path = "nosection", .type = ValueType::kInt}), Error);
  EXPECT_THROW(s.add({.path = "run.dt", .type = ValueType::kDouble, .default_value = std::string("x")}),
               Error);
  EXPECT_THROW(s.add({.path = "run.dt", .type = ValueType::kDouble, .default_value = -1.0, .min = 0.0}),
               Error);
  try {
    s.add({.path = "run.steps", .type = ValueType::kInt});
    FAIL() << "duplicate accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "Schema: key 'run.steps' declared twice");
    EXPECT_EQ(e.kind(), ErrorKind::kRuntime);
  }
  // An integer default for a number key is converted, not rejected.
  s.add({.path = "run.dt", .type = ValueType::kDouble, .default_value = std::int64_t{1}});
  EXPECT_DOUBLE_EQ(std::get<double>(*s.find("run.dt")->default_value), 1.0);
  // Re-declaring a section (two components sharing it) is allowed.
  s.section("run", "");
  EXPECT_EQ(s.sections().size(), 1u);
}

TEST(Config, GoodDeckValuesAndDefaults) {
  const Config c = good_config();
  EXPECT_EQ(c.get_int("run.steps"), 1000);
  EXPECT_DOUBLE_EQ(c.get_double("run.dt"), 0.005);
  EXPECT_EQ(c.get_string("run.scheme"), "staggered");
  EXPECT_EQ(c.get_int3("grid.cells"), (std::array<int, 3>{16, 8, 1}));
  // Integers in a number array are accepted and converted.
  EXPECT_EQ(c.get_double3("grid.length"), (std::array<double, 3>{2.0, 1.5, 1.0}));
  EXPECT_EQ(c.get_strings("output.fields"), (std::vector<std::string>{"rho", "T"}));
  // Defaults.
  EXPECT_EQ(c.get_int("run.seed"), 42);
  EXPECT_FALSE(c.get_bool("run.verbose"));
  EXPECT_EQ(c.get_bool3("grid.periodic"), (std::array<bool, 3>{true, true, true}));
  EXPECT_DOUBLE_EQ(c.get_double("grid.cfl"), 0.5);
  EXPECT_EQ(c.get_string("output.dir"), "out");
  EXPECT_EQ(c.get_int("output.every"), 100);
  EXPECT_TRUE(c.has("output.dir"));
  EXPECT_FALSE(c.has("output.nope"));
  EXPECT_EQ(c.source_name(), "deck.toml");
  EXPECT_EQ(c.source_text(), kGoodDeck);
  EXPECT_TRUE(c.overrides().empty());
}

TEST(Config, IntegerForNumberIsConverted) {
  Config c = Config::from_string("[run]\nsteps = 1\ndt = 2\n[grid]\ncells = [1, 1, 1]\n", "d");
  c.validate(make_schema());
  EXPECT_DOUBLE_EQ(c.get_double("run.dt"), 2.0);
  EXPECT_NE(c.resolved_toml().find("dt = 2.0\n"), std::string::npos);
}

TEST(Config, SectionsInOrderOfAppearance) {
  Config c = Config::from_string("[output]\ndir = \"x\"\n[run]\nsteps = 1\n[grid]\ncells = [1, 1, 1]\n",
                                 "deck.toml");
  EXPECT_EQ(c.sections(), (std::vector<std::string>{"output", "run", "grid"}));
  Config d = Config::from_string(kMinimal, "deck.toml");
  d.validate(make_schema());
  // Sections are the deck's: defaults filled into [output] do not add it.
  EXPECT_EQ(d.sections(), (std::vector<std::string>{"run", "grid"}));
  EXPECT_TRUE(d.has_section("grid"));
  EXPECT_FALSE(d.has_section("output"));
  EXPECT_TRUE(d.has("output.dir"));
  d.set("output.dir=results");
  EXPECT_EQ(d.sections(), (std::vector<std::string>{"run", "grid", "output"}));
}

TEST(Config, ResolvedTomlIsCompleteSortedAndRoundTrips) {
  const Config c = good_config();
  const std::string text = c.resolved_toml();
  EXPECT_EQ(text,
            "[grid]\n"
            "cells = [16, 8, 1]\n"
            "cfl = 0.5\n"
            "length = [2.0, 1.5, 1.0]\n"
            "periodic = [true, true, true]\n"
            "\n"
            "[output]\n"
            "dir = \"out\"\n"
            "every = 100\n"
            "fields = [\"rho\", \"T\"]\n"
            "\n"
            "[run]\n"
            "dt = 0.005\n"
            "scheme = \"staggered\"\n"
            "seed = 42\n"
            "steps = 1000\n"
            "verbose = false\n");
  Config again = Config::from_string(text, "resolved.toml");
  again.validate(make_schema());
  EXPECT_EQ(again.resolved_toml(), text);
  EXPECT_EQ(again.get_int("run.steps"), 1000);
  EXPECT_EQ(again.get_double("run.dt"), 0.005);  // exact: shortest round-trip form
  EXPECT_EQ(again.get_int3("grid.cells"), c.get_int3("grid.cells"));
  EXPECT_EQ(again.get_double3("grid.length"), c.get_double3("grid.length"));
  EXPECT_EQ(again.get_bool3("grid.periodic"), c.get_bool3("grid.periodic"));
  EXPECT_EQ(again.get_strings("output.fields"), c.get_strings("output.fields"));
  EXPECT_EQ(again.get_string("output.dir"), "out");
  // The resolved deck's lines are its own.
  EXPECT_EQ(again.where("run.steps"), "resolved.toml:16:9");
}

TEST(Config, ResolvedTomlEscapesStringsAndKeepsDoublesExact) {
  Config c = Config::from_string(
      "[run]\nsteps = 1\ndt = 0.1\n[grid]\ncells = [1, 1, 1]\ncfl = 1e-7\n"
      "[output]\ndir = 'a \"quoted\" \\ path'\n",
      "deck.toml");
  c.validate(make_schema());
  const std::string text = c.resolved_toml();
  EXPECT_NE(text.find("dt = 0.1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("cfl = 1e-07\n"), std::string::npos) << text;
  EXPECT_NE(text.find("dir = \"a \\\"quoted\\\" \\\\ path\"\n"), std::string::npos) << text;
  Config again = Config::from_string(text, "r");
  again.validate(make_schema());
  EXPECT_EQ(again.get_string("output.dir"), "a \"quoted\" \\ path");
  EXPECT_EQ(again.get_double("grid.cfl"), 1e-7);
}

TEST(Config, WhereAndFail) {
  const Config c = good_config();
  EXPECT_EQ(c.where("grid.cells"), "deck.toml:8:9");
  EXPECT_EQ(c.where("run.steps"), "deck.toml:3:9");
  EXPECT_EQ(c.where("grid"), "deck.toml:7:1");
  EXPECT_EQ(c.where("run.seed"), "deck.toml");  // a default
  // Converted values (integers in a number array) keep their place.
  EXPECT_EQ(c.where("grid.length"), "deck.toml:9:10");
  try {
    c.fail("grid.cells", "16 x 8 x 1 cells cannot be split over 3 ranks");
    FAIL() << "fail() returned";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "deck.toml:8:9: grid.cells: 16 x 8 x 1 cells cannot be split over 3 ranks");
    EXPECT_EQ(e.where(), "deck.toml:8:9");
    EXPECT_EQ(e.message(), "grid.cells: 16 x 8 x 1 cells cannot be split over 3 ranks");
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
  }
  try {
    c.fail("run.seed", "must differ from the restart seed");
    FAIL() << "fail() returned";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "deck.toml: run.seed: must differ from the restart seed");
  }
}

TEST(Config, SetOverridesThenValidates) {
  Config c = Config::from_string(kGoodDeck, "deck.toml");
  c.set("grid.cells=[32, 32, 1]");
  c.set("run.dt = 0.25");
  c.set("output.dir=results/run 1");  // not TOML: taken as a string
  c.set("run.verbose=true");
  c.set("run.scheme=\"collocated\"");
  c.validate(make_schema());
  EXPECT_EQ(c.get_int3("grid.cells"), (std::array<int, 3>{32, 32, 1}));
  EXPECT_DOUBLE_EQ(c.get_double("run.dt"), 0.25);
  EXPECT_EQ(c.get_string("output.dir"), "results/run 1");
  EXPECT_TRUE(c.get_bool("run.verbose"));
  EXPECT_EQ(c.get_string("run.scheme"), "collocated");
  EXPECT_EQ(c.where("grid.cells"), "--set grid.cells=[32, 32, 1]");
  EXPECT_EQ(c.where("run.dt"), "--set run.dt = 0.25");
  EXPECT_EQ(c.where("run.steps"), "deck.toml:3:9");
  EXPECT_EQ(c.overrides(), (std::vector<std::string>{"grid.cells=[32, 32, 1]", "run.dt = 0.25",
                                                     "output.dir=results/run 1", "run.verbose=true",
                                                     "run.scheme=\"collocated\""}));
  // The source text is the deck as read, before overrides.
  EXPECT_EQ(c.source_text(), kGoodDeck);
  // A later override of the same key wins.
  c.set("grid.cells=[2, 2, 2]");
  EXPECT_EQ(c.get_int3("grid.cells"), (std::array<int, 3>{2, 2, 2}));
  EXPECT_EQ(c.where("grid.cells"), "--set grid.cells=[2, 2, 2]");
}

TEST(Config, SetCreatesSections) {
  Config c = Config::from_string("[run]\nsteps = 5\n", "deck.toml");
  c.set("grid.cells=[3, 4, 5]");
  c.validate(make_schema());
  EXPECT_EQ(c.get_int3("grid.cells"), (std::array<int, 3>{3, 4, 5}));
  EXPECT_TRUE(c.has_section("grid"));
  EXPECT_EQ(c.where("grid.cells"), "--set grid.cells=[3, 4, 5]");
  // Defaults filled into a section an override created are still defaults.
  EXPECT_EQ(c.where("grid.cfl"), "deck.toml");
}

TEST(Config, SetWholeTableAndTopLevelKey) {
  Config c = Config::from_string("[run]\nsteps = 5\n", "deck.toml");
  c.set("grid={ cells = [2, 2, 2], cfl = 0.25 }");
  c.validate(make_schema());
  EXPECT_EQ(c.get_int3("grid.cells"), (std::array<int, 3>{2, 2, 2}));
  EXPECT_DOUBLE_EQ(c.get_double("grid.cfl"), 0.25);
  EXPECT_EQ(c.where("grid.cells[1]"), "--set grid={ cells = [2, 2, 2], cfl = 0.25 }");
  EXPECT_EQ(deck_error(kRun + kGrid, {"steps=5"}),
            "--set steps=5: steps: unknown key (did you mean 'run.steps'?)");
  // A value that is not TOML and does not look like an array or string is text.
  EXPECT_EQ(deck_error(kRun + kGrid, {"run.scheme=stagered"}),
            "--set run.scheme=stagered: run.scheme: value 'stagered' is not allowed (expected one of "
            "'collocated', 'staggered')");
}

TEST(Config, DeeperPathsAndStringArrayChoices) {
  Schema s;
  s.section("physics", "the fluid");
  s.add({.path = "physics.gas.gamma", .type = ValueType::kDouble, .min = 1.0, .min_exclusive = true});
  s.add({.path = "physics.gas.mass", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
         .min_exclusive = true});
  s.add({.path = "physics.species",
         .type = ValueType::kStringArray,
         .default_value = std::vector<std::string>{"a"},
         .choices = {"a", "b"}});
  EXPECT_EQ(s.find("physics.species")->expectation(), "an array of strings, each one of 'a', 'b'");
  const auto error_of = [&](const std::string& deck) {
    try {
      Config c = Config::from_string(deck, "deck.toml");
      c.validate(s);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  Config c = Config::from_string("[physics.gas]\ngamma = 1.4\n", "deck.toml");
  c.validate(s);
  EXPECT_DOUBLE_EQ(c.get_double("physics.gas.gamma"), 1.4);
  EXPECT_DOUBLE_EQ(c.get_double("physics.gas.mass"), 1.0);
  EXPECT_EQ(c.where("physics.gas.gamma"), "deck.toml:2:9");
  EXPECT_EQ(c.resolved_toml(),
            "[physics]\nspecies = [\"a\"]\n\n[physics.gas]\ngamma = 1.4\nmass = 1.0\n");
  EXPECT_EQ(error_of("[physics]\ngas = 3\n"),
            "deck.toml:2:7: physics.gas: wrong type: got an integer (expected a table)");
  EXPECT_EQ(error_of("[physics.gas]\ngama = 1.4\n"),
            "deck.toml:2:1: physics.gas.gama: unknown key (did you mean 'physics.gas.gamma'?)");
  EXPECT_EQ(error_of("[physics.gas]\nmass = 2\n"),
            "deck.toml:1:1: physics.gas.gamma: missing required key (expected a number > 1)");
  EXPECT_EQ(error_of("[physics]\nspecies = [\"a\", \"c\"]\n[physics.gas]\ngamma = 2\n"),
            "deck.toml:2:17: physics.species[1]: value 'c' is not allowed (expected an array of "
            "strings, each one of 'a', 'b')");
}

TEST(Config, CopyAndMove) {
  const Config original = good_config();
  Config copy = original;
  copy.set("run.steps=7");
  copy.validate(make_schema());
  EXPECT_EQ(copy.get_int("run.steps"), 7);
  EXPECT_EQ(original.get_int("run.steps"), 1000);
  EXPECT_TRUE(original.overrides().empty());
  // Places survive the copy (toml++ does not copy source regions).
  EXPECT_EQ(copy.where("grid.cells"), "deck.toml:8:9");
  Config assigned = Config::from_string(kMinimal, "other.toml");
  assigned = copy;
  EXPECT_EQ(assigned.get_int("run.steps"), 7);
  EXPECT_EQ(assigned.source_name(), "deck.toml");
  Config moved = std::move(assigned);
  EXPECT_EQ(moved.get_int("run.steps"), 7);
  EXPECT_EQ(moved.where("run.steps"), "--set run.steps=7");
  Config move_assigned = Config::from_string(kMinimal, "x");
  move_assigned = std::move(moved);
  EXPECT_EQ(move_assigned.get_string("run.scheme"), "staggered");
  EXPECT_EQ(move_assigned.resolved_toml(), copy.resolved_toml());
}

TEST(Config, GetterProgrammingErrors) {
  const Config c = good_config();
  const auto kind_of = [](const auto& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.kind();
    }
    return ErrorKind::kNumerical;  // "did not throw"
  };
  EXPECT_EQ(kind_of([&] { (void)c.get_int("run.nope"); }), ErrorKind::kRuntime);
  EXPECT_EQ(kind_of([&] { (void)c.get_int("nosection.key"); }), ErrorKind::kRuntime);
  EXPECT_EQ(kind_of([&] { (void)c.get_int("run.dt"); }), ErrorKind::kRuntime);
  EXPECT_EQ(kind_of([&] { (void)c.get_string("grid.cells"); }), ErrorKind::kRuntime);
  EXPECT_EQ(kind_of([&] { (void)c.get_int3("grid.length"); }), ErrorKind::kRuntime);
  EXPECT_EQ(kind_of([&] { (void)c.get_bool3("grid.cells"); }), ErrorKind::kRuntime);
  try {
    (void)c.get_int("run.nope");
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "Config: key 'run.nope' is not in the deck (is it declared in the Schema, and was "
              "validate() called?)");
  }
  try {
    (void)c.get_int("run.dt");
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "Config: key 'run.dt' holds a floating-point number, not an integer");
  }
}

TEST(Config, FilesAndSyntaxErrorsNameThePath) {
  EXPECT_EQ([] {
    try {
      (void)Config::from_file("/nonexistent/dir/deck.toml");
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kConfig);
      return std::string(e.what());
    }
    return std::string("no error");
  }(),
            "/nonexistent/dir/deck.toml: cannot open deck file");
  const std::string path = testing::TempDir() + "fluctus_test_config_bad.toml";
  {
    std::ofstream out(path);
    out << "[run]\nsteps = 10\n[grid\n";
  }
  try {
    (void)Config::from_file(path);
    FAIL() << "syntax error accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              path + ":3:6: TOML syntax error: Error while parsing table header: expected ']', saw '\\n'");
  }
  {
    std::ofstream out(path);
    out << kGoodDeck;
  }
  Config c = Config::from_file(path);
  c.validate(make_schema());
  EXPECT_EQ(c.where("grid.cells"), path + ":8:9");
  EXPECT_EQ(c.source_name(), path);
  std::remove(path.c_str());
}

// Each bad deck gives one exact message: place, key path, what is wrong, and
// what was expected.
struct BadDeck {
  const char* name;
  std::string deck;
  std::vector<std::string> sets;
  std::string expected;
};

class ConfigBadDeck : public testing::TestWithParam<BadDeck> {};

TEST_P(ConfigBadDeck, ExactMessage) {
  const BadDeck& b = GetParam();
  EXPECT_EQ(deck_error(b.deck, b.sets), b.expected) << "deck:\n" << b.deck;
}

INSTANTIATE_TEST_SUITE_P(
    Messages, ConfigBadDeck,
    testing::Values(
        // --- TOML syntax
        BadDeck{"MissingBracket", "[run\nsteps = 1\n", {},
                "deck.toml:1:5: TOML syntax error: Error while parsing table header: expected ']', saw '\\n'"},
        BadDeck{"UnterminatedString", kRun + kGrid + "[output]\ndir = \"abc\n", {},
                "deck.toml:6:11: TOML syntax error: Error while parsing string: unescaped control "
                "characters other than TAB (U+0009) are explicitly prohibited"},
        BadDeck{"DuplicateKey", "[run]\nsteps = 1\nsteps = 2\n", {},
                "deck.toml:3:9: TOML syntax error: Error while parsing key-value pair: cannot redefine "
                "existing integer 'steps'"},
        // --- sections
        BadDeck{"UnknownSection", kRun + kGrid + "[particles]\nn = 5\n", {},
                "deck.toml:5:1: [particles]: unknown section (known sections: grid, output, run)"},
        BadDeck{"SectionTypo", kRun + "[gird]\ncells = [4, 4, 4]\n", {},
                "deck.toml:3:1: [gird]: unknown section (did you mean [grid]? known sections: grid, "
                "output, run)"},
        BadDeck{"SectionCase", kRun + "[Grid]\ncells = [4, 4, 4]\n", {},
                "deck.toml:3:1: [Grid]: unknown section (did you mean [grid]? known sections: grid, "
                "output, run)"},
        BadDeck{"ValueForSection", "grid = 5\n" + kRun, {},
                "deck.toml:1:8: grid: wrong type: got an integer (expected a table)"},
        // --- unknown keys
        BadDeck{"KeyTypo", kRun + "[grid]\ncels = [4, 4, 4]\n", {},
                "deck.toml:4:1: grid.cels: unknown key (did you mean 'grid.cells'?)"},
        BadDeck{"KeyInWrongSection", kRun + kGrid + "[output]\nseed = 3\n", {},
                "deck.toml:6:1: output.seed: unknown key (did you mean 'run.seed'?)"},
        BadDeck{"KeyUnknownNoSuggestion", kRun + kGrid + "colour = \"red\"\n", {},
                "deck.toml:5:1: grid.colour: unknown key (known keys in [grid]: cells, cfl, length, "
                "periodic)"},
        BadDeck{"KeyOutsideSection", "steps = 3\n" + kRun + kGrid, {},
                "deck.toml:1:1: steps: unknown key (did you mean 'run.steps'?)"},
        BadDeck{"UnknownSubtable", kRun + kGrid + "[grid.refine]\nlevels = 2\n", {},
                "deck.toml:5:7: grid.refine: unknown key (known keys in [grid]: cells, cfl, length, "
                "periodic)"},
        // --- wrong types
        BadDeck{"StringForInt", "[run]\nsteps = \"ten\"\n" + kGrid, {},
                "deck.toml:2:9: run.steps: wrong type: got a string (expected an integer >= 0)"},
        BadDeck{"FloatForInt", "[run]\nsteps = 10.0\n" + kGrid, {},
                "deck.toml:2:9: run.steps: wrong type: got a floating-point number (expected an "
                "integer >= 0)"},
        BadDeck{"BoolForString", kRun + kGrid + "[output]\ndir = true\n", {},
                "deck.toml:6:7: output.dir: wrong type: got a boolean (expected a string)"},
        BadDeck{"StringForInt3", kRun + "[grid]\ncells = \"4 4 4\"\n", {},
                "deck.toml:4:9: grid.cells: wrong type: got a string (expected an array of 3 integers "
                ">= 1)"},
        BadDeck{"TableForValue", kRun + "[grid]\ncells = { x = 4 }\n", {},
                "deck.toml:4:9: grid.cells: wrong type: got a table (expected an array of 3 integers "
                ">= 1)"},
        BadDeck{"FloatInInt3", kRun + "[grid]\ncells = [4, 4.5, 4]\n", {},
                "deck.toml:4:13: grid.cells[1]: wrong type: got a floating-point number (expected an "
                "array of 3 integers >= 1)"},
        BadDeck{"StringInDouble3", kRun + kGrid + "length = [1, \"a\", 1]\n", {},
                "deck.toml:5:14: grid.length[1]: wrong type: got a string (expected an array of 3 "
                "numbers > 0)"},
        BadDeck{"IntInBool3", kRun + kGrid + "periodic = [true, 1, false]\n", {},
                "deck.toml:5:19: grid.periodic[1]: wrong type: got an integer (expected an array of 3 "
                "booleans)"},
        BadDeck{"StringForStringArray", kRun + kGrid + "[output]\nfields = \"rho\"\n", {},
                "deck.toml:6:10: output.fields: wrong type: got a string (expected an array of "
                "strings)"},
        BadDeck{"IntInStringArray", kRun + kGrid + "[output]\nfields = [\"rho\", 3]\n", {},
                "deck.toml:6:18: output.fields[1]: wrong type: got an integer (expected an array of "
                "strings)"},
        BadDeck{"DateForDouble", "[run]\nsteps = 1\ndt = 1979-05-27\n" + kGrid, {},
                "deck.toml:3:6: run.dt: wrong type: got a date (expected a number > 0)"},
        // --- ranges, lengths, choices
        BadDeck{"NegativeSteps", "[run]\nsteps = -5\n" + kGrid, {},
                "deck.toml:2:9: run.steps: value -5 out of range (expected an integer >= 0)"},
        BadDeck{"NegativeCells", kRun + "[grid]\ncells = [4, -4, 4]\n", {},
                "deck.toml:4:13: grid.cells[1]: value -4 out of range (expected an array of 3 "
                "integers >= 1)"},
        BadDeck{"ZeroCells", kRun + "[grid]\ncells = [8, 0, 8]\n", {},
                "deck.toml:4:13: grid.cells[1]: value 0 out of range (expected an array of 3 integers "
                ">= 1)"},
        BadDeck{"WrongLength", kRun + "[grid]\ncells = [8, 8]\n", {},
                "deck.toml:4:9: grid.cells: wrong length: got 2 elements (expected an array of 3 "
                "integers >= 1)"},
        BadDeck{"WrongLengthOne", kRun + "[grid]\ncells = [8]\n", {},
                "deck.toml:4:9: grid.cells: wrong length: got 1 element (expected an array of 3 "
                "integers >= 1)"},
        BadDeck{"Int3Overflow", kRun + "[grid]\ncells = [3000000000, 1, 1]\n", {},
                "deck.toml:4:10: grid.cells[0]: value 3000000000 out of range: exceeds 2147483647 "
                "(expected an array of 3 integers >= 1)"},
        BadDeck{"ExclusiveMin", "[run]\nsteps = 1\ndt = 0.0\n" + kGrid, {},
                "deck.toml:3:6: run.dt: value 0 out of range (expected a number > 0)"},
        BadDeck{"ZeroLength", kRun + kGrid + "length = [1, 1, 0]\n", {},
                "deck.toml:5:17: grid.length[2]: value 0 out of range (expected an array of 3 numbers "
                "> 0)"},
        BadDeck{"AboveMax", kRun + kGrid + "cfl = 1.5\n", {},
                "deck.toml:5:7: grid.cfl: value 1.5 out of range (expected a number in [0, 1])"},
        BadDeck{"NaN", "[run]\nsteps = 1\ndt = nan\n" + kGrid, {},
                "deck.toml:3:6: run.dt: value nan is not a finite number (expected a number > 0)"},
        BadDeck{"Infinity", kRun + kGrid + "cfl = -inf\n", {},
                "deck.toml:5:7: grid.cfl: value -inf is not a finite number (expected a number in "
                "[0, 1])"},
        BadDeck{"NotAChoice", "[run]\nsteps = 1\nscheme = \"stagered\"\n" + kGrid, {},
                "deck.toml:3:10: run.scheme: value 'stagered' is not allowed (expected one of "
                "'collocated', 'staggered')"},
        // --- required keys
        BadDeck{"MissingRequiredSectionPresent", kRun + "[grid]\ncfl = 0.3\n", {},
                "deck.toml:3:1: grid.cells: missing required key (expected an array of 3 integers >= "
                "1)"},
        BadDeck{"MissingRequiredNoSection", kRun, {},
                "deck.toml: grid.cells: missing required key (expected an array of 3 integers >= 1)"},
        // --- reading order: the first error in the file is the one reported
        BadDeck{"FirstErrorWins", "[run]\nsteps = -1\ndt = -1\n[grid]\ncels = 3\n", {},
                "deck.toml:2:9: run.steps: value -1 out of range (expected an integer >= 0)"},
        // --- command-line overrides
        BadDeck{"SetBadValue", kRun + kGrid, {"run.steps=-5"},
                "--set run.steps=-5: run.steps: value -5 out of range (expected an integer >= 0)"},
        BadDeck{"SetUnknownKey", kRun + kGrid, {"grid.cels=4"},
                "--set grid.cels=4: grid.cels: unknown key (did you mean 'grid.cells'?)"},
        BadDeck{"SetUnknownSection", kRun + kGrid, {"partcles.n=4"},
                "--set partcles.n=4: [partcles]: unknown section (known sections: grid, output, run)"},
        BadDeck{"SetNoEquals", kRun + kGrid, {"foo"}, "--set foo: expected key.path=value"},
        BadDeck{"SetEmptyKey", kRun + kGrid, {"=3"}, "--set =3: expected key.path=value"},
        BadDeck{"SetEmptyComponent", kRun + kGrid, {"grid..cells=3"},
                "--set grid..cells=3: expected key.path=value"},
        BadDeck{"SetWrongType", kRun + kGrid, {"run.steps=abc"},
                "--set run.steps=abc: run.steps: wrong type: got a string (expected an integer >= 0)"},
        BadDeck{"SetWrongLength", kRun + kGrid, {"grid.cells=[8,8]"},
                "--set grid.cells=[8,8]: grid.cells: wrong length: got 2 elements (expected an array "
                "of 3 integers >= 1)"},
        BadDeck{"SetElementOutOfRange", kRun + kGrid, {"grid.cells=[8,0,8]"},
                "--set grid.cells=[8,0,8]: grid.cells[1]: value 0 out of range (expected an array of 3 "
                "integers >= 1)"},
        BadDeck{"SetBrokenArray", kRun + kGrid, {"grid.cells=[8,8"},
                "--set grid.cells=[8,8: TOML syntax error: Error while parsing array: encountered "
                "end-of-file"},
        BadDeck{"SetIntoAValue", kRun + kGrid, {"run.steps.x=1"},
                "--set run.steps.x=1: run.steps: wrong type: got an integer (expected a table)"}),
    [](const testing::TestParamInfo<BadDeck>& info) { return std::string(info.param.name); });
