#include "fluctus/sim/simulation.hpp"

#include <sys/statvfs.h>
#include <unistd.h>
#ifdef __linux__
#include <linux/magic.h>
#include <sys/vfs.h>
#endif

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

#include "fluctus/core/error.hpp"
#include "fluctus/core/version.hpp"
#include "fluctus/io/checkpoint.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"
#include "fluctus/io/time_series.hpp"
#include "fluctus/io/xdmf.hpp"

namespace fluctus::sim {

using core::KeySpec;
using core::ValueType;

void declare_core_keys(core::Schema& s) {
  s.section("run", "what to run: steps, time step, seed, name of the outputs");
  s.add({.path = "run.steps", .type = ValueType::kInt, .min = 0.0, .units = "1",
         .doc = "number of time steps of the run (a restart continues up to this step)"});
  s.add({.path = "run.dt", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
         .units = "time", .doc = "time step; 0 lets the components choose it (e.g. continuum.cfl)"});
  s.add({.path = "run.seed", .type = ValueType::kInt, .default_value = std::int64_t{1}, .min = 0.0,
         .max = 4294967295.0, .units = "1",
         .doc = "key of every random number (Philox); the same seed gives the same run on any rank count"});
  s.add({.path = "run.name", .type = ValueType::kString, .default_value = std::string("fluctus"),
         .units = "",
         .doc = "prefix of every output file name (at most 200 bytes, no '/' or control characters)"});

  s.section("grid", "the global Cartesian grid shared by all solvers");
  s.add({.path = "grid.cells", .type = ValueType::kInt3, .min = 1.0, .units = "1",
         .doc = "cells along x, y, z; a direction with 1 cell is inactive (no fluxes, no noise)"});
  s.add({.path = "grid.length", .type = ValueType::kDouble3, .min = 0.0, .min_exclusive = true,
         .units = "length", .doc = "box lengths along x, y, z (an inactive direction's length is the slab thickness)"});
  s.add({.path = "grid.origin", .type = ValueType::kDouble3, .default_value = std::array<double, 3>{0, 0, 0},
         .units = "length", .doc = "coordinates of the low corner of the box"});
  s.add({.path = "grid.periodic", .type = ValueType::kBool3,
         .default_value = std::array<bool, 3>{true, true, true}, .units = "",
         .doc = "periodicity per direction; non-periodic faces get the solvers' boundary conditions"});
  s.add({.path = "grid.ranks", .type = ValueType::kInt3, .default_value = std::array<std::int64_t, 3>{0, 0, 0},
         .min = 0.0, .units = "1",
         .doc = "MPI ranks per direction; 0 lets fluctus choose the split with the least halo surface"});

  s.section("output", "where and how often fields, diagnostics and checkpoints are written");
  s.add({.path = "output.dir", .type = ValueType::kString, .default_value = std::string("out"),
         .units = "",
         .doc = "output directory (created if missing), relative to the working directory (at most 3800 bytes, "
                "255 per directory name, no control characters)"});
  s.add({.path = "output.every", .type = ValueType::kInt, .default_value = std::int64_t{0}, .min = 0.0,
         .units = "steps", .doc = "field output interval; 0 writes the final state only"});
  s.add({.path = "output.checkpoint_every", .type = ValueType::kInt, .default_value = std::int64_t{0},
         .min = 0.0, .units = "steps", .doc = "checkpoint interval; 0 writes a final checkpoint only"});
  s.add({.path = "output.keep_checkpoints", .type = ValueType::kInt, .default_value = std::int64_t{2},
         .min = 1.0, .max = 1000.0, .units = "1", .doc = "how many of the newest checkpoints are kept"});
  s.add({.path = "output.diagnostics_every", .type = ValueType::kInt, .default_value = std::int64_t{10},
         .min = 1.0, .units = "steps", .doc = "sampling interval of the diagnostics time series"});

  s.section("log", "what the run prints");
  s.add({.path = "log.progress_every", .type = ValueType::kInt, .default_value = std::int64_t{100},
         .min = 0.0, .units = "steps", .doc = "interval of the one-line progress report; 0 turns it off"});
  s.add({.path = "log.level", .type = ValueType::kString, .default_value = std::string("info"),
         .choices = {"quiet", "info", "debug"}, .units = "", .doc = "how much is printed"});

  s.section("units", "optional SI scale of the reduced units (m = 1, k_B T_0 = 1, d = 1)");
  s.add({.path = "units.mass_SI", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0, .units = "kg",
         .doc = "particle mass; 0 leaves the run in reduced units without SI scale"});
  s.add({.path = "units.length_SI", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0, .units = "m",
         .doc = "hard-sphere diameter"});
  s.add({.path = "units.temperature_SI", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
         .units = "K", .doc = "reference temperature T_0"});
}

core::Schema schema_for(const core::Config& deck, const Registry& registry) {
  core::Schema s;
  declare_core_keys(s);
  for (const auto& t : registry.types())
    if (deck.has_section(t.name)) t.declare(s);
  return s;
}

core::Schema full_schema(const Registry& registry) {
  core::Schema s;
  declare_core_keys(s);
  for (const auto& t : registry.types()) t.declare(s);
  return s;
}

namespace {

/// A value as TOML-like text; `exact` writes numbers in their shortest form
/// that reads back to the same double (for comparing decks).
std::string value_text(const core::Value& v, bool exact = false) {
  std::ostringstream o;
  auto number = [&](auto x) {
    if constexpr (std::is_floating_point_v<decltype(x)>) {
      if (exact) {
        char buf[32];
        const auto r = std::to_chars(buf, buf + sizeof buf, x);
        o << std::string_view(buf, static_cast<std::size_t>(r.ptr - buf));
        return;
      }
    }
    o << x;
  };
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, bool>) {
          o << (x ? "true" : "false");
        } else if constexpr (std::is_same_v<T, std::string>) {
          o << '"' << x << '"';
        } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
          o << '[';
          for (std::size_t i = 0; i < x.size(); ++i) o << (i ? ", " : "") << '"' << x[i] << '"';
          o << ']';
        } else if constexpr (std::is_same_v<T, std::array<bool, 3>>) {
          o << '[' << (x[0] ? "true" : "false") << ", " << (x[1] ? "true" : "false") << ", "
            << (x[2] ? "true" : "false") << ']';
        } else if constexpr (std::is_arithmetic_v<T>) {
          number(x);
        } else {
          o << '[';
          number(x[0]);
          o << ", ";
          number(x[1]);
          o << ", ";
          number(x[2]);
          o << ']';
        }
      },
      v);
  return o.str();
}

