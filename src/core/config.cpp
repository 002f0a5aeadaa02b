/// \file config.cpp
/// \brief Deck parsing (toml++), schema checks with located messages, overrides
/// and the resolved deck.
#include "fluctus/core/config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <tuple>
#include <utility>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

namespace {

// ---------------------------------------------------------------- text helpers

// Shortest text that reads back as the same double (so "0.1", not
// "0.10000000000000001"); used in messages and in the resolved deck.
std::string format_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), x);
  return std::string(buf, res.ptr);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

// Optimal-string-alignment distance: Levenshtein plus adjacent transpositions,
// so "gird" is one edit from "grid" (the commonest typo).
std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size();
  const std::size_t m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1, 0));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

// Score of `candidate` as a correction of `given`: 0 for a case-insensitive
// match, else the edit distance; nullopt when too far to be a plausible typo
// (more than 2 edits, or as many edits as the candidate has letters).
std::optional<std::size_t> typo_score(std::string_view given, std::string_view candidate) {
  const std::string g = lower(given);
  const std::string c = lower(candidate);
  if (g == c) return 0;
  const std::size_t d = edit_distance(g, c);
  if (d <= 2 && d < c.size()) return d;
  return std::nullopt;
}

bool is_bare_key(std::string_view s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(first, last - first + 1));
}

std::vector<std::string> split_path(std::string_view path) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    parts.emplace_back(path.substr(start, dot == std::string_view::npos ? dot : dot - start));
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return parts;
}

std::string join(const std::vector<std::string>& items, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += sep;
    out += items[i];
  }
  return out;
}

// Splits "a.b.c" into ("a.b", "c"); a top-level key has an empty parent.
std::pair<std::string, std::string> parent_and_leaf(std::string_view path) {
  const auto dot = path.rfind('.');
  if (dot == std::string_view::npos) return {"", std::string(path)};
  return {std::string(path.substr(0, dot)), std::string(path.substr(dot + 1))};
}

// True if `path` is `root` or lies inside it ("grid.cells" covers
// "grid.cells[1]" and "grid.cells.x" but not "grid.cellsx").
bool covers(std::string_view root, std::string_view path) {
  if (path.size() < root.size() || path.substr(0, root.size()) != root) return false;
  return path.size() == root.size() || path[root.size()] == '.' || path[root.size()] == '[';
}

std::string type_phrase(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a floating-point number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    case toml::node_type::none: break;
  }
  return "nothing";
}

std::string quoted_list(const std::vector<std::string>& items) {
  std::vector<std::string> q;
  q.reserve(items.size());
  for (const auto& s : items) q.push_back("'" + s + "'");
  return join(q, ", ");
}

std::string range_text(const KeySpec& spec) {
  if (spec.min && spec.max) {
    return std::string(" in ") + (spec.min_exclusive ? "(" : "[") + format_number(*spec.min) +
           ", " + format_number(*spec.max) + "]";
  }
  if (spec.min) return (spec.min_exclusive ? " > " : " >= ") + format_number(*spec.min);
  if (spec.max) return " <= " + format_number(*spec.max);
  return {};
}

bool in_range(const KeySpec& spec, double x) {
  if (spec.min && (x < *spec.min || (spec.min_exclusive && x == *spec.min))) return false;
  if (spec.max && x > *spec.max) return false;
  return true;
}

const char* type_name(ValueType type) {
  switch (type) {
    case ValueType::kBool: return "kBool";
    case ValueType::kInt: return "kInt";
    case ValueType::kDouble: return "kDouble";
    case ValueType::kString: return "kString";
    case ValueType::kInt3: return "kInt3";
    case ValueType::kDouble3: return "kDouble3";
    case ValueType::kBool3: return "kBool3";
    case ValueType::kStringArray: return "kStringArray";
  }
  return "?";
}

// ------------------------------------------------------------- value checking

// Called with (path of the offending node, message without the path).
using Report = std::function<void(const std::string&, const std::string&)>;

