#include "fluctus/sim/correlator_probe.hpp"

#include <algorithm>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "probe_support.hpp"

namespace fluctus::sim {

namespace {

constexpr const char* kSection = "correlator";

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ",") + n;
  return s;
}

}  // namespace

CorrelatorProbe::CorrelatorProbe(const ComponentContext& ctx, const CorrelatorProbeParams& params)
    : dec_(&ctx.decomposition),
      config_(&ctx.config),
      units_(&ctx.units),
      timers_(&ctx.timers),
      phase_(ctx.timers.phase("correlator")),
      params_(params) {
  const core::Config& c = ctx.config;
  if (params_.series.empty()) c.fail("correlator.series", "needs at least one series");
  // Every observable of the components before this section, by name.
  std::vector<std::vector<std::pair<std::string, double>>> all;
  if (ctx.components != nullptr)
    for (const auto& comp : *ctx.components) {
      all.emplace_back();
      comp->observables(all.back());
    }
  std::vector<std::size_t> observed_of(all.size(), all.size());  // component → index in components_
  for (const auto& names : params_.series) {
    std::vector<Source> src;
    for (const std::string& n : names) {
      bool found = false;
      for (std::size_t ci = 0; ci < all.size() && !found; ++ci)
        for (std::size_t i = 0; i < all[ci].size() && !found; ++i)
          if (all[ci][i].first == n) {
            if (observed_of[ci] == all.size()) {
              observed_of[ci] = components_.size();
              components_.push_back((*ctx.components)[ci].get());
            }
            src.push_back({observed_of[ci], i, n});
            found = true;
          }
      if (!found) {
        std::string list;
        for (const auto& obs : all)
          for (const auto& [name, value] : obs) list += (list.empty() ? "" : ", ") + name;
        c.fail("correlator.series", "unknown observable \"" + n + "\" (the components before [correlator] give " +
                                        (list.empty() ? std::string("none") : list) + ")");
      }
    }
    sources_.push_back(std::move(src));
    names_.push_back(join(names));
  }
  observed_.resize(components_.size());
  for (std::size_t i = 0; i < components_.size(); ++i) observed_[i].reserve(64);

  const std::int64_t steps = c.get_int("run.steps");
  const std::int64_t first = std::max<std::int64_t>(params_.start, 1);
  const std::int64_t expected = steps >= first ? (steps - first) / params_.every + 1 : 0;
  try {
    const analysis::MultiTauParams mp = correlator_params(0, 1.0);
    block_length_ = analysis::MultiTauCorrelator::block_length_for(mp, expected, params_.blocks);
  } catch (const Error& e) {
    c.fail("correlator.points", e.message());
  }
  if (expected < 2 * block_length_)
    c.fail("correlator.max_lag",
           "the run samples " + std::to_string(expected) + " values, fewer than two error blocks of " +
               std::to_string(block_length_) +
               " (a block holds at least twice the top lag): lower max_lag, sample more often or run longer");
  path_ = c.get_string("output.dir") + "/" + c.get_string("run.name") + "_correlator.h5";
}

CorrelatorProbe::~CorrelatorProbe() = default;

analysis::MultiTauParams CorrelatorProbe::correlator_params(std::size_t i, double sample_interval) const {
  analysis::MultiTauParams p;
  p.components = static_cast<int>(params_.series[i].size());
  p.points = params_.points;
  p.average = params_.average;
  p.max_lag = params_.max_lag;
  p.sample_interval = sample_interval;
  p.block_length = block_length_;
  return p;
}

void CorrelatorProbe::build(double sample_interval, std::int64_t block_length) {
  block_length_ = block_length;
  correlators_.clear();
  correlators_.reserve(params_.series.size());
  for (std::size_t i = 0; i < params_.series.size(); ++i)
    correlators_.emplace_back(correlator_params(i, sample_interval));
  std::size_t d = 0;
  for (const auto& s : params_.series) d = std::max(d, s.size());
  values_.assign(d, 0.0);
}