const char* type_text(ValueType t) {
  switch (t) {
    case ValueType::kBool: return "bool";
    case ValueType::kInt: return "integer";
    case ValueType::kDouble: return "number";
    case ValueType::kString: return "string";
    case ValueType::kInt3: return "3 integers";
    case ValueType::kDouble3: return "3 numbers";
    case ValueType::kBool3: return "3 bools";
    case ValueType::kStringArray: return "strings";
  }
  return "?";
}

}  // namespace

std::string schema_markdown(const core::Schema& schema) {
  std::ostringstream o;
  for (const auto& [section, doc] : schema.sections()) {
    o << "### `[" << section << "]`\n\n" << doc << "\n\n";
    o << "| key | type | default | units | allowed | meaning |\n|---|---|---|---|---|---|\n";
    for (const KeySpec& k : schema.keys()) {
      if (k.path.compare(0, section.size() + 1, section + ".") != 0) continue;
      o << "| `" << k.path << "` | " << type_text(k.type) << " | ";
      if (k.required())
        o << "**required**";
      else
        o << '`' << value_text(*k.default_value) << '`';
      o << " | "
        << (k.units.empty() ? "" : k.units) << " | " << k.expectation() << " | " << k.doc << " |\n";
    }
    o << '\n';
  }
  return o.str();
}

namespace {

constexpr std::size_t kMaxRunName = 200;    // bytes; see read_run_params
constexpr std::size_t kMaxOutputDir = 3800;  // bytes; PATH_MAX is 4096 with the file name

bool has_control_character(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](char ch) {
    const auto u = static_cast<unsigned char>(ch);
    return u < 0x20 || u == 0x7f;
  });
}

