/// \file hybrid.cpp
/// \brief The hybrid step: continuum, K particle substeps with the reservoir,
/// overwrite of the patch, reflux (docs/theory.md "The hybrid step").
#include "fluctus/sim/hybrid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/llns/params.hpp"
#include "fluctus/particles/sampling.hpp"

namespace fluctus::sim {

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

constexpr const char* kStateNames[5] = {"rho", "jx", "jy", "jz", "E"};

coupling::ReservoirParams reservoir_params(const HybridDeck& deck) {
  coupling::ReservoirParams r;
  r.patch = deck.hybrid.patch;
  r.width = deck.hybrid.reservoir_width;
  r.mass = deck.particles.params.dsmc.mass;
  r.n_eff = deck.particles.params.dsmc.n_eff;
  r.transport = deck.gas.reservoir;
  r.chapman_enskog = deck.hybrid.gradients != coupling::ReservoirGradients::kNone;
  r.concentration = false;
  return r;
}

std::array<bool, 3> periodic_of(const core::Decomposition& dec) {
  return {dec.periodic(0), dec.periodic(1), dec.periodic(2)};
}

}  // namespace

Hybrid::Hybrid(const ComponentContext& ctx, const HybridDeck& deck)
    : dec_(&ctx.decomposition),
      timers_(&ctx.timers),
      phases_{ctx.timers.phase("hybrid.continuum"), ctx.timers.phase("hybrid.reservoir"),
              ctx.timers.phase("hybrid.particles"), ctx.timers.phase("hybrid.sync"), ctx.timers.phase("hybrid.reflux")},
      deck_(deck),
      rng_(deck.particles.params.seed != 0 ? deck.particles.params.seed : ctx.rng.seed()) {
  continuum_ = std::make_unique<Continuum>(ctx, deck.continuum.params, deck.continuum.init, deck.continuum.scheme);
  engine_ = std::make_unique<ParticleEngine>(ctx.decomposition, ctx.timers, deck.particles.params,
                                             deck.particles.boundaries, rng_.seed(), "hybrid.particles");
  coupler_ = std::make_unique<coupling::AmarCoupler>(*dec_, engine_->domain().global_cells(),
                                                     deck.particles.params.refinement, periodic_of(*dec_), deck.hybrid,
                                                     reservoir_params(deck));
  continuum_->solver().flux_register().set_faces(coupler_->faces());
  core::Field& U = continuum_->state();
  U0_ = U;
  G0_ = U;
  G1_ = U;
  // The running mean starts at the deck's mean state (not at the initial
  // fluctuations, whose cell-scale gradients the reservoir must not see).
  mean_ = U;
  {
    const auto& in = deck.continuum.init;
    const double m = deck.continuum.params.gas.mass;
    const auto& u = in.velocity;
    const double vals[5] = {in.rho0, in.rho0 * u[0], in.rho0 * u[1], in.rho0 * u[2],
                            in.rho0 * (1.5 * in.T0 / m + 0.5 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]))};
    for (int c = 0; c < 5; ++c) std::fill_n(mean_.component(c), mean_.component_stride(), vals[c]);
  }
  sums_ = dec_->make_field(particles::hydro_species_component_names(), 0);
  mask_ = dec_->make_field({"patch"}, 0);
  const core::Box& b = dec_->local_box();
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i)
        mask_(0, i, j, k) = coupler_->in_patch(i + b.lo[0], j + b.lo[1], k + b.lo[2]) ? 1.0 : 0.0;
  // The patch's particles from the initial continuum state, then its cells
  // hold their sums (the hybrid's state from the start).
  const core::Field* G = &mean_;
  if (deck.hybrid.gradients != coupling::ReservoirGradients::kMean) {
    copy_with_ghosts(U, G0_);
    G = &G0_;
  }
  coupler_->reservoir().fill_patch(engine_->dsmc().store(), U, *G, rng_);
  engine_->dsmc().sort();
  sample_patch();
  coupling::overwrite_patch(U, sums_, deck.hybrid.patch);
}

void Hybrid::copy_with_ghosts(const core::Field& from, core::Field& to) const {
  to = from;
  continuum_->solver().fill_ghosts(to);
}

