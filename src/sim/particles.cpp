/// \file particles.cpp
/// \brief The `[particles]` component: the registry entry, stepping and
/// sampling by the Simulation's steps, diagnostics, output, snapshots.
#include "fluctus/sim/particles.hpp"

#include <cstdio>
#include <filesystem>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"
#include "fluctus/particles/sampling.hpp"

namespace fluctus::sim {

ComponentType Particles::type() {
  ComponentType t;
  t.name = "particles";
  t.doc = "DSMC particle fluid (hard spheres, NTC collisions) on the hydro grid";
  t.declare = declare_particles_keys;
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    const ParticlesDeck deck = read_particles_keys(ctx.config, ctx.decomposition);
    try {
      return std::make_unique<Particles>(ctx, deck.params, deck.boundaries);
    } catch (const Error& e) {
      // At the key the error names if it is one of [particles], else at the model.
      if (e.kind() == ErrorKind::kConfig)
        ctx.config.fail(e.where().starts_with("particles.") && ctx.config.has(e.where()) ? e.where()
                                                                                          : "particles.collision_model",
                        e.message());
      throw;
    }
  };
  return t;
}

Particles::Particles(const ComponentContext& ctx, const ParticlesParams& params,
                     const particles::DomainBoundaries& bc)
    : dec_(&ctx.decomposition),
      engine_(ctx.decomposition, ctx.timers, params, bc, params.seed != 0 ? params.seed : ctx.rng.seed()),
      mean_(ctx.decomposition.make_field(particles::hydro_species_component_names(), 0)),
      output_dir_(ctx.config.get_string("output.dir")),
      run_name_(ctx.config.get_string("run.name")),
      deck_text_(ctx.config.resolved_toml()),
      deck_source_(ctx.config.source_name()),
      run_seed_(ctx.rng.seed()) {
  ctx.log.info("particles: " + std::to_string(params.init.num_particles) + " particles on " +
               std::to_string(engine_.domain().global_cells().num_cells()) + " cells, N_ef = " +
               std::to_string(params.dsmc.n_eff) + ", collision model " + params.collision_model);
}

std::optional<double> Particles::suggested_dt() const { return engine_.suggested_dt(); }

void Particles::advance(std::int64_t step, double /*time*/, double dt) {
  // The Simulation's step number keys this step's random numbers (a restart continues the stream).
  engine_.advance(particle_step_key(step, 0, 1), dt);
  step_ = step + 1;
  if (step_ % engine_.params().sample_every == 0) engine_.accumulate();
}

void Particles::observables(std::vector<std::pair<std::string, double>>& out) const {
  engine_.observables("particles", out);
}

std::vector<OutputField> Particles::output_fields() const {
  const core::Field avg = engine_.averages();
  for (int c = 0; c < mean_.num_components(); ++c) {
    double* m = mean_.component(c);
    const double* a = avg.component(c);
    for (std::size_t i = 0; i < mean_.component_stride(); ++i) m[i] = a[i];
  }
  using namespace core::dimension;
  const std::array<std::array<double, 7>, 6> dims{kMassDensity, kMomentumDensity, kMomentumDensity,
                                                  kMomentumDensity, kEnergyDensity, kMassDensity};
  std::vector<OutputField> out;
  const auto& names = particles::hydro_species_component_names();
  for (int c = 0; c < 6; ++c)
    out.push_back({"particles_" + names[static_cast<std::size_t>(c)], &engine_.sampled(), c, dims[static_cast<std::size_t>(c)]});
  for (int c = 0; c < 6; ++c)
    out.push_back({"particles_" + names[static_cast<std::size_t>(c)] + "_mean", &mean_, c,
                   dims[static_cast<std::size_t>(c)]});
  if (const core::Field* tally = engine_.tally_fluxes()) {
    constexpr std::array<std::array<double, 7>, 5> kFlux{{{-2, 1, -1, 0, 0, 0, 0}, {-1, 1, -2, 0, 0, 0, 0},
                                                          {-1, 1, -2, 0, 0, 0, 0}, {-1, 1, -2, 0, 0, 0, 0},
                                                          {0, 1, -3, 0, 0, 0, 0}}};  // mass, momentum, energy fluxes
    const char* kNames[5] = {"mass", "jx", "jy", "jz", "energy"};
    for (int c = 0; c < 5; ++c)
      out.push_back({std::string("particles_tally_") + kNames[c], tally, c, kFlux[static_cast<std::size_t>(c)]});
  }
  if (const particles::StressSampler* stress = engine_.stress()) {
    stress_mean_ = stress->averages();
    constexpr std::array<double, 7> kEnergyFlux{0, 1, -3, 0, 0, 0, 0};
    const auto& sn = particles::stress_component_names();
    for (int c = 0; c < static_cast<int>(sn.size()); ++c) {
      const auto dim = c >= 6 && c < 9 ? kEnergyFlux : kEnergyDensity;  // P_ab and p: pressure; q_a: energy flux
      out.push_back({"particles_" + sn[static_cast<std::size_t>(c)], &stress->instantaneous(), c, dim});
      out.push_back({"particles_" + sn[static_cast<std::size_t>(c)] + "_mean", &stress_mean_, c, dim});
    }
  }
  return out;
}

void Particles::save(io::H5File& file, const std::string& group) const {
  engine_.save(file, group);
  file.write_attribute(group, "step", step_);
}

void Particles::restore(const io::H5File& file, const std::string& group) {
  engine_.restore(file, group);
  step_ = file.read_attribute_int(group, "step");
}

std::optional<Fault> Particles::check(std::int64_t step) const { return engine_.check(step); }

std::vector<std::string> Particles::write_files(std::int64_t step, double time) {
  if (!engine_.params().snapshots) return {};
  char buf[48];
  std::snprintf(buf, sizeof buf, "_particles_%08lld.h5", static_cast<long long>(step));
  const std::string path = (std::filesystem::path(output_dir_) / (run_name_ + buf)).string();
  io::H5File file = io::H5File::create(path, dec_->comm());
  io::RunInfo info;
  info.deck = deck_text_;
  info.deck_source = deck_source_;
  info.ranks = dec_->size();
  info.seed = run_seed_;
  info.file_prefix = run_name_;
  io::write_run_attributes(file, info);
  const std::string it = "/data/" + std::to_string(step);
  file.create_group(it);
  file.write_attribute(it, "time", time);
  const std::string g = it + "/particles/gas";
  engine_.write_particles(file, g);
  file.write_attribute(g, "mass", engine_.params().dsmc.mass);
  file.write_attribute(g, "n_eff", engine_.params().dsmc.n_eff);
  file.write_attribute(g, "layout", std::string("x, y, z (length), vx, vy, vz (length/time), id, species: one "
                                                "value per particle, in rank order (attribute rankCounts)"));
  file.commit();
  return {path};
}

}  // namespace fluctus::sim