void check_scalar(const KeySpec& spec, ValueType scalar, const toml::node& node,
                  const std::string& path, const Report& report) {
  const std::string expected = " (expected " + spec.expectation() + ")";
  const auto wrong_type = [&] { report(path, "wrong type: got " + type_phrase(node) + expected); };
  switch (scalar) {
    case ValueType::kBool:
      if (!node.is_boolean()) wrong_type();
      return;
    case ValueType::kInt: {
      if (!node.is_integer()) return wrong_type();
      const std::int64_t v = node.as_integer()->get();
      if (!in_range(spec, static_cast<double>(v))) {
        return report(path, "value " + std::to_string(v) + " out of range" + expected);
      }
      // kInt3 is read as int (cell counts, rank grids): the deck must not overflow it.
      if (spec.type == ValueType::kInt3 && v > INT_MAX) {
        report(path, "value " + std::to_string(v) + " out of range: exceeds " +
                         std::to_string(INT_MAX) + expected);
      } else if (spec.type == ValueType::kInt3 && v < INT_MIN) {
        report(path, "value " + std::to_string(v) + " out of range: below " +
                         std::to_string(INT_MIN) + expected);
      }
      return;
    }
    case ValueType::kDouble: {
      double x = 0.0;
      if (node.is_floating_point()) {
        x = node.as_floating_point()->get();
      } else if (node.is_integer()) {
        x = static_cast<double>(node.as_integer()->get());
      } else {
        return wrong_type();
      }
      if (!std::isfinite(x)) {
        return report(path, "value " + format_number(x) + " is not a finite number" + expected);
      }
      if (!in_range(spec, x)) return report(path, "value " + format_number(x) + " out of range" + expected);
      if (std::abs(x) > kMaxNumberMagnitude && !spec.max)
        report(path, "value " + format_number(x) + " out of range (every number key without bounds of its own " +
                         "lies in [-1e12, 1e12])");
      return;
    }
    case ValueType::kString: {
      if (!node.is_string()) return wrong_type();
      const std::string& s = node.as_string()->get();
      if (!spec.choices.empty() &&
          std::find(spec.choices.begin(), spec.choices.end(), s) == spec.choices.end()) {
        report(path, "value '" + s + "' is not allowed" + expected);
      }
      return;
    }
    default:
      return;
  }
}

void check_value(const KeySpec& spec, const toml::node& node, const std::string& path,
                 const Report& report) {
  ValueType element = spec.type;
  bool fixed3 = false;
  switch (spec.type) {
    case ValueType::kInt3: element = ValueType::kInt; fixed3 = true; break;
    case ValueType::kDouble3: element = ValueType::kDouble; fixed3 = true; break;
    case ValueType::kBool3: element = ValueType::kBool; fixed3 = true; break;
    case ValueType::kStringArray: element = ValueType::kString; break;
    default: return check_scalar(spec, spec.type, node, path, report);
  }
  const std::string expected = " (expected " + spec.expectation() + ")";
  const toml::array* array = node.as_array();
  if (array == nullptr) return report(path, "wrong type: got " + type_phrase(node) + expected);
  if (fixed3 && array->size() != 3) {
    return report(path, "wrong length: got " + std::to_string(array->size()) +
                            (array->size() == 1 ? " element" : " elements") + expected);
  }
  for (std::size_t i = 0; i < array->size(); ++i) {
    check_scalar(spec, element, *array->get(i), path + "[" + std::to_string(i) + "]", report);
  }
}

// ------------------------------------------------------------ node building

// Inserts a copy of `node` (of any concrete type) under `key`.
void insert_copy(toml::table& table, std::string_view key, const toml::node& node) {
  node.visit([&](const auto& concrete) { table.insert_or_assign(key, concrete); });
}

void insert_value(toml::table& table, std::string_view key, const Value& value) {
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::vector<std::string>>) {
          toml::array a;
          for (const auto& s : v) a.push_back(s);
          table.insert_or_assign(key, std::move(a));
        } else if constexpr (std::is_same_v<T, std::array<std::int64_t, 3>> ||
                             std::is_same_v<T, std::array<double, 3>> ||
                             std::is_same_v<T, std::array<bool, 3>>) {
          toml::array a;
          for (const auto& x : v) a.push_back(x);
          table.insert_or_assign(key, std::move(a));
        } else {
          table.insert_or_assign(key, v);
        }
      },
      value);
}

// Which Value alternative a type stores (its variant index).
std::size_t value_index(ValueType type) {
  switch (type) {
    case ValueType::kBool: return 0;
    case ValueType::kInt: return 1;
    case ValueType::kDouble: return 2;
    case ValueType::kString: return 3;
    case ValueType::kInt3: return 4;
    case ValueType::kDouble3: return 5;
    case ValueType::kBool3: return 6;
    case ValueType::kStringArray: return 7;
  }
  return 0;
}