void Hybrid::sample_patch() {
  const auto& p = deck_.particles.params;
  particles::sample_onto_hydro(engine_->dsmc().store(), engine_->dsmc().cells(), p.refinement, p.dsmc.mass,
                               p.dsmc.n_eff, sums_);
  const core::Box& b = dec_->local_box();
  for (int c = 0; c < sums_.num_components(); ++c)
    for (int k = 0; k < b.n[2]; ++k)
      for (int j = 0; j < b.n[1]; ++j)
        for (int i = 0; i < b.n[0]; ++i)
          if (mask_(0, i, j, k) == 0.0) sums_(c, i, j, k) = 0.0;
}

void Hybrid::advance(std::int64_t step, double time, double dt) {
  if (!checked_dt_) {
    coupling::check_hybrid_steps(deck_.hybrid, deck_.gas, dec_->grid(), engine_->domain().global_cells(), dt,
                                 deck_.k_B_T_max, deck_.speed_max);
    checked_dt_ = true;
  }
  core::Field& U = continuum_->state();
  // 1. The continuum everywhere; the register records Φ_H on the patch boundary.
  const auto t0 = Clock::now();
  U0_ = U;
  continuum_->advance(step, time, dt);
  const core::Field *Ga = &mean_, *Gb = &mean_;
  if (deck_.hybrid.gradients == coupling::ReservoirGradients::kState) {
    copy_with_ghosts(U0_, G0_);
    copy_with_ghosts(U, G1_);
    Ga = &G0_;
    Gb = &G1_;
  }
  timers_->add(phases_[0], seconds(t0, Clock::now()));

  // 2. K particle substeps.
  particles::ParticleStore& store = engine_->dsmc().store();
  const int K = deck_.hybrid.substeps;
  const double dt_p = dt / K;
  coupler_->begin_step();
  for (int k = 0; k < K; ++k) {
    const std::uint64_t key = particle_step_key(step, k, K);
    const auto r0 = Clock::now();
    coupler_->fill_reservoir(store, U0_, U, *Ga, *Gb, k, static_cast<std::uint32_t>(key), rng_);
    const auto r1 = Clock::now();
    timers_->add(phases_[1], seconds(r0, r1));
    const std::size_t n = store.size();
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      x0_[u].assign(store.x(d), store.x(d) + n);
      v0_[u].assign(store.v(d), store.v(d) + n);
    }
    engine_->advance(key, dt_p, [&] {
      if (store.size() != n) throw Error("hybrid: the stream removed particles (an open face in reach of the patch)");
      coupler_->record_crossings(store, {x0_[0].data(), x0_[1].data(), x0_[2].data()},
                                 {v0_[0].data(), v0_[1].data(), v0_[2].data()});
    });
    if (k == K - 1) sample_patch();  // sorted after the collisions: the sums of the new patch state
    (void)coupler_->remove_outside(store);
    timers_->add(phases_[2], seconds(r1, Clock::now()));
  }
  // Φ_p of every face on every rank (exact sums).
  const auto s0 = Clock::now();
  coupler_->finish_step(dec_->comm());
  const auto s1 = Clock::now();
  timers_->add(phases_[3], seconds(s0, s1));

  // 3. The patch cells are the particles'; 4. the reflux U ← U − Φ_H + Φ_p.
  coupling::overwrite_patch(U, sums_, deck_.hybrid.patch);
  const llns::FluxRegister& reg = continuum_->solver().flux_register();
  if (deck_.hybrid.reflux) coupler_->reflux(reg, U);
  inflow_ = {};
  const std::vector<double>& phi = coupler_->particle_fluxes();
  const auto K6 = static_cast<std::size_t>(llns::FluxRegister::kMaxComp);
  for (std::size_t f = 0; f < reg.size(); ++f) {
    const core::Face& face = reg.face(f);
    double area = 1.0;
    for (int e = 0; e < 3; ++e)
      if (e != face.axis) area *= dec_->grid().dx(e);
    const double in = -static_cast<double>(reg.outward(f)) * area;  // outward along +axis: the flux leaves the patch
    inflow_.mass += in * phi[f * K6 + llns::kRho];
    for (std::size_t d = 0; d < 3; ++d) inflow_.momentum[d] += in * phi[f * K6 + llns::kJx + d];
    inflow_.energy += in * phi[f * K6 + llns::kEnergy];
  }
  if (deck_.hybrid.gradients == coupling::ReservoirGradients::kMean) {
    const double w = 1.0 / deck_.hybrid.mean_steps;
    const core::Box& b = dec_->local_box();
    for (int c = 0; c < 5; ++c)
      for (int k = 0; k < b.n[2]; ++k)
        for (int j = 0; j < b.n[1]; ++j)
          for (int i = 0; i < b.n[0]; ++i) mean_(c, i, j, k) += w * (U(c, i, j, k) - mean_(c, i, j, k));
    continuum_->solver().fill_ghosts(mean_);
  }
  timers_->add(phases_[4], seconds(s1, Clock::now()));
}