RunParams read_run_params(const core::Config& c) {
  RunParams p;
  p.name = c.get_string("run.name");
  p.steps = c.get_int("run.steps");
  p.dt = c.get_double("run.dt");
  p.seed = static_cast<std::uint32_t>(c.get_int("run.seed"));
  p.output_dir = c.get_string("output.dir");
  p.output_every = c.get_int("output.every");
  p.checkpoint_every = c.get_int("output.checkpoint_every");
  p.keep_checkpoints = static_cast<int>(c.get_int("output.keep_checkpoints"));
  p.diagnostics_every = c.get_int("output.diagnostics_every");
  p.progress_every = c.get_int("log.progress_every");
  p.log_level = core::parse_log_level(c.get_string("log.level"));
  if (p.name.empty() || p.name.find('/') != std::string::npos)
    c.fail("run.name", "must be a non-empty file-name prefix without '/'");
  // Every output name is run.name plus at most ~30 bytes ("_particles_<step>.h5.part"),
  // and a file name has at most 255 bytes (NAME_MAX).
  if (p.name.size() > kMaxRunName)
    c.fail("run.name", "is " + std::to_string(p.name.size()) + " bytes long; at most " +
                           std::to_string(kMaxRunName) + " (output file names are limited to 255 bytes)");
  if (has_control_character(p.name)) c.fail("run.name", "must not contain control characters (NUL, newline, ...)");
  if (p.output_dir.empty()) c.fail("output.dir", "must not be empty (\".\" is the working directory)");
  if (has_control_character(p.output_dir))
    c.fail("output.dir", "must not contain control characters (NUL, newline, ...)");
  if (p.output_dir.size() > kMaxOutputDir)
    c.fail("output.dir", "is " + std::to_string(p.output_dir.size()) + " bytes long; at most " +
                             std::to_string(kMaxOutputDir));
  for (const auto& part : std::filesystem::path(p.output_dir))
    if (part.native().size() > 255)
      c.fail("output.dir", "has a " + std::to_string(part.native().size()) +
                               "-byte directory name; a file or directory name has at most 255 bytes");
  if (p.steps > std::int64_t{std::numeric_limits<std::uint32_t>::max()})
    c.fail("run.steps", "at most 4294967295 steps (the step number keys the random numbers)");
  return p;
}

/// Why `dir` cannot be (made and) written, or "" if it can: the directory,
/// or its nearest existing ancestor, must be a writable directory on a
/// writable, ordinary file system. Writes nothing (`fluctus check` runs it).
std::string output_dir_problem(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path q = fs::absolute(dir, ec);
  if (ec) return "cannot resolve the path: " + ec.message();
  while (!fs::exists(q, ec) && q.has_relative_path()) q = q.parent_path();
  if (!fs::is_directory(q, ec)) return q.string() + " exists and is not a directory";
  if (::access(q.c_str(), W_OK | X_OK) != 0) return "cannot write in " + q.string() + ": " + std::strerror(errno);
  struct statvfs v {};
  if (::statvfs(q.c_str(), &v) == 0 && (v.f_flag & ST_RDONLY) != 0)
    return q.string() + " is on a read-only file system";
#ifdef __linux__
  struct statfs f {};
  if (::statfs(q.c_str(), &f) == 0 && (f.f_type == PROC_SUPER_MAGIC || f.f_type == SYSFS_MAGIC))
    return q.string() + " is in a kernel file system (/proc, /sys), not a place for files";
#endif
  return {};
}

core::Config validated(core::Config deck, const Registry& registry) {
  deck.validate(schema_for(deck, registry));
  return deck;
}

core::Decomposition* make_decomposition(const core::Config& c, core::Comm comm) {
  const auto cells = c.get_int3("grid.cells");
  const core::Grid grid(cells, c.get_double3("grid.length"), c.get_double3("grid.origin"));
  // Lengths within the schema's bounds can still make a cell volume that is
  // not a normal double (1e-12 / 1e9 cubed): every density would be inf or 0.
  if (!std::isnormal(grid.cell_volume()) || grid.cell_volume() < 1e-200 || grid.volume() > 1e200)
    c.fail("grid.length", "gives a cell volume of " + std::to_string(grid.cell_volume()) +
                              "; choose lengths and cell counts whose cells are between 1e-200 and 1e200 in volume");
  try {
    return new core::Decomposition(grid, comm, c.get_bool3("grid.periodic"), c.get_int3("grid.ranks"));
  } catch (const Error& e) {
    c.fail(c.has("grid.ranks") && c.where("grid.ranks") != c.source_name() ? "grid.ranks" : "grid.cells",
           e.message());
  }
}

}  // namespace

