/// \file config.hpp
/// \brief Typed, validated TOML input decks: components declare their keys in a
/// Schema, and every deck is checked against it before anything runs.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace fluctus::core {

/// \brief Type of a deck value.
enum class ValueType {
  kBool,
  kInt,           ///< 64-bit integer
  kDouble,        ///< floating point; an integer literal is accepted and converted
  kString,
  kInt3,          ///< array of exactly 3 integers (x, y, z)
  kDouble3,       ///< array of exactly 3 numbers
  kBool3,         ///< array of exactly 3 booleans
  kStringArray,   ///< array of strings, any length
};

/// \brief A deck value of one of the ValueType types.
using Value = std::variant<bool, std::int64_t, double, std::string, std::array<std::int64_t, 3>,
                           std::array<double, 3>, std::array<bool, 3>, std::vector<std::string>>;

/// \brief The bound of every number key that declares none of its own: a
/// value in reduced units (or SI for units.*) beyond ±1e12 is a typo, and
/// keeping every input within it keeps the solvers' arithmetic (products of a
/// few inputs: volumes, collision rates, particle counts) finite.
inline constexpr double kMaxNumberMagnitude = 1e12;

/// \brief The largest deck file Config::from_file reads (bytes).
inline constexpr std::size_t kMaxDeckBytes = 4 * 1024 * 1024;

/// \brief Declaration of one allowed key: its dotted path, type, default (none =
/// required), allowed range or choices, units and meaning (for the reference docs).
struct KeySpec {
  std::string path{};  ///< dotted, e.g. "grid.cells"
  ValueType type = ValueType::kDouble;
  std::optional<Value> default_value{};  ///< absent: the key is required
  std::optional<double> min{};         ///< numbers and number arrays, element-wise
  std::optional<double> max{};         ///< unset: number keys are bounded by ±kMaxNumberMagnitude
  bool min_exclusive = false;          ///< value must be > min rather than >= min
  std::vector<std::string> choices{};  ///< strings: the allowed values (empty = any)
  std::string units{};                 ///< e.g. "length", "time", "1" for dimensionless
  std::string doc{};                   ///< one-sentence meaning

  [[nodiscard]] bool required() const { return !default_value.has_value(); }
  /// \brief "an array of 3 integers >= 1", "one of 'a', 'b'", ...: what a valid value looks like.
  [[nodiscard]] std::string expectation() const;
};

/// \brief The set of keys a deck may contain. Each component adds its own;
/// sections (top-level tables) are documented with section().
class Schema {
 public:
  /// \brief Declares a top-level table. Keys may only live in declared sections.
  Schema& section(std::string name, std::string doc);
  /// \brief Declares a key; its section must have been declared. Throws on a duplicate.
  Schema& add(KeySpec spec);

  [[nodiscard]] const KeySpec* find(std::string_view path) const;
  [[nodiscard]] bool has_section(std::string_view name) const;
  [[nodiscard]] const std::vector<KeySpec>& keys() const { return keys_; }
  [[nodiscard]] const std::vector<std::pair<std::string, std::string>>& sections() const {
    return sections_;
  }

 private:
  std::vector<std::pair<std::string, std::string>> sections_;
  std::vector<KeySpec> keys_;
};

/// \brief A parsed deck. Typical use: `from_file`, any number of `set`, then
/// `validate` against the full schema, then typed getters (which see defaults).
class Config {
 public:
  /// \throws Error (kConfig) `deck.toml:LINE:COL: TOML syntax error: ...` or a missing file.
  [[nodiscard]] static Config from_file(const std::string& path);
  /// \param source_name used in messages in place of a file name
  [[nodiscard]] static Config from_string(std::string_view text, std::string source_name);

  Config(Config&&) noexcept;
  Config& operator=(Config&&) noexcept;
  Config(const Config&);
  Config& operator=(const Config&);
  ~Config();

  /// \brief Applies a command-line override `key.path=value`; the value is TOML
  /// (`3`, `1.5`, `true`, `[8, 8, 1]`, `"text"`); a bare word is taken as a string.
  /// Errors name `--set key.path=value`.
  void set(std::string_view assignment);

  /// \brief Checks every key against `schema`: unknown keys or sections (with a
  /// "did you mean" for near misses), wrong types, values out of range or not
  /// among the choices, missing required keys. Then fills in every default, so
  /// the getters and resolved_toml() see the full deck.
  /// \throws Error (kConfig) `deck.toml:LINE:COL: key.path: what is wrong (expected ...)`
  void validate(const Schema& schema);

  [[nodiscard]] bool has(std::string_view path) const;
  /// \brief True if the deck (or a `set`) has a top-level table of this name;
  /// tables validate() creates only to hold defaults do not count.
  [[nodiscard]] bool has_section(std::string_view name) const;
  /// \brief Names of the deck's top-level tables, in the order they appear
  /// (then those first created by a `set`, in order).
  [[nodiscard]] std::vector<std::string> sections() const;

  [[nodiscard]] bool get_bool(std::string_view path) const;
  [[nodiscard]] std::int64_t get_int(std::string_view path) const;
  [[nodiscard]] double get_double(std::string_view path) const;
  [[nodiscard]] std::string get_string(std::string_view path) const;
  [[nodiscard]] std::array<int, 3> get_int3(std::string_view path) const;
  [[nodiscard]] std::array<double, 3> get_double3(std::string_view path) const;
  [[nodiscard]] std::array<bool, 3> get_bool3(std::string_view path) const;
  [[nodiscard]] std::vector<std::string> get_strings(std::string_view path) const;

  /// \brief Where a key was given: `deck.toml:12:1`, `--set grid.cells=...`, or
  /// `deck.toml` for a default. For errors found after validation. An array
  /// element is named `grid.cells[1]`; a table by its header line.
  [[nodiscard]] std::string where(std::string_view path) const;
  /// \brief Throws Error (kConfig) located at `path`: `where(path): path: message`.
  [[noreturn]] void fail(std::string_view path, const std::string& message) const;

  /// \brief The deck with every default filled in, as TOML text (sorted tables).
  [[nodiscard]] std::string resolved_toml() const;
  /// \brief The file name (or source name) the deck came from.
  [[nodiscard]] const std::string& source_name() const;
  /// \brief The deck text as read, before overrides.
  [[nodiscard]] const std::string& source_text() const;
  /// \brief The overrides applied, in order (`key=value`).
  [[nodiscard]] const std::vector<std::string>& overrides() const;

 private:
  Config();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fluctus::core