coupling::Totals Hybrid::totals() const {
  const auto& p = deck_.particles.params.dsmc;
  return coupling::hybrid_totals(continuum_->state(), dec_->grid(), deck_.hybrid.patch, engine_->dsmc().store(),
                                 p.mass, p.n_eff, dec_->comm());
}

void Hybrid::observables(std::vector<std::pair<std::string, double>>& out) const {
  continuum_->observables(out);
  const coupling::Totals t = totals();
  out.emplace_back("hybrid.mass", t.mass);
  out.emplace_back("hybrid.momentum_x", t.momentum[0]);
  out.emplace_back("hybrid.momentum_y", t.momentum[1]);
  out.emplace_back("hybrid.momentum_z", t.momentum[2]);
  out.emplace_back("hybrid.energy", t.energy);
  out.emplace_back("hybrid.particles",
                   static_cast<double>(dec_->comm().sum(static_cast<std::int64_t>(engine_->dsmc().store().size()))));
  out.emplace_back("hybrid.inflow_mass", inflow_.mass);
  out.emplace_back("hybrid.inflow_momentum_x", inflow_.momentum[0]);
  out.emplace_back("hybrid.inflow_momentum_y", inflow_.momentum[1]);
  out.emplace_back("hybrid.inflow_momentum_z", inflow_.momentum[2]);
  out.emplace_back("hybrid.inflow_energy", inflow_.energy);
}

std::vector<OutputField> Hybrid::output_fields() const {
  std::vector<OutputField> out = continuum_->output_fields();
  using namespace core::dimension;
  out.push_back({"hybrid_patch", &mask_, 0, kNone});
  out.push_back({"hybrid_particles_rho", &sums_, 0, kMassDensity});
  out.push_back({"hybrid_particles_jx", &sums_, 1, kMomentumDensity});
  out.push_back({"hybrid_particles_jy", &sums_, 2, kMomentumDensity});
  out.push_back({"hybrid_particles_jz", &sums_, 3, kMomentumDensity});
  out.push_back({"hybrid_particles_E", &sums_, 4, kEnergyDensity});
  return out;
}

void Hybrid::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  continuum_->save(file, group + "/continuum");
  engine_->save(file, group + "/particles");
  for (int c = 0; c < 5; ++c) file.write_field(group + "/mean_" + kStateNames[c], mean_, c, *dec_);
  file.write_attribute(group, "checked_dt", std::int64_t{checked_dt_ ? 1 : 0});
}

void Hybrid::restore(const io::H5File& file, const std::string& group) {
  continuum_->restore(file, group + "/continuum");
  engine_->restore(file, group + "/particles");
  for (int c = 0; c < 5; ++c) file.read_field(group + "/mean_" + kStateNames[c], mean_, c, *dec_);
  continuum_->solver().fill_ghosts(mean_);
  checked_dt_ = file.read_attribute_int(group, "checked_dt") != 0;
  continuum_->solver().flux_register().set_faces(coupler_->faces());
  engine_->dsmc().sort();
  sample_patch();
}

std::optional<Fault> Hybrid::check(std::int64_t step) const {
  if (auto f = continuum_->check(step)) return f;
  return engine_->check(step);
}

std::optional<double> Hybrid::suggested_dt() const {
  std::optional<double> dt = continuum_->suggested_dt();
  const double dp = engine_->suggested_dt() * deck_.hybrid.substeps;
  return dt ? std::min(*dt, dp) : dp;
}

ComponentType Hybrid::type() {
  ComponentType t;
  t.name = "hybrid";
  t.doc = "a DSMC particle patch inside the fluctuating continuum, coupled by state and flux (AMAR)";
  t.declare = declare_hybrid_keys;
  t.absorbs = {"continuum", "particles"};
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    const core::Config& c = ctx.config;
    const HybridDeck deck = read_hybrid_keys(c, ctx.decomposition);
    for (const std::string& w : deck.warnings) ctx.log.warn(w);
    try {
      return std::make_unique<Hybrid>(ctx, deck);
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::kConfig && c.has(e.where())) c.fail(e.where(), e.message());
      throw;
    }
  };
  return t;
}

}  // namespace fluctus::sim