Simulation::Simulation(core::Config deck, core::Comm comm, const Registry& registry)
    : deck_(validated(std::move(deck), registry)),
      params_(read_run_params(deck_)),
      units_{deck_.get_double("units.mass_SI"), deck_.get_double("units.length_SI"),
             deck_.get_double("units.temperature_SI")},
      log_(comm, params_.log_level),
      decomposition_(make_decomposition(deck_, comm)),
      rng_(params_.seed),
      registry_(registry),
      series_(std::make_unique<io::TimeSeries>()) {
  const double si[3] = {units_.mass_SI, units_.length_SI, units_.temperature_SI};
  if (!units_.has_si() && (si[0] > 0 || si[1] > 0 || si[2] > 0))
    deck_.fail("units.mass_SI", "give all three of units.mass_SI, units.length_SI, units.temperature_SI, or none");

  decomposition_->comm().agree([&] {
    if (!decomposition_->comm().is_root()) return;
    if (const std::string why = output_dir_problem(params_.output_dir); !why.empty())
      deck_.fail("output.dir", "\"" + params_.output_dir + "\" cannot hold the outputs: " + why);
  });

  const ComponentContext ctx{deck_, *decomposition_, rng_, units_, log_, timers_, &components_};
  std::vector<std::string> absorbed;  // sections another present component reads as its own
  for (const std::string& section : deck_.sections())
    if (const ComponentType* t = registry.find(section)) absorbed.insert(absorbed.end(), t->absorbs.begin(), t->absorbs.end());
  // A component may find a fault on some ranks only (its block, its memory):
  // every rank learns it before the next component's collective calls.
  for (const std::string& section : deck_.sections())
    if (const ComponentType* t = registry.find(section);
        t != nullptr && std::find(absorbed.begin(), absorbed.end(), section) == absorbed.end())
      decomposition_->comm().agree([&] { components_.push_back(t->make(ctx)); });
  if (components_.empty()) {
    std::string known;
    for (const auto& t : registry.types()) known += (known.empty() ? "" : ", ") + t.name;
    throw Error(ErrorKind::kConfig, deck_.source_name(),
                "the deck names no component to run (add one of the sections: " + known + ")");
  }
  if (params_.dt == 0) {
    std::optional<double> dt;
    for (const auto& c : components_)
      if (auto s = c->suggested_dt()) dt = dt ? std::min(*dt, *s) : *s;
    if (!dt)
      deck_.fail("run.dt", "is 0, and no component chooses a time step (give run.dt, or continuum.cfl)");
    if (!(std::isfinite(*dt) && *dt > 0))
      deck_.fail("run.dt", "is 0, and the time step the components chose is " + std::to_string(*dt) +
                               " (the deck's physical scales are out of range): give run.dt");
    params_.dt = *dt;
    log_.info("time step from the components: run.dt = " + std::to_string(params_.dt));
  }
}

Simulation::~Simulation() = default;

Component* Simulation::component(const std::string& name) const {
  for (const auto& c : components_)
    if (c->name() == name) return c.get();
  return nullptr;
}

std::vector<std::pair<std::string, double>> Simulation::observables() const {
  std::vector<std::pair<std::string, double>> out;
  for (const auto& c : components_) c->observables(out);
  return out;
}

std::string Simulation::output_path(std::int64_t step) const {
  char buf[32];
  std::snprintf(buf, sizeof buf, "_%08lld.h5", static_cast<long long>(step));
  return (std::filesystem::path(params_.output_dir) / (params_.name + buf)).string();
}

std::string Simulation::fault_path() const {
  const std::string out = output_path(step_);
  return out.substr(0, out.size() - 3) + "_fault.h5";
}