// ------------------------------------------------------------ resolved deck

void emit_key(std::ostream& os, std::string_view key) {
  if (is_bare_key(key)) {
    os << key;
  } else {
    os << toml::toml_formatter{toml::value<std::string>{std::string(key)},
                               toml::format_flags::allow_unicode_strings};
  }
}

void emit_inline(std::ostream& os, const toml::node& node);

void emit_inline_table(std::ostream& os, const toml::table& table) {
  os << "{ ";
  bool first = true;
  for (auto&& [k, v] : table) {
    if (!first) os << ", ";
    first = false;
    emit_key(os, k.str());
    os << " = ";
    emit_inline(os, v);
  }
  os << (first ? "}" : " }");
}

void emit_inline(std::ostream& os, const toml::node& node) {
  if (const auto* t = node.as_table()) return emit_inline_table(os, *t);
  if (const auto* a = node.as_array()) {
    os << "[";
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (i > 0) os << ", ";
      emit_inline(os, *a->get(i));
    }
    os << "]";
    return;
  }
  if (const auto* d = node.as_floating_point()) {
    // toml++ prints doubles with 17 digits; the shortest exact form reads better.
    std::string s = format_number(d->get());
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    os << s;
    return;
  }
  os << toml::toml_formatter{node, toml::format_flags::allow_unicode_strings};
}

void emit_table(std::ostream& os, const toml::table& table, const std::string& header,
                bool& wrote_any) {
  bool has_values = false;
  bool has_tables = false;
  for (auto&& [k, v] : table) (v.is_table() ? has_tables : has_values) = true;
  if (!header.empty() && (has_values || !has_tables)) {
    if (wrote_any) os << "\n";
    os << "[" << header << "]\n";
    wrote_any = true;
  }
  for (auto&& [k, v] : table) {
    if (v.is_table()) continue;
    emit_key(os, k.str());
    os << " = ";
    emit_inline(os, v);
    os << "\n";
    wrote_any = true;
  }
  for (auto&& [k, v] : table) {
    if (!v.is_table()) continue;
    std::ostringstream key;
    emit_key(key, k.str());
    emit_table(os, *v.as_table(), header.empty() ? key.str() : header + "." + key.str(), wrote_any);
  }
}

}  // namespace

// ================================================================== KeySpec

std::string KeySpec::expectation() const {
  switch (type) {
    case ValueType::kBool: return "a boolean";
    case ValueType::kInt: return "an integer" + range_text(*this);
    case ValueType::kDouble: return "a number" + range_text(*this);
    case ValueType::kString:
      return choices.empty() ? "a string" : "one of " + quoted_list(choices);
    case ValueType::kInt3: return "an array of 3 integers" + range_text(*this);
    case ValueType::kDouble3: return "an array of 3 numbers" + range_text(*this);
    case ValueType::kBool3: return "an array of 3 booleans";
    case ValueType::kStringArray:
      return choices.empty() ? "an array of strings"
                             : "an array of strings, each one of " + quoted_list(choices);
  }
  return "a value";
}

// =================================================================== Schema

Schema& Schema::section(std::string name, std::string doc) {
  if (!is_bare_key(name)) {
    throw Error("Schema: section name '" + name + "' must be a bare TOML key (letters, digits, _, -)");
  }
  // Several components may share a section: a second declaration only adds a
  // missing doc string.
  for (auto& [n, d] : sections_) {
    if (n == name) {
      if (d.empty()) d = std::move(doc);
      return *this;
    }
  }
  sections_.emplace_back(std::move(name), std::move(doc));
  return *this;
}

