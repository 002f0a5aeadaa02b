/// \file particle_engine.cpp
/// \brief The particle fluid of a deck: engine, initial gas, sampling onto the hydro cells, checkpoint.
#include "fluctus/sim/particle_engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/particles/sampling.hpp"

namespace fluctus::sim {

namespace {

constexpr const char* kStateNames[8] = {"x", "y", "z", "vx", "vy", "vz", "id", "species"};

// The store's arrays as gathered datasets under `group` (rank order; any rank
// count reads them back whole).
void write_store(io::H5File& file, const std::string& group, const particles::ParticleStore& s) {
  std::vector<double> a(s.size());
  for (int d = 0; d < 6; ++d) {
    const double* src = d < 3 ? s.x(d) : s.v(d - 3);
    std::copy(src, src + s.size(), a.begin());
    file.write_gathered(group + "/" + kStateNames[d], a);
  }
  std::vector<std::int64_t> b(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) b[i] = static_cast<std::int64_t>(s.id()[i]);
  file.write_gathered(group + "/id", b);
  for (std::size_t i = 0; i < s.size(); ++i) b[i] = s.species()[i];
  file.write_gathered(group + "/species", b);
}

}  // namespace

ParticleEngine::ParticleEngine(const core::Decomposition& dec, core::Timers& timers, const ParticlesParams& params,
                               const particles::DomainBoundaries& bc, std::uint32_t seed,
                               const std::string& phase_prefix)
    : dec_(&dec),
      timers_(&timers),
      phases_{timers.phase(phase_prefix + ".stream"), timers.phase(phase_prefix + ".sort"),
              timers.phase(phase_prefix + ".collide")},
      params_(params),
      domain_(dec, params.refinement, params.region),
      rng_(seed),
      now_(dec.make_field(particles::hydro_species_component_names(), 0)),
      sum_(dec.make_field(particles::hydro_species_component_names(), 0)) {
  std::unique_ptr<particles::CollisionModel> model;
  if (params_.collision_model != "none") {
    model = particle_collision_models().create(params_.collision_model, params_.dsmc, domain_.local_cells());
    // Checked here, not at the first step (throws kConfig).
    std::array<bool, 3> periodic{};
    const particles::DomainBoundaries faces = domain_.region_boundaries(bc);  // the region's
    for (std::size_t d = 0; d < 3; ++d) periodic[d] = faces.face[d][0].kind == particles::BoundaryKind::kPeriodic;
    model->check_geometry(domain_, periodic);
    if (model->one_molecule_per_particle() && std::fabs(params_.dsmc.n_eff - 1.0) > 1e-9)
      throw Error(ErrorKind::kConfig, "particles.particles_per_cell",
                  "\"" + params_.collision_model +
                      "\" simulates every molecule (N_ef = 1): set particles_per_cell = n V_c = " +
                      std::to_string(params_.mean_density / params_.dsmc.mass * domain_.global_cells().cell_volume()));
  }
  dsmc_ = std::make_unique<particles::Dsmc>(domain_, bc, params_.dsmc, std::move(model), rng_);
  if (params_.tally_axis >= 0) {
    const core::Grid& hydro = dec.grid();
    const int a = params_.tally_axis;
    for (int k = 0; k <= hydro.cells(a); ++k)
      if (k < hydro.cells(a) || !dec.periodic(a)) tally_faces_.add(core::FaceSet::plane(hydro, a, k));
    tally_ = std::make_unique<particles::FaceTally>(hydro, params_.dsmc.mass * params_.dsmc.n_eff);
    tally_->select(tally_faces_);
    tally_sum_.assign(5 * tally_faces_.size(), 0.0);
    tally_out_ = dec.make_field({"mass", "jx", "jy", "jz", "energy"}, 0);
    dsmc_->set_face_tally(tally_.get());
  }
  if (params_.sample_stress) {
    stress_ = std::make_unique<particles::StressSampler>(dec, domain_.local_cells(), params_.refinement,
                                                         params_.dsmc.mass, params_.dsmc.n_eff);
    collisional_ = dsmc_->model() != nullptr && dsmc_->model()->record_cell_virial(&stress_->virial());
  }
  // Every rank draws an equal slice of the ids; the migration in sort() sends
  // each particle to its cell's owner (the gas does not depend on the rank count).
  const auto N = params_.init.num_particles;
  const auto r = static_cast<std::uint64_t>(domain_.rank()), P = static_cast<std::uint64_t>(domain_.size());
  const auto slice = [N, P](std::uint64_t q) { return N / P * q + std::min(q, N % P); };
  const std::uint64_t begin = slice(r), end = slice(r + 1);
  particles::init_gas(dsmc_->store(), domain_.region_cells(), params_.init, params_.dsmc.mass, rng_, begin, end);
  dsmc_->sort();
}

double ParticleEngine::suggested_dt() const {
  // At the hottest, densest end of the initial profiles; hard spheres of
  // diameter d without collisions.
  const auto& g = params_.init;
  const double m = params_.dsmc.mass, d = params_.dsmc.diameter;
  const double rho_max = params_.mean_density * 2.0 * std::fmax(g.density_lo, g.density_hi) / (g.density_lo + g.density_hi);
  const double n = rho_max / m, k_B_T = std::fmax(g.k_B_T_lo, g.k_B_T_hi);
  if (const particles::CollisionModel* model = dsmc_->model()) return model->suggested_dt(n, k_B_T, params_.dt_over_tau);
  return particles::hard_sphere_time_step(n, k_B_T, m, d * d, params_.dt_over_tau);
}

void ParticleEngine::advance(std::uint64_t key, double dt) { advance(key, dt, {}); }

void ParticleEngine::advance(std::uint64_t key, double dt, const std::function<void()>& after_stream) {
  dsmc_->set_step_count(key);
  if (tally_) tally_->reset();
  const auto t0 = std::chrono::steady_clock::now();
  (void)dsmc_->stream(dt);
  if (after_stream) after_stream();
  const auto t1 = std::chrono::steady_clock::now();
  dsmc_->sort();
  if (stress_) stress_->pre_collision(dsmc_->store());
  const auto t2 = std::chrono::steady_clock::now();
  (void)dsmc_->collide(dt);
  const auto t3 = std::chrono::steady_clock::now();
  if (stress_) stress_->post_collision(dsmc_->store(), dt, collisional_);
  if (tally_) {
    // This step's crossings, summed over the ranks (each counts its particles' flights).
    std::vector<double> step(tally_sum_.size());
    tally_faces_.for_each([&](std::size_t n, const core::Face& f, int) {
      const particles::FaceFlux& t = tally_->flux(f);
      const double v[5] = {t.mass, t.momentum[0], t.momentum[1], t.momentum[2], t.energy};
      for (std::size_t c = 0; c < 5; ++c) step[5 * n + c] = v[c];
    });
    dec_->comm().sum_in_place(step);
    for (std::size_t m = 0; m < step.size(); ++m) tally_sum_[m] += step[m];
    tally_time_ += dt;
  }
  timers_->add(phases_[0], std::chrono::duration<double>(t1 - t0).count());
  timers_->add(phases_[1], std::chrono::duration<double>(t2 - t1).count());
  timers_->add(phases_[2], std::chrono::duration<double>(t3 - t2).count());
  now_valid_ = false;
}

std::size_t ParticleEngine::shift_region(const std::array<int, 3>& hydro_cells) {
  const std::size_t removed = dsmc_->shift_region(hydro_cells);
  now_valid_ = false;
  return removed;
}

void ParticleEngine::accumulate() {
  sample_now();
  for (int c = 0; c < sum_.num_components(); ++c) {
    double* s = sum_.component(c);
    const double* x = now_.component(c);
    for (std::size_t i = 0; i < sum_.component_stride(); ++i) s[i] += x[i];
  }
  ++samples_;
  if (stress_) stress_->accumulate();
}

void ParticleEngine::sample_now() const {
  if (now_valid_) return;
  if (dsmc_->domain()->empty()) {
    now_.fill(0.0);
  } else {
    // The particle block's first hydro cell in the field's local indices.
    const core::Box& pb = dsmc_->domain()->local_box();
    const core::Box& hb = dec_->local_box();
    std::array<int, 3> offset{};
    for (std::size_t u = 0; u < 3; ++u) offset[u] = pb.lo[u] / dsmc_->domain()->refinement()[u] - hb.lo[u];
    particles::sample_onto_hydro(dsmc_->store(), dsmc_->cells(), dsmc_->domain()->refinement(), params_.dsmc.mass,
                                 params_.dsmc.n_eff, now_, offset);
  }
  now_valid_ = true;
}

const core::Field* ParticleEngine::tally_fluxes() const {
  if (!tally_) return nullptr;
  const int a = params_.tally_axis;
  const core::Grid& hydro = dec_->grid();
  const core::Box& box = dec_->local_box();
  // Face n of plane k is the low face of cell (.., k, ..): planes in order, the transverse cells x fastest.
  const double area = hydro.cell_volume() / hydro.dx(a);
  const double inv = tally_time_ > 0.0 ? 1.0 / (area * tally_time_) : 0.0;
  tally_faces_.for_each([&](std::size_t n, const core::Face& f, int) {
    std::array<int, 3> l{};
    for (std::size_t e = 0; e < 3; ++e) {
      l[e] = f.cell[e] - box.lo[e];
      if (l[e] < 0 || l[e] >= box.n[e]) return;
    }
    for (int c = 0; c < 5; ++c) tally_out_(c, l[0], l[1], l[2]) = inv * tally_sum_[5 * n + static_cast<std::size_t>(c)];
  });
  return &tally_out_;
}

const core::Field& ParticleEngine::sampled() const {
  sample_now();
  return now_;
}

core::Field ParticleEngine::averages() const {
  core::Field out = sum_;
  const double inv = samples_ > 0 ? 1.0 / static_cast<double>(samples_) : 0.0;
  for (int c = 0; c < out.num_components(); ++c) {
    double* s = out.component(c);
    for (std::size_t i = 0; i < out.component_stride(); ++i) s[i] *= inv;
  }
  return out;
}

void ParticleEngine::observables(const std::string& prefix, std::vector<std::pair<std::string, double>>& out) const {
  const core::Comm comm = dec_->comm();
  const particles::ParticleStore& s = dsmc_->store();
  const auto tot = particles::totals(s, params_.dsmc.mass);
  std::int64_t species1 = 0;
  for (std::size_t i = 0; i < s.size(); ++i) species1 += s.species()[i] == 1 ? 1 : 0;
  const double w = params_.dsmc.n_eff;  // molecules per simulation particle
  std::vector<double> v{static_cast<double>(tot.count), tot.momentum[0], tot.momentum[1], tot.momentum[2],
                        tot.kinetic_energy, static_cast<double>(species1),
                        static_cast<double>(dsmc_->collision_totals().collisions)};
  comm.sum_in_place(v);
  out.emplace_back(prefix + ".count", v[0]);
  out.emplace_back(prefix + ".mass", w * params_.dsmc.mass * v[0]);
  out.emplace_back(prefix + ".momentum_x", w * v[1]);
  out.emplace_back(prefix + ".momentum_y", w * v[2]);
  out.emplace_back(prefix + ".momentum_z", w * v[3]);
  out.emplace_back(prefix + ".energy", w * v[4]);
  out.emplace_back(prefix + ".species_mass", w * params_.dsmc.mass * v[5]);
  out.emplace_back(prefix + ".collisions", v[6]);
}

void ParticleEngine::write_particles(io::H5File& file, const std::string& group) const {
  write_store(file, group, dsmc_->store());
}

void ParticleEngine::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  // A region other than the whole grid (moved or not): lo and n in hydro cells.
  if (const particles::ParticleDomain& dom = *dsmc_->domain(); !dom.whole_grid()) {
    const core::Box& r = dom.region();
    file.write_attribute(group, "region", std::vector<std::int64_t>{r.lo[0], r.lo[1], r.lo[2], r.n[0], r.n[1], r.n[2]});
  }
  write_store(file, group + "/store", dsmc_->store());
  file.write_attribute(group, "samples", samples_);
  // Collision totals: global sums (a restart on another rank count gives them to rank 0).
  const core::Comm comm = dec_->comm();
  file.write_attribute(group, "collisions",
                       comm.sum(static_cast<std::int64_t>(dsmc_->collision_totals().collisions)));
  file.write_attribute(group, "candidates",
                       comm.sum(static_cast<std::int64_t>(dsmc_->collision_totals().candidates)));
  for (int c = 0; c < sum_.num_components(); ++c)
    file.write_field(group + "/sum_" + particles::hydro_species_component_names()[static_cast<std::size_t>(c)], sum_,
                     c, *dec_);
  if (tally_) {
    file.write_vector(group + "/tally_sum", tally_sum_);
    file.write_attribute(group, "tally_time", tally_time_);
  }
  if (stress_) {
    const core::Field& s = stress_->sums();
    for (int c = 0; c < s.num_components(); ++c) file.write_field(group + "/stress_sum_" + s.names()[static_cast<std::size_t>(c)], s, c, *dec_);
    file.write_attribute(group, "stress_samples", stress_->samples());
  }
  // Per-cell model state (NTC: v_r,max and the candidate remainder), keyed by global cell id.
  if (const particles::CollisionModel* model = dsmc_->model()) model->save(file, group, *dsmc_->domain());
}