void Simulation::step() {
  // A fault or an error on any rank stops every rank, with the first failing
  // rank's message (Comm::agree).
  const std::int64_t next = step_ + 1;
  try {
    decomposition_->comm().agree([&] {
      for (const auto& c : components_) {
        auto t = timers_.scope(c->name());
        c->advance(step_, time_, params_.dt);
      }
      std::optional<Fault> fault;
      for (const auto& c : components_)
        if (!fault) fault = c->check(next);
      if (fault) throw Error(ErrorKind::kNumerical, fault->where, fault->message);
    });
  } catch (const Error& e) {
    step_ = next;  // on every rank alike, whichever failed where
    time_ = params_.dt * double(step_);
    if (e.kind() != ErrorKind::kNumerical || !e.collective()) throw;
    write_fault_file();
    throw Error(ErrorKind::kNumerical, e.where(),
                e.message() + " (the last good state is in the newest output and checkpoint; the bad state is in " +
                    fault_path() + ")")
        .as_collective();
  }
  step_ = next;
  time_ = params_.dt * double(step_);  // not accumulated: the same time after a restart
}

void Simulation::record_diagnostics() {
  std::vector<std::pair<std::string, double>> obs = observables();
  series_->add_named_row(step_, time_, obs);
}

namespace {

io::RunInfo run_info(const Simulation& s, const core::UnitSystem& units) {
  io::RunInfo info;
  info.deck = s.deck().resolved_toml();
  info.deck_source = s.deck().source_name();
  info.ranks = s.decomposition().size();
  info.seed = s.params().seed;
  info.units = units;
  info.file_prefix = s.params().name;
  return info;
}

void write_fields(io::H5File& file, std::int64_t step, double time, double dt,
                  const std::vector<std::unique_ptr<Component>>& components,
                  const core::Decomposition& dec, const core::UnitSystem& units) {
  for (const auto& c : components)
    for (const OutputField& f : c->output_fields())
      io::write_mesh(file, step, time, dt, f.name, *f.field, f.component, dec, f.unit_dimension,
                     units.unit_SI(f.unit_dimension));
}

}  // namespace

void Simulation::write_field_file(const std::string& path) {
  io::H5File file = io::H5File::create(path, decomposition_->comm());
  io::write_root_attributes(file, run_info(*this, units_));
  io::write_iteration(file, step_, time_, params_.dt, units_.time_SI());
  write_fields(file, step_, time_, params_.dt, components_, *decomposition_, units_);
  file.commit();
  files_.push_back(path);
}

void Simulation::write_output() {
  auto t = timers_.scope("output");
  const std::string path = output_path(step_);
  decomposition_->comm().agree([&] {
    write_field_file(path);
    files_.push_back(io::write_xdmf(path, decomposition_->comm()));
    for (const auto& c : components_)
      for (std::string& p : c->write_files(step_, time_)) files_.push_back(std::move(p));
  });
  last_output_ = step_;
}

void Simulation::write_fault_file() {
  // The bad state, for diagnosis; the last good output and checkpoint stay as they are.
  write_field_file(fault_path());
}

void Simulation::write_diagnostics() {
  auto t = timers_.scope("output");
  const std::string path =
      (std::filesystem::path(params_.output_dir) / (params_.name + "_diagnostics.h5")).string();
  decomposition_->comm().agree(
      [&] { io::write_diagnostics_file(path, *series_, run_info(*this, units_), decomposition_->comm()); });
  if (std::find(files_.begin(), files_.end(), path) == files_.end()) files_.push_back(path);
}

void Simulation::write_checkpoint() {
  auto t = timers_.scope("checkpoint");
  io::CheckpointInfo info;
  info.step = step_;
  info.time = time_;
  info.dt = params_.dt;
  info.seed = params_.seed;
  info.deck = deck_.resolved_toml();
  info.run_id = run_id();
  std::string path;
  decomposition_->comm().agree([&] {
    io::CheckpointWriter writer(params_.output_dir, info, run_info(*this, units_), decomposition_->comm());
    for (const auto& c : components_) c->save(writer.file(), writer.group(c->name()));
    writer.write_series(*series_);
    path = writer.commit();
    io::CheckpointRotation(params_.output_dir, params_.keep_checkpoints, decomposition_->comm(), info.run_id)
        .add(path);
  });
  files_.push_back(path);
  last_checkpoint_ = step_;
}