ComponentType CorrelatorProbe::type() {
  using core::ValueType;
  ComponentType t;
  t.name = kSection;
  t.doc = "time autocorrelations (VACF), mean-square displacements and ∫C dt of observables, by a multi-tau correlator";
  t.declare = [](core::Schema& s) {
    s.section(kSection,
              "multi-tau time autocorrelations C(t) of observables of the sections before it (a VACF), with "
              "the mean-square displacement and ∫₀ᵗ C dt, written to <run.name>_correlator.h5 at every output "
              "(docs/theory.md); must come after the sections it observes");
    s.add({.path = "correlator.series", .type = ValueType::kStringArray, .default_value = std::vector<std::string>{},
           .units = "",
           .doc = "one entry per series: an observable name (scalar series) or names joined by commas (a vector "
                  "series, C = d⁻¹ Σᵢ ⟨vᵢ(t₀) vᵢ(t₀ + t)⟩), e.g. \"bead0.vx,bead0.vy,bead0.vz\""});
    s.add({.path = "correlator.every", .type = ValueType::kInt, .default_value = std::int64_t{1}, .min = 1.0,
           .units = "steps", .doc = "steps between samples (sampled: step n ≥ max(start, 1) with n − start a multiple of every); the lag unit is every × run.dt"});
    s.add({.path = "correlator.start", .type = ValueType::kInt, .default_value = std::int64_t{0}, .min = 0.0,
           .units = "steps", .doc = "first step whose values are sampled (leave time to equilibrate)"});
    s.add({.path = "correlator.max_lag", .type = ValueType::kInt, .default_value = std::int64_t{1000}, .min = 1.0,
           .units = "samples",
           .doc = "longest lag wanted; levels are added until the top lag (points − 1) average^(levels − 1) reaches it"});
    s.add({.path = "correlator.points", .type = ValueType::kInt, .default_value = std::int64_t{16}, .min = 2.0,
           .max = 1024.0, .units = "1", .doc = "lags per level p of the multi-tau correlator (a multiple of average)"});
    s.add({.path = "correlator.average", .type = ValueType::kInt, .default_value = std::int64_t{2}, .min = 2.0,
           .max = 64.0, .units = "1", .doc = "values m of a level averaged into one value of the next"});
    s.add({.path = "correlator.blocks", .type = ValueType::kInt, .default_value = std::int64_t{32}, .min = 2.0,
           .units = "1",
           .doc = "independent blocks the run is split into for the error bars (block = expected samples / blocks, "
                  "rounded down to a multiple of average^(levels − 1), at least twice the top lag; the run must "
                  "hold two blocks)"});
  };
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    const core::Config& c = ctx.config;
    CorrelatorProbeParams p;
    for (const std::string& entry : c.get_strings("correlator.series")) {
      std::vector<std::string> names = detail::split_list(entry);
      if (std::any_of(names.begin(), names.end(), [](const std::string& n) { return n.empty(); }))
        c.fail("correlator.series", "\"" + entry + "\" is not a list of observable names \"a\" or \"a,b,c\"");
      p.series.push_back(std::move(names));
    }
    p.every = c.get_int("correlator.every");
    p.start = c.get_int("correlator.start");
    p.max_lag = c.get_int("correlator.max_lag");
    p.points = static_cast<int>(c.get_int("correlator.points"));
    p.average = static_cast<int>(c.get_int("correlator.average"));
    p.blocks = c.get_int("correlator.blocks");
    return std::make_unique<CorrelatorProbe>(ctx, p);
  };
  return t;
}

bool CorrelatorProbe::samples_step(std::int64_t n) const {
  return n >= std::max<std::int64_t>(params_.start, 1) && (n - params_.start) % params_.every == 0;
}

void CorrelatorProbe::advance(std::int64_t step, double /*time*/, double dt) {
  if (correlators_.empty()) {
    dt_ = dt;
    build(double(params_.every) * dt, block_length_);
  } else if (dt != dt_) {
    throw Error(ErrorKind::kConfig, config_->where("run.dt"),
                "run.dt: the correlator's lags are in steps of the checkpoint's dt " + std::to_string(dt_) +
                    ", the run's is " + std::to_string(dt));
  }
  if (!samples_step(step + 1)) return;
  auto t = core::Timers::Scope(*timers_, phase_);
  // observables() may be collective: every rank calls the same components in the same order.
  for (std::size_t i = 0; i < components_.size(); ++i) {
    observed_[i].clear();
    components_[i]->observables(observed_[i]);
  }
  for (std::size_t s = 0; s < sources_.size(); ++s) {
    const std::vector<Source>& src = sources_[s];
    for (std::size_t c = 0; c < src.size(); ++c) {
      const auto& obs = observed_[src[c].component];
      if (src[c].index >= obs.size() || obs[src[c].index].first != src[c].name)
        throw Error(ErrorKind::kRuntime, "step " + std::to_string(step + 1),
                    "correlator: the observable \"" + src[c].name + "\" moved in its component's list");
      values_[c] = obs[src[c].index].second;
    }
    correlators_[s].add(std::span<const double>(values_.data(), src.size()));
  }
}

void CorrelatorProbe::observables(std::vector<std::pair<std::string, double>>& out) const {
  out.emplace_back("correlator.samples", correlators_.empty() ? 0.0 : double(correlators_.front().samples()));
}

void CorrelatorProbe::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  file.write_attribute(group, "built", std::int64_t{correlators_.empty() ? 0 : 1});
  file.write_attribute(group, "dt", dt_);
  file.write_attribute(group, "block_length", block_length_);
  file.write_attribute(group, "series", names_);
  for (std::size_t i = 0; i < correlators_.size(); ++i)
    correlators_[i].save(file, group + "/" + std::to_string(i));
}

void CorrelatorProbe::restore(const io::H5File& file, const std::string& group) {
  if (file.read_attribute_strings(group, "series") != names_)
    throw Error(ErrorKind::kIo, file.path(),
                "the checkpoint's correlator follows other series than the deck's correlator.series");
  correlators_.clear();
  if (file.read_attribute_int(group, "built") == 0) return;
  dt_ = file.read_attribute_double(group, "dt");
  // The block length follows from run.steps, which a restart may change: keep the checkpoint's.
  build(double(params_.every) * dt_, file.read_attribute_int(group, "block_length"));
  for (std::size_t i = 0; i < correlators_.size(); ++i)
    correlators_[i].restore(file, group + "/" + std::to_string(i));
}

std::vector<std::string> CorrelatorProbe::write_files(std::int64_t step, double time) {
  if (correlators_.empty() || correlators_.front().samples() == 0) return {};
  io::H5File file = io::H5File::create(path_, dec_->comm());
  detail::write_run_attributes(file, *config_, *dec_, *units_);
  for (std::size_t i = 0; i < correlators_.size(); ++i) {
    const std::string g = "/correlator/" + names_[i];
    correlators_[i].write(file, g);
    file.write_attribute(g, "observables", params_.series[i]);
    file.write_attribute(g, "step", step);
    file.write_attribute(g, "time", time);
    file.write_attribute(g, "dt", dt_);
    file.write_attribute(g, "every", params_.every);
    file.write_attribute(g, "start", params_.start);
  }
  file.commit();
  return {path_};
}

}  // namespace fluctus::sim