void ParticleEngine::restore(const io::H5File& file, const std::string& group) {
  // The region where the checkpoint had it (the engine's may have been moved since).
  const particles::ParticleDomain& dom = *dsmc_->domain();
  const bool has_region = file.has_attribute(group, "region");
  if (has_region || !dom.whole_grid()) {
    const std::vector<std::int64_t> r =
        has_region ? file.read_attribute_ints(group, "region") : std::vector<std::int64_t>{};
    const core::Box& now = dom.region();
    if (r.size() != 6 || r[3] != now.n[0] || r[4] != now.n[1] || r[5] != now.n[2])
      throw Error(ErrorKind::kConfig, file.path(),
                  "cannot restart: the checkpoint's particle region is not a shift of this run's");
    const std::array<int, 3> by{static_cast<int>(r[0]) - now.lo[0], static_cast<int>(r[1]) - now.lo[1],
                                static_cast<int>(r[2]) - now.lo[2]};
    if (by != std::array<int, 3>{0, 0, 0}) (void)dsmc_->shift_region(by);
  }
  // Whole arrays on every rank, this rank's slice into the store, then the
  // migration sends each particle to its owner: any rank count can restart.
  const std::string g = group + "/store";
  std::vector<std::vector<double>> a(6);
  for (int d = 0; d < 6; ++d) a[static_cast<std::size_t>(d)] = file.read_vector_double(g + "/" + kStateNames[d]);
  const std::vector<std::int64_t> id = file.read_vector_int(g + "/id");
  const std::vector<std::int64_t> sp = file.read_vector_int(g + "/species");
  const std::size_t N = id.size();
  for (const auto& v : a)
    if (v.size() != N) throw Error(ErrorKind::kIo, file.path(), "particle arrays of different lengths in " + g);
  const auto r = static_cast<std::size_t>(dsmc_->domain()->rank());
  const auto P = static_cast<std::size_t>(dsmc_->domain()->size());
  const std::size_t b = N * r / P, e = N * (r + 1) / P;
  particles::ParticleStore& s = dsmc_->store();
  s.resize(e - b);
  for (std::size_t i = b; i < e; ++i) {
    for (int d = 0; d < 3; ++d) {
      s.x(d)[i - b] = a[static_cast<std::size_t>(d)][i];
      s.v(d)[i - b] = a[static_cast<std::size_t>(d) + 3][i];
    }
    s.id()[i - b] = static_cast<std::uint64_t>(id[i]);
    s.species()[i - b] = static_cast<std::uint8_t>(sp[i]);
  }
  dsmc_->sort();
  samples_ = file.read_attribute_int(group, "samples");
  particles::CollisionStats tot;
  if (dsmc_->domain()->rank() == 0) {
    tot.collisions = static_cast<std::uint64_t>(file.read_attribute_int(group, "collisions"));
    tot.candidates = static_cast<std::uint64_t>(file.read_attribute_int(group, "candidates"));
  }
  dsmc_->set_collision_totals(tot);
  for (int c = 0; c < sum_.num_components(); ++c)
    file.read_field(group + "/sum_" + particles::hydro_species_component_names()[static_cast<std::size_t>(c)], sum_, c,
                    *dec_);
  if (particles::CollisionModel* model = dsmc_->model()) model->restore(file, group, *dsmc_->domain());
  if (tally_) {
    if (!file.has_attribute(group, "tally_time"))
      throw Error(ErrorKind::kConfig, file.path(), "cannot restart: the checkpoint has no face tallies (particles.tally_axis was none)");
    std::vector<double> t = file.read_vector_double(group + "/tally_sum");
    if (t.size() != tally_sum_.size())
      throw Error(ErrorKind::kConfig, file.path(), "cannot restart: the checkpoint's face tallies are for other faces");
    tally_sum_ = std::move(t);
    tally_time_ = file.read_attribute_double(group, "tally_time");
  }
  if (stress_) {
    if (!file.has_attribute(group, "stress_samples"))
      throw Error(ErrorKind::kConfig, file.path(), "cannot restart: the checkpoint has no stress sums (particles.sample_stress was off)");
    core::Field& s = stress_->sums();
    for (int c = 0; c < s.num_components(); ++c) file.read_field(group + "/stress_sum_" + s.names()[static_cast<std::size_t>(c)], s, c, *dec_);
    stress_->set_samples(file.read_attribute_int(group, "stress_samples"));
  }
  now_valid_ = false;
}