namespace {

/// Keys a restart may change: the run length and the output and log settings
/// (run.dt is compared with the checkpoint's time step itself). docs/user-guide.md lists them.
bool may_change_on_restart(const std::string& path) {
  return path == "run.steps" || path == "run.name" || path == "run.dt" || path.rfind("output.", 0) == 0 ||
         path.rfind("log.", 0) == 0;
}

/// Every other key of the deck, with its exact value: what fixes the physics of a run.
std::map<std::string, std::string> physics_keys(const core::Config& c, const core::Schema& schema) {
  std::map<std::string, std::string> out;
  for (const KeySpec& k : schema.keys()) {
    if (may_change_on_restart(k.path)) continue;
    core::Value v;
    switch (k.type) {
      case ValueType::kBool: v = c.get_bool(k.path); break;
      case ValueType::kInt: v = c.get_int(k.path); break;
      case ValueType::kDouble: v = c.get_double(k.path); break;
      case ValueType::kString: v = c.get_string(k.path); break;
      case ValueType::kInt3: {
        const auto a = c.get_int3(k.path);
        v = std::array<std::int64_t, 3>{a[0], a[1], a[2]};
        break;
      }
      case ValueType::kDouble3: v = c.get_double3(k.path); break;
      case ValueType::kBool3: v = c.get_bool3(k.path); break;
      case ValueType::kStringArray: v = c.get_strings(k.path); break;
    }
    out.emplace(k.path, value_text(v, true));
  }
  return out;
}

/// The run id: FNV-1a (64 bit) of the physics keys, as 16 hex digits.
std::string run_id_of(const std::map<std::string, std::string>& keys) {
  std::uint64_t h = 14695981039346656037ull;
  for (const auto& [k, v] : keys)
    for (const std::string* part : {&k, &v}) {
      for (const char ch : *part) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ull;
      h = (h ^ 0xffu) * 1099511628211ull;  // a separator no key or value ends with
    }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string section_of(const std::string& key) { return key.substr(0, key.find('.')); }

}  // namespace

std::string Simulation::run_id() const { return run_id_of(physics_keys(deck_, schema_for(deck_, registry_))); }

void Simulation::restart(const std::string& path) {
  auto t = timers_.scope("checkpoint");
  // The checks and reads may fail on some ranks only (a component's own state).
  decomposition_->comm().agree([&] {
    if (!std::filesystem::exists(path))
      throw Error(ErrorKind::kConfig, path, "cannot restart: no such checkpoint file");
    io::CheckpointReader reader = io::open_checkpoint(path, decomposition_->comm());
    const io::CheckpointInfo& info = reader.info();
    // The numbers must continue the same stream on the same grid; only the run
    // length, output and log settings may change.
    core::Config saved = core::Config::from_string(info.deck, path + " (stored deck)");
    saved.validate(schema_for(saved, registry_));
    // Every key that fixes the physics must be as the checkpoint's run had it.
    const auto then = physics_keys(saved, schema_for(saved, registry_));
    const auto now = physics_keys(deck_, schema_for(deck_, registry_));
    const std::string allowed = " (a restart may change only run.steps, run.name, output.* and log.*)";
    for (const auto& [key, value] : then) {
      const auto it = now.find(key);
      if (it == now.end())
        throw Error(ErrorKind::kConfig, path,
                    "cannot restart: the checkpoint's run has a [" + section_of(key) + "] section, this deck has none" +
                        allowed);
      if (it->second != value)
        throw Error(ErrorKind::kConfig, path,
                    "cannot restart: " + key + " is " + value + " in the checkpoint's deck, " + it->second +
                        " in this one" + allowed);
    }
    for (const auto& [key, value] : now)
      if (then.find(key) == then.end())
        throw Error(ErrorKind::kConfig, path,
                    "cannot restart: this deck has a [" + section_of(key) + "] section, the checkpoint's run had none" +
                        allowed);
    if (info.seed != params_.seed)
      throw Error(ErrorKind::kConfig, path,
                  "cannot restart: the checkpoint was written with run.seed = " + std::to_string(info.seed) +
                      ", the deck has " + std::to_string(params_.seed));
    if (info.dt != params_.dt)
      throw Error(ErrorKind::kConfig, path,
                  "cannot restart: the checkpoint was written with run.dt = " + value_text(info.dt, true) +
                      ", this run's is " + value_text(params_.dt, true));
    if (info.step > params_.steps)
      throw Error(ErrorKind::kConfig, path,
                  "cannot restart: the checkpoint is at step " + std::to_string(info.step) +
                      ", beyond run.steps = " + std::to_string(params_.steps));
    for (const auto& c : components_) {
      if (!reader.has(c->name()))
        throw Error(ErrorKind::kConfig, path, "cannot restart: the checkpoint has no state for [" + c->name() + "]");
      c->restore(reader.file(), reader.group(c->name()));
    }
    *series_ = reader.read_series();
    series_->truncate_after(info.step);
    step_ = info.step;
    time_ = info.time;
    last_output_ = last_checkpoint_ = step_;
  });
  log_.info("restarted from " + path + " at step " + std::to_string(step_));
}

void Simulation::remove_stale_partial_files() const {
  // Partial files (H5File writes under `<name>.part` until complete) that a
  // killed run left behind. This run's outputs all start with run.name; a
  // checkpoint's partial file is this run's if it can be read and carries its
  // run id. Another run's (or an unreadable one) may be in use: left, and said.
  const std::string id = run_id();
  std::vector<std::string> left;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(params_.output_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() < 5 || name.compare(name.size() - 5, 5, ".part") != 0 || !entry.is_regular_file(ec)) continue;
    const bool ours = name.rfind(params_.name + "_", 0) == 0 ||
                      (name.rfind("checkpoint_", 0) == 0 && io::checkpoint_run_id(entry.path().string()) == id);
    std::error_code rm;
    if (ours && std::filesystem::remove(entry.path(), rm))
      log_.info("removed the partial file " + entry.path().string() + " of an earlier, interrupted run");
    else
      left.push_back(name);
  }
  if (!left.empty()) {
    std::string list;
    for (const auto& n : left) list += (list.empty() ? "" : ", ") + n;
    log_.warn("partial files left in " + params_.output_dir + " (not known to be this run's: another run's, or " +
              "unreadable; delete them if no run is writing there): " + list);
  }
}

