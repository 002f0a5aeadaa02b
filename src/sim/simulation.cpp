#include "fluctus/sim/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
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
         .units = "", .doc = "prefix of every output file name"});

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
         .units = "", .doc = "output directory (created if missing), relative to the working directory"});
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

std::string value_text(const core::Value& v) {
  std::ostringstream o;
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
          o << x;
        } else {
          o << '[' << x[0] << ", " << x[1] << ", " << x[2] << ']';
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
  if (p.steps > std::int64_t{std::numeric_limits<std::uint32_t>::max()})
    c.fail("run.steps", "at most 4294967295 steps (the step number keys the random numbers)");
  return p;
}

core::Config validated(core::Config deck, const Registry& registry) {
  deck.validate(schema_for(deck, registry));
  return deck;
}

core::Decomposition* make_decomposition(const core::Config& c, core::Comm comm) {
  const auto cells = c.get_int3("grid.cells");
  const core::Grid grid(cells, c.get_double3("grid.length"), c.get_double3("grid.origin"));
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

  const ComponentContext ctx{deck_, *decomposition_, rng_, units_, log_, timers_, &components_};
  std::vector<std::string> absorbed;  // sections another present component reads as its own
  for (const std::string& section : deck_.sections())
    if (const ComponentType* t = registry.find(section)) absorbed.insert(absorbed.end(), t->absorbs.begin(), t->absorbs.end());
  for (const std::string& section : deck_.sections())
    if (const ComponentType* t = registry.find(section);
        t != nullptr && std::find(absorbed.begin(), absorbed.end(), section) == absorbed.end())
      components_.push_back(t->make(ctx));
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
  for (const auto& c : components_) {
    auto t = timers_.scope(c->name());
    c->advance(step_, time_, params_.dt);
  }
  ++step_;
  time_ = params_.dt * double(step_);  // not accumulated: the same time after a restart

  // A fault on any rank stops every rank, with the first faulting rank's message.
  std::optional<Fault> fault;
  for (const auto& c : components_)
    if (!fault) fault = c->check(step_);
  const core::Comm comm = decomposition_->comm();
  if (comm.any(fault.has_value())) {
    const int first = static_cast<int>(comm.min(fault ? double(comm.rank()) : 1e300));
    const std::string where = comm.broadcast(fault ? fault->where : std::string(), first);
    const std::string what = comm.broadcast(fault ? fault->message : std::string(), first);
    write_fault_file();
    throw Error(ErrorKind::kNumerical, where,
                what + " (the last good state is in the newest output and checkpoint; the bad state is in " +
                    fault_path() + ")");
  }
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
  write_field_file(path);
  files_.push_back(io::write_xdmf(path, decomposition_->comm()));
  for (const auto& c : components_)
    for (std::string& p : c->write_files(step_, time_)) files_.push_back(std::move(p));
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
  io::write_diagnostics_file(path, *series_, run_info(*this, units_), decomposition_->comm());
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
  io::CheckpointWriter writer(params_.output_dir, info, run_info(*this, units_), decomposition_->comm());
  for (const auto& c : components_) c->save(writer.file(), writer.group(c->name()));
  writer.write_series(*series_);
  const std::string path = writer.commit();
  io::CheckpointRotation(params_.output_dir, params_.keep_checkpoints, decomposition_->comm()).add(path);
  files_.push_back(path);
  last_checkpoint_ = step_;
}

void Simulation::restart(const std::string& path) {
  auto t = timers_.scope("checkpoint");
  if (!std::filesystem::exists(path))
    throw Error(ErrorKind::kConfig, path, "cannot restart: no such checkpoint file");
  io::CheckpointReader reader = io::open_checkpoint(path, decomposition_->comm());
  const io::CheckpointInfo& info = reader.info();
  // The numbers must continue the same stream on the same grid; only the run
  // length, output and log settings may change.
  if (info.seed != params_.seed)
    throw Error(ErrorKind::kConfig, path,
                "cannot restart: the checkpoint was written with run.seed = " + std::to_string(info.seed) +
                    ", the deck has " + std::to_string(params_.seed));
  if (info.dt != params_.dt)
    throw Error(ErrorKind::kConfig, path, "cannot restart: the checkpoint was written with another run.dt");
  core::Config saved = core::Config::from_string(info.deck, path + " (stored deck)");
  saved.validate(schema_for(saved, registry_));
  if (saved.get_int3("grid.cells") != deck_.get_int3("grid.cells") ||
      saved.get_double3("grid.length") != deck_.get_double3("grid.length") ||
      saved.get_double3("grid.origin") != deck_.get_double3("grid.origin"))
    throw Error(ErrorKind::kConfig, path, "cannot restart: grid.cells, grid.length or grid.origin differ from the checkpoint's");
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
  log_.info("restarted from " + path + " at step " + std::to_string(step_));
}

void Simulation::run() {
  const auto start = std::chrono::steady_clock::now();
  const core::Comm comm = decomposition_->comm();
  if (comm.is_root()) std::filesystem::create_directories(params_.output_dir);
  comm.barrier();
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