Schema& Schema::add(KeySpec spec) {
  const std::vector<std::string> parts = split_path(spec.path);
  if (parts.size() < 2 || !std::all_of(parts.begin(), parts.end(), is_bare_key)) {
    throw Error("Schema: key '" + spec.path + "' must be a dotted path section.key of bare TOML keys");
  }
  if (!has_section(parts.front())) {
    throw Error("Schema: key '" + spec.path + "' is in undeclared section [" + parts.front() +
                "]; declare it with Schema::section first");
  }
  for (const auto& k : keys_) {
    if (k.path == spec.path) throw Error("Schema: key '" + spec.path + "' declared twice");
    if (covers(k.path, spec.path) || covers(spec.path, k.path)) {
      throw Error("Schema: key '" + spec.path + "' conflicts with key '" + k.path +
                  "' (a key cannot also be a table)");
    }
  }
  const bool is_string = spec.type == ValueType::kString || spec.type == ValueType::kStringArray;
  if (!spec.choices.empty() && !is_string) {
    throw Error("Schema: key '" + spec.path + "' has choices but is not a string key");
  }
  if (spec.default_value) {
    Value& v = *spec.default_value;
    // An integer default for a number key is a convenience (`Value{1}` picks int64).
    if (spec.type == ValueType::kDouble && std::holds_alternative<std::int64_t>(v)) {
      v = static_cast<double>(std::get<std::int64_t>(v));
    } else if (spec.type == ValueType::kDouble3 &&
               std::holds_alternative<std::array<std::int64_t, 3>>(v)) {
      const auto& a = std::get<std::array<std::int64_t, 3>>(v);
      v = std::array<double, 3>{static_cast<double>(a[0]), static_cast<double>(a[1]),
                                static_cast<double>(a[2])};
    }
    if (v.index() != value_index(spec.type)) {
      throw Error("Schema: default of '" + spec.path + "' does not hold a " +
                  type_name(spec.type) + " value");
    }
    toml::table probe;
    insert_value(probe, "v", v);
    std::string problem;
    check_value(spec, *probe.get("v"), spec.path, [&](const std::string& p, const std::string& m) {
      if (problem.empty()) problem = p + ": " + m;
    });
    if (!problem.empty()) throw Error("Schema: bad default: " + problem);
  }
  keys_.push_back(std::move(spec));
  return *this;
}

const KeySpec* Schema::find(std::string_view path) const {
  for (const auto& k : keys_) {
    if (k.path == path) return &k;
  }
  return nullptr;
}

bool Schema::has_section(std::string_view name) const {
  return std::any_of(sections_.begin(), sections_.end(),
                     [&](const auto& s) { return s.first == name; });
}

// =================================================================== Config

struct Config::Impl {
  struct Pos {
    std::uint32_t line = 0;
    std::uint32_t column = 0;
  };
  /// A place in the input, orderable so the first error in reading order wins:
  /// deck positions by line and column, then overrides in the order given,
  /// then places with no position (defaults, sections not in the deck).
  struct Place {
    int rank = 2;
    std::uint64_t a = 0;
    std::uint64_t b = 0;
    std::string text;
  };

  std::string source_name;
  std::string source_text;
  toml::table table;
  std::vector<std::string> overrides;
  // Positions are copied out of toml++ at parse time: toml++ drops source
  // regions when a table is copied, and validate() replaces converted nodes.
  std::map<std::string, Pos, std::less<>> value_pos;
  std::map<std::string, Pos, std::less<>> key_pos;
  // Subtrees set by an override (path, index into `overrides`).
  std::vector<std::pair<std::string, std::size_t>> override_roots;
  // Tables an override had to create: that exact path only, so defaults later
  // filled into them still read as defaults.
  std::map<std::string, std::size_t, std::less<>> override_made;
  // Top-level tables in order of appearance (toml++ tables are sorted maps).
  std::vector<std::string> section_order;

  void index(const toml::node& node, const std::string& path) {
    if (const auto* t = node.as_table()) {
      for (auto&& [k, v] : *t) {
        const std::string p = path.empty() ? std::string(k.str()) : path + "." + std::string(k.str());
        key_pos[p] = Pos{k.source().begin.line, k.source().begin.column};
        value_pos[p] = Pos{v.source().begin.line, v.source().begin.column};
        index(v, p);
      }
    } else if (const auto* a = node.as_array()) {
      for (std::size_t i = 0; i < a->size(); ++i) {
        const std::string p = path + "[" + std::to_string(i) + "]";
        const toml::node& e = *a->get(i);
        value_pos[p] = Pos{e.source().begin.line, e.source().begin.column};
        index(e, p);
      }
    }
  }