void Simulation::run() {
  const auto start = std::chrono::steady_clock::now();
  const core::Comm comm = decomposition_->comm();
  comm.agree([&] {
    if (!comm.is_root()) return;
    std::error_code ec;
    std::filesystem::create_directories(params_.output_dir, ec);
    if (ec || !std::filesystem::is_directory(params_.output_dir, ec))
      deck_.fail("output.dir", "cannot create the directory \"" + params_.output_dir + "\"" +
                                   (ec ? ": " + ec.message() : std::string()));
    remove_stale_partial_files();
  });
  log_.info("fluctus " + std::string(kVersion) + " (git " + kGitCommit + "), " + std::to_string(comm.size()) +
            " rank(s), process grid " + std::to_string(decomposition_->ranks()[0]) + " x " +
            std::to_string(decomposition_->ranks()[1]) + " x " + std::to_string(decomposition_->ranks()[2]));
  log_.info("resolved deck (" + deck_.source_name() + "):\n" + deck_.resolved_toml());

  core::Progress progress(log_, params_.progress_every, step_, params_.steps);
  if (series_->num_rows() == 0) record_diagnostics();
  if (params_.output_every > 0 && last_output_ != step_) write_output();

  while (step_ < params_.steps) {
    step();
    if (step_ % params_.diagnostics_every == 0) record_diagnostics();
    if (params_.output_every > 0 && step_ % params_.output_every == 0) {
      write_output();
      write_diagnostics();
    }
    if (params_.checkpoint_every > 0 && step_ % params_.checkpoint_every == 0) write_checkpoint();
    if (progress.due(step_)) progress.report(step_, time_, observables());
  }
  // The final state is always written.
  if (series_->num_rows() == 0 || series_->column("step").back() != double(step_)) record_diagnostics();
  if (last_output_ != step_) write_output();
  write_diagnostics();
  if (last_checkpoint_ != step_) write_checkpoint();

  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string table = timers_.table(comm, total);
  log_.info("timing (" + std::to_string(comm.size()) + " rank(s)):\n" + table);
}

}  // namespace fluctus::sim