std::optional<Fault> ParticleEngine::check(std::int64_t step) const {
  // One vectorisable pass: a NaN or inf anywhere makes the sum non-finite.
  const particles::ParticleStore& s = dsmc_->store();
  double sum = 0;
  for (int d = 0; d < 3; ++d) {
    const double* v = s.v(d);
    for (std::size_t i = 0; i < s.size(); ++i) sum += v[i] * v[i];
  }
  if (std::isfinite(sum)) return std::nullopt;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int d = 0; d < 3; ++d)
      if (!std::isfinite(s.v(d)[i]) || !std::isfinite(s.x(d)[i]))
        return Fault{"step " + std::to_string(step) + ", particle id " + std::to_string(s.id()[i]),
                     "particles: velocity or position is not finite (NaN or inf)"};
  return Fault{"step " + std::to_string(step), "particles: kinetic energy is not finite"};
}

std::uint64_t particle_step_key(std::int64_t step, int substep, int substeps) {
  if (step < 0 || substeps < 1 || substep < 0 || substep >= substeps)
    throw Error("particle_step_key: step " + std::to_string(step) + ", substep " + std::to_string(substep) + " of " +
                std::to_string(substeps));
  const auto key = static_cast<std::uint64_t>(step) * static_cast<std::uint64_t>(substeps) +
                   static_cast<std::uint64_t>(substep);
  if (key > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorKind::kRuntime, "step " + std::to_string(step),
                "particle step key " + std::to_string(key) + " beyond 2^32 - 1 (the random numbers take 32 bits)");
  return key;
}

void check_particle_step_keys(const core::Config& config, int substeps, const std::string& key) {
  const auto steps = static_cast<std::uint64_t>(config.get_int("run.steps"));
  const std::uint64_t limit = std::uint64_t{std::numeric_limits<std::uint32_t>::max()} + 1;
  if (substeps < 1 || steps * static_cast<std::uint64_t>(substeps) > limit)
    config.fail(key, std::to_string(substeps) + " particle substeps per step over run.steps = " +
                         std::to_string(steps) + " steps give more than 2^32 particle steps (the random numbers "
                         "key a particle step by 32 bits): fewer substeps or fewer steps");
}

}  // namespace fluctus::sim