  [[nodiscard]] Place place(std::string_view path, bool of_key = false) const {
    std::size_t best_len = 0;
    std::optional<std::size_t> best;
    for (const auto& [root, idx] : override_roots) {
      if (covers(root, path) && (!best || root.size() >= best_len)) {
        best = idx;
        best_len = root.size();
      }
    }
    if (!best) {
      if (auto it = override_made.find(path); it != override_made.end()) best = it->second;
    }
    if (best) return Place{1, *best, 0, "--set " + overrides[*best]};
    const auto& map = of_key ? key_pos : value_pos;
    if (auto it = map.find(path); it != map.end() && it->second.line > 0) {
      return Place{0, it->second.line, it->second.column,
                   source_name + ":" + std::to_string(it->second.line) + ":" +
                       std::to_string(it->second.column)};
    }
    return Place{2, 0, 0, source_name};
  }

  [[nodiscard]] const toml::node* find(std::string_view path) const {
    const toml::node* node = &table;
    for (const auto& part : split_path(path)) {
      const auto* t = node->as_table();
      if (t == nullptr) return nullptr;
      node = t->get(part);
      if (node == nullptr) return nullptr;
    }
    return node;
  }

  [[nodiscard]] toml::table* find_table(std::string_view path) {
    if (path.empty()) return &table;
    auto* node = const_cast<toml::node*>(find(path));
    return node != nullptr ? node->as_table() : nullptr;
  }

  [[nodiscard]] const toml::node& require(std::string_view path) const {
    const toml::node* node = find(path);
    if (node == nullptr) {
      throw Error("Config: key '" + std::string(path) +
                  "' is not in the deck (is it declared in the Schema, and was validate() called?)");
    }
    return *node;
  }

  [[noreturn]] static void mismatch(std::string_view path, const toml::node& node,
                                    std::string_view wanted) {
    throw Error("Config: key '" + std::string(path) + "' holds " + type_phrase(node) + ", not " +
                std::string(wanted));
  }

  [[nodiscard]] const toml::array& require_array(std::string_view path, std::size_t size,
                                                 std::string_view wanted) const {
    const toml::node& node = require(path);
    const toml::array* a = node.as_array();
    if (a == nullptr || (size > 0 && a->size() != size)) mismatch(path, node, wanted);
    return *a;
  }
};

Config::Config() : impl_(std::make_unique<Impl>()) {}
Config::Config(Config&&) noexcept = default;
Config& Config::operator=(Config&&) noexcept = default;
Config::Config(const Config& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
Config& Config::operator=(const Config& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
Config::~Config() = default;

Config Config::from_file(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw Error(ErrorKind::kConfig, path, "not a regular file (a deck is a TOML text file)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::kConfig, path, "cannot open deck file");
  // Read at most one byte past the limit: a deck is a few kB of text.
  std::string text(kMaxDeckBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxDeckBytes)
    throw Error(ErrorKind::kConfig, path,
                "deck file larger than " + std::to_string(kMaxDeckBytes / (1024 * 1024)) + " MiB (a deck is a TOML text file)");
  return from_string(text, path);
}

Config Config::from_string(std::string_view text, std::string source_name) {
  Config config;
  Impl& impl = *config.impl_;
  impl.source_name = std::move(source_name);
  impl.source_text = std::string(text);
  try {
    impl.table = toml::parse(std::string_view(impl.source_text), std::string_view(impl.source_name));
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    std::string where = impl.source_name;
    if (begin.line > 0) {
      where += ":" + std::to_string(begin.line) + ":" + std::to_string(begin.column);
    }
    throw Error(ErrorKind::kConfig, where, "TOML syntax error: " + std::string(e.description()));
  }
  impl.index(impl.table, "");
  std::vector<std::tuple<std::uint32_t, std::uint32_t, std::string>> sections;
  for (auto&& [k, v] : impl.table) {
    if (v.is_table()) {
      sections.emplace_back(v.source().begin.line, v.source().begin.column, std::string(k.str()));
    }
  }
  std::sort(sections.begin(), sections.end());
  for (auto& s : sections) impl.section_order.push_back(std::move(std::get<2>(s)));
  return config;
}

void Config::set(std::string_view assignment) {
  Impl& impl = *impl_;
  const std::string label = "--set " + std::string(assignment);
  const auto eq = assignment.find('=');
  const std::string key = eq == std::string_view::npos ? std::string() : trim(assignment.substr(0, eq));
  const std::vector<std::string> parts = split_path(key);
  if (eq == std::string_view::npos || !std::all_of(parts.begin(), parts.end(), is_bare_key)) {
    throw Error(ErrorKind::kConfig, label, "expected key.path=value");
  }
  const std::string raw = trim(assignment.substr(eq + 1));

  // The value is TOML; anything that does not parse as one is taken as a
  // bare string (`--set output.dir=out`), unless it plainly tried to be an
  // array, table or quoted string, which gets the syntax error instead.
  toml::table parsed;
  bool is_toml = false;
  try {
    parsed = toml::parse("x = " + raw, std::string_view("--set"));
    is_toml = parsed.size() == 1 && parsed.get("x") != nullptr;
  } catch (const toml::parse_error& e) {
    if (!raw.empty() && std::string_view("[{\"'").find(raw.front()) != std::string_view::npos) {
      throw Error(ErrorKind::kConfig, label, "TOML syntax error: " + std::string(e.description()));
    }
  }
  if (!is_toml) {
    parsed.clear();
    parsed.insert_or_assign("x", raw);
  }

  // Walk to the parent table, creating the tables the override needs.
  const std::size_t index = impl.overrides.size();
  toml::table* parent = &impl.table;
  std::string path;
  std::vector<std::string> made;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    path = path.empty() ? parts[i] : path + "." + parts[i];
    toml::node* child = parent->get(parts[i]);
    if (child == nullptr) {
      parent->insert_or_assign(parts[i], toml::table{});
      child = parent->get(parts[i]);
      made.push_back(path);
    } else if (!child->is_table()) {
      throw Error(ErrorKind::kConfig, label,
                  path + ": wrong type: got " + type_phrase(*child) + " (expected a table)");
    }
    parent = child->as_table();
  }
  insert_copy(*parent, parts.back(), *parsed.get("x"));

  // Forget what the deck said about the replaced subtree.
  const auto erase_under = [&](auto& map) {
    for (auto it = map.begin(); it != map.end();) {
      it = covers(key, it->first) ? map.erase(it) : std::next(it);
    }
  };
  erase_under(impl.value_pos);
  erase_under(impl.key_pos);
  erase_under(impl.override_made);
  std::erase_if(impl.override_roots, [&](const auto& r) { return covers(key, r.first); });
  impl.override_roots.emplace_back(key, index);
  for (const auto& m : made) impl.override_made[m] = index;
  impl.overrides.emplace_back(assignment);
  const std::string& top = parts.front();
  if (impl.table.get(top)->is_table() &&
      std::find(impl.section_order.begin(), impl.section_order.end(), top) ==
          impl.section_order.end()) {
    impl.section_order.push_back(top);
  }
}

void Config::validate(const Schema& schema) {
  Impl& impl = *impl_;
  // A missing key is often the consequence of another error (a typo in its
  // name, a misspelt section), so it is reported only when nothing else is.
  struct Issue {
    bool missing;
    Impl::Place place;
    std::size_t seq;
    std::string message;
  };
  std::vector<Issue> issues;
  const auto add = [&](const std::string& path, bool of_key, const std::string& message) {
    issues.push_back(Issue{false, impl.place(path, of_key), issues.size(), message});
  };

  std::vector<std::string> section_names;
  for (const auto& s : schema.sections()) section_names.push_back(s.first);
  std::sort(section_names.begin(), section_names.end());
  const std::string known_sections = "known sections: " + join(section_names, ", ");

  // A path is an intermediate table if some declared key lies below it.
  const auto is_table_path = [&](const std::string& path) {
    if (path.find('.') == std::string::npos) return schema.has_section(path);
    return std::any_of(schema.keys().begin(), schema.keys().end(), [&](const KeySpec& k) {
      return k.path.size() > path.size() && covers(path, k.path);
    });
  };

  const auto unknown_key = [&](const std::string& path) {
    const auto [parent, leaf] = parent_and_leaf(path);
    // Best correction: a near miss among the keys of the same table, or the
    // same name in another table (a key put in the wrong section).
    const KeySpec* best = nullptr;
    std::size_t best_score = 0;
    std::vector<std::string> siblings;
    for (const KeySpec& k : schema.keys()) {
      const auto [kp, kl] = parent_and_leaf(k.path);
      std::optional<std::size_t> score;
      if (kp == parent) {
        siblings.push_back(kl);
        if (auto d = typo_score(leaf, kl)) score = 2 * *d;
      } else if (lower(kl) == lower(leaf)) {
        score = 1;
      }
      if (score && (best == nullptr || *score < best_score)) {
        best = &k;
        best_score = *score;
      }
    }
    std::string hint;
    if (best != nullptr) {
      hint = "did you mean '" + best->path + "'?";
    } else if (parent.empty()) {
      return add(path, true, path + ": unknown key outside any section (" + known_sections + ")");
    } else {
      std::sort(siblings.begin(), siblings.end());
      hint = "known keys in [" + parent + "]: " + join(siblings, ", ");
    }
    add(path, true, path + ": unknown key (" + hint + ")");
  };

  const auto report = [&](const std::string& p, const std::string& m) { add(p, false, p + ": " + m); };

  std::function<void(const toml::table&, const std::string&)> walk =
      [&](const toml::table& table, const std::string& prefix) {
        for (auto&& [k, node] : table) {
          const std::string path =
              prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
          if (const KeySpec* spec = prefix.empty() ? nullptr : schema.find(path)) {
            check_value(*spec, node, path, report);
          } else if (is_table_path(path)) {
            if (const auto* t = node.as_table()) {
              walk(*t, path);
            } else {
              add(path, false, path + ": wrong type: got " + type_phrase(node) + " (expected a table)");
            }
          } else if (prefix.empty() && node.is_table()) {
            const std::string name(k.str());
            const std::string* best = nullptr;
            std::size_t best_score = 0;
            for (const auto& s : section_names) {
              auto d = typo_score(name, s);
              if (d && (best == nullptr || *d < best_score)) {
                best = &s;
                best_score = *d;
              }
            }
            const std::string hint = best != nullptr ? "did you mean [" + *best + "]? " : "";
            add(path, false, "[" + name + "]: unknown section (" + hint + known_sections + ")");
          } else {
            unknown_key(path);
          }
        }
      };
  walk(impl.table, "");

  // Missing keys: required ones are errors located at the table that should
  // hold them; the others get their defaults once the deck is known good.
  std::vector<const KeySpec*> defaults;
  for (const KeySpec& spec : schema.keys()) {
    if (impl.find(spec.path) != nullptr) continue;
    const std::vector<std::string> parts = split_path(spec.path);
    std::string ancestor;
    std::string prefix;
    bool blocked = false;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      prefix = prefix.empty() ? parts[i] : prefix + "." + parts[i];
      const toml::node* node = impl.find(prefix);
      if (node == nullptr) break;
      if (!node->is_table()) {
        blocked = true;  // already reported as a wrong type
        break;
      }
      ancestor = prefix;
    }
    if (blocked) continue;
    if (spec.required()) {
      const Impl::Place where = ancestor.empty() ? Impl::Place{2, 0, 0, impl.source_name}
                                                 : impl.place(ancestor);
      issues.push_back(Issue{true, where, issues.size(),
                             spec.path + ": missing required key (expected " +
                                 spec.expectation() + ")"});
    } else {
      defaults.push_back(&spec);
    }
  }

  if (!issues.empty()) {
    const auto first = std::min_element(issues.begin(), issues.end(), [](const Issue& x, const Issue& y) {
      return std::tie(x.missing, x.place.rank, x.place.a, x.place.b, x.seq) <
             std::tie(y.missing, y.place.rank, y.place.a, y.place.b, y.seq);
    });
    throw Error(ErrorKind::kConfig, first->place.text, first->message);
  }

  // Integers given for numbers become doubles, so getters and the resolved
  // deck see one type per key.
  for (const KeySpec& spec : schema.keys()) {
    if (spec.type != ValueType::kDouble && spec.type != ValueType::kDouble3) continue;
    const auto [parent, leaf] = parent_and_leaf(spec.path);
    toml::table* t = impl.find_table(parent);
    toml::node* node = t != nullptr ? t->get(leaf) : nullptr;
    if (node == nullptr) continue;
    if (spec.type == ValueType::kDouble && node->is_integer()) {
      t->insert_or_assign(leaf, static_cast<double>(node->as_integer()->get()));
    } else if (auto* a = node->as_array()) {
      toml::array converted;
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::node& e = *a->get(i);
        converted.push_back(e.is_integer() ? static_cast<double>(e.as_integer()->get())
                                           : e.as_floating_point()->get());
      }
      t->insert_or_assign(leaf, std::move(converted));
    }
  }
  for (const KeySpec* spec : defaults) {
    const std::vector<std::string> parts = split_path(spec->path);
    toml::table* t = &impl.table;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      if (t->get(parts[i]) == nullptr) t->insert_or_assign(parts[i], toml::table{});
      t = t->get(parts[i])->as_table();
    }
    insert_value(*t, parts.back(), *spec->default_value);
  }
}

bool Config::has(std::string_view path) const { return impl_->find(path) != nullptr; }

bool Config::has_section(std::string_view name) const {
  const auto& order = impl_->section_order;
  if (std::find(order.begin(), order.end(), name) == order.end()) return false;
  const toml::node* node = impl_->table.get(name);
  return node != nullptr && node->is_table();
}

std::vector<std::string> Config::sections() const {
  std::vector<std::string> out;
  for (const auto& s : impl_->section_order) {
    if (has_section(s)) out.push_back(s);
  }
  return out;
}

bool Config::get_bool(std::string_view path) const {
  const toml::node& node = impl_->require(path);
  if (!node.is_boolean()) Impl::mismatch(path, node, "a boolean");
  return node.as_boolean()->get();
}

std::int64_t Config::get_int(std::string_view path) const {
  const toml::node& node = impl_->require(path);
  if (!node.is_integer()) Impl::mismatch(path, node, "an integer");
  return node.as_integer()->get();
}

double Config::get_double(std::string_view path) const {
  const toml::node& node = impl_->require(path);
  if (node.is_integer()) return static_cast<double>(node.as_integer()->get());
  if (!node.is_floating_point()) Impl::mismatch(path, node, "a number");
  return node.as_floating_point()->get();
}

std::string Config::get_string(std::string_view path) const {
  const toml::node& node = impl_->require(path);
  if (!node.is_string()) Impl::mismatch(path, node, "a string");
  return node.as_string()->get();
}

std::array<int, 3> Config::get_int3(std::string_view path) const {
  const toml::array& a = impl_->require_array(path, 3, "an array of 3 integers");
  std::array<int, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    const toml::node& e = *a.get(i);
    if (!e.is_integer()) Impl::mismatch(path, e, "an array of 3 integers");
    const std::int64_t v = e.as_integer()->get();
    if (v > INT_MAX || v < INT_MIN) {
      fail(std::string(path) + "[" + std::to_string(i) + "]",
           "value " + std::to_string(v) + " does not fit in a 32-bit integer");
    }
    out[i] = static_cast<int>(v);
  }
  return out;
}

std::array<double, 3> Config::get_double3(std::string_view path) const {
  const toml::array& a = impl_->require_array(path, 3, "an array of 3 numbers");
  std::array<double, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    const toml::node& e = *a.get(i);
    if (e.is_integer()) {
      out[i] = static_cast<double>(e.as_integer()->get());
    } else if (e.is_floating_point()) {
      out[i] = e.as_floating_point()->get();
    } else {
      Impl::mismatch(path, e, "an array of 3 numbers");
    }
  }
  return out;
}

std::array<bool, 3> Config::get_bool3(std::string_view path) const {
  const toml::array& a = impl_->require_array(path, 3, "an array of 3 booleans");
  std::array<bool, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    const toml::node& e = *a.get(i);
    if (!e.is_boolean()) Impl::mismatch(path, e, "an array of 3 booleans");
    out[i] = e.as_boolean()->get();
  }
  return out;
}

std::vector<std::string> Config::get_strings(std::string_view path) const {
  const toml::array& a = impl_->require_array(path, 0, "an array of strings");
  std::vector<std::string> out;
  out.reserve(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const toml::node& e = *a.get(i);
    if (!e.is_string()) Impl::mismatch(path, e, "an array of strings");
    out.push_back(e.as_string()->get());
  }
  return out;
}

std::string Config::where(std::string_view path) const { return impl_->place(path).text; }

void Config::fail(std::string_view path, const std::string& message) const {
  throw Error(ErrorKind::kConfig, where(path), std::string(path) + ": " + message);
}

std::string Config::resolved_toml() const {
  std::ostringstream os;
  bool wrote_any = false;
  emit_table(os, impl_->table, "", wrote_any);
  return os.str();
}

const std::string& Config::source_name() const { return impl_->source_name; }
const std::string& Config::source_text() const { return impl_->source_text; }
const std::vector<std::string>& Config::overrides() const { return impl_->overrides; }

}  // namespace fluctus::core
