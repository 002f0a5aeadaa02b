#include "fluctus/sim/continuum.hpp"

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/llns/staggered_rk3.hpp"

namespace fluctus::sim {

using namespace llns;

namespace {

/// "x_lo", "y_hi", ...: the face part of the boundary key names.
std::string face_suffix(int d, int side) { return std::string(1, "xyz"[d]) + (side ? "_hi" : "_lo"); }

}  // namespace

namespace {

std::unique_ptr<Solver> make_solver(const std::string& scheme, const core::Decomposition& dec, const LlnsParams& p) {
  if (scheme == "collocated") return std::make_unique<CollocatedRK3>(dec, p);
  if (scheme == "staggered") return std::make_unique<StaggeredRK3>(dec, p);
  throw Error(ErrorKind::kConfig, "continuum.scheme", "unknown scheme \"" + scheme + "\"");
}

}  // namespace

Continuum::Continuum(const ComponentContext& ctx, const LlnsParams& params, const ContinuumInit& init,
                     const std::string& scheme)
    : dec_(&ctx.decomposition),
      log_(&ctx.log),
      timers_(&ctx.timers),
      phases_{ctx.timers.phase("continuum.rng"), ctx.timers.phase("continuum.fluxes"),
              ctx.timers.phase("continuum.halo")},
      solver_(make_solver(scheme, ctx.decomposition, params)),
      init_(init),
      U_(solver_->make_state()),
      derived_(params.concentration ? ctx.decomposition.make_field({"T", "vx", "vy", "vz", "c"}, 0)
                                    : ctx.decomposition.make_field({"T", "vx", "vy", "vz"}, 0)) {
  solver_->set_seed(ctx.rng.seed());
  initialise_state(U_, *dec_, params.gas, init_, ctx.rng);
  // The staggered cell velocity v̄ reads the top face of a rank, a ghost value;
  // the solver leaves U's ghosts filled after every step.
  if (solver_->scheme() != "collocated") solver_->fill_ghosts(U_);
}

ComponentType Continuum::type() {
  using core::ValueType;
  ComponentType t;
  t.name = "continuum";
  t.doc = "fluctuating compressible Navier-Stokes (LLNS) solver";
  t.declare = [](core::Schema& s) {
    s.section("continuum", "fluctuating compressible Navier-Stokes solver (monatomic hard-sphere ideal gas)");
    s.add({.path = "continuum.scheme", .type = ValueType::kString, .default_value = std::string("collocated"),
           .choices = {"collocated", "staggered"}, .units = "",
           .doc = "spatial discretisation: collocated (docs/theory.md §2) or staggered, with the momenta on the cell "
                  "faces (§4)"});
    s.add({.path = "continuum.density", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
           .min_exclusive = true, .units = "mass/length^3", .doc = "initial (mean) mass density"});
    s.add({.path = "continuum.temperature", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
           .min_exclusive = true, .units = "energy (k_B = 1)", .doc = "initial (mean) temperature"});
    s.add({.path = "continuum.velocity", .type = ValueType::kDouble3,
           .default_value = std::array<double, 3>{0, 0, 0}, .units = "length/time", .doc = "initial mean velocity"});
    s.add({.path = "continuum.mass", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
           .min_exclusive = true, .units = "mass", .doc = "particle mass m of the gas"});
    s.add({.path = "continuum.diameter", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
           .min_exclusive = true, .units = "length", .doc = "hard-sphere diameter d (sets η(T), κ(T))"});
    s.add({.path = "continuum.transport", .type = ValueType::kString, .default_value = std::string("hard_sphere"),
           .choices = {"hard_sphere", "constant"}, .units = "",
           .doc = "η(T), κ(T) from Chapman-Enskog for hard spheres, or the constants eta and kappa"});
    s.add({.path = "continuum.eta", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
           .units = "mass/(length time)", .doc = "shear viscosity when transport = \"constant\""});
    s.add({.path = "continuum.kappa", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
           .units = "1/(length time)", .doc = "thermal conductivity when transport = \"constant\" (k_B = 1)"});
    s.add({.path = "continuum.zeta", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
           .units = "mass/(length time)", .doc = "bulk viscosity (0 for the dilute gas)"});
    s.add({.path = "continuum.noise", .type = ValueType::kBool, .default_value = true, .units = "",
           .doc = "stochastic fluxes on (fluctuating) or off (deterministic Navier-Stokes)"});
    s.add({.path = "continuum.rk3_weights", .type = ValueType::kString, .default_value = std::string("donev"),
           .choices = {"donev", "balboa", "single"}, .units = "",
           .doc = "noise stage weights: weakly second-order (Donev 2010), (-sqrt3, sqrt3, 0) (Balboa 2012), or one noise per step"});
    s.add({.path = "continuum.initial", .type = ValueType::kString, .default_value = std::string("equilibrium"),
           .choices = {"equilibrium", "uniform", "sound_wave", "shear_wave"}, .units = "",
           .doc = "initial state: equilibrium fluctuations, uniform, or a plane wave"});
    s.add({.path = "continuum.wave_amplitude", .type = ValueType::kDouble, .default_value = 1e-3, .min = 0.0,
           .units = "1", .doc = "relative amplitude of the initial wave"});
    s.add({.path = "continuum.wave_mode", .type = ValueType::kInt3, .default_value = std::array<std::int64_t, 3>{1, 0, 0},
           .units = "1", .doc = "mode numbers of the initial wave (k = 2π mode / L)"});
    s.add({.path = "continuum.cfl", .type = ValueType::kDouble, .default_value = 0.5, .min = 0.0, .max = 1.0,
           .min_exclusive = true, .units = "1",
           .doc = "with run.dt = 0: dt = cfl × the stable step of the initial state; also the warning threshold"});
    s.add({.path = "continuum.concentration", .type = ValueType::kBool, .default_value = false, .units = "",
           .doc = "carry a passive concentration c (binary mixture of identical species) as a sixth conserved "
                  "component rho c (docs/theory.md §2.2)"});
    s.add({.path = "continuum.chi", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
           .units = "length^2/time", .doc = "diffusion coefficient of the concentration (> 0 when it is on)"});
    s.add({.path = "continuum.initial_concentration", .type = ValueType::kDouble, .default_value = 0.5, .min = 0.0,
           .max = 1.0, .units = "1", .doc = "initial (mean) concentration c"});
    // One set of boundary keys per domain face (docs/theory.md §2.1).
    const std::vector<std::string> kinds(kBoundaryNames.begin(), kBoundaryNames.end());
    for (int d = 0; d < 3; ++d)
      for (int side = 0; side < 2; ++side) {
        const std::string face = face_suffix(d, side);
        const std::string where = std::string("the ") + (side ? "high" : "low") + " " + "xyz"[d] + " face";
        s.add({.path = "continuum.boundary_" + face, .type = ValueType::kString,
               .default_value = std::string("periodic"), .choices = kinds, .units = "",
               .doc = "boundary condition on " + where + "; must be periodic exactly where grid.periodic is"});
        s.add({.path = "continuum.wall_temperature_" + face, .type = ValueType::kDouble, .default_value = 0.0,
               .min = 0.0, .units = "energy (k_B = 1)",
               .doc = "temperature of an isothermal wall or of the reservoir on " + where +
                      " (0: continuum.temperature)"});
        s.add({.path = "continuum.wall_velocity_" + face, .type = ValueType::kDouble3,
               .default_value = std::array<double, 3>{0, 0, 0}, .units = "length/time",
               .doc = "velocity of the wall (its normal component is ignored) or of the reservoir on " + where});
        s.add({.path = "continuum.reservoir_density_" + face, .type = ValueType::kDouble, .default_value = 0.0,
               .min = 0.0, .units = "mass/length^3",
               .doc = "density of the reservoir on " + where + " (0: continuum.density)"});
        s.add({.path = "continuum.wall_concentration_" + face, .type = ValueType::kDouble, .default_value = -1.0,
               .min = -1.0, .max = 1.0, .units = "1",
               .doc = "concentration held on the wall (Dirichlet) or of the reservoir on " + where +
                      " (< 0: no flux of c through a wall; a reservoir uses continuum.initial_concentration)"});
      }
  };
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    const core::Config& c = ctx.config;
    LlnsParams p;
    p.gas.mass = c.get_double("continuum.mass");
    p.gas.diameter = c.get_double("continuum.diameter");
    p.gas.hard_sphere = c.get_string("continuum.transport") == "hard_sphere";
    p.gas.eta0 = c.get_double("continuum.eta");
    p.gas.kappa0 = c.get_double("continuum.kappa");
    p.gas.zeta = c.get_double("continuum.zeta");
    p.noise = c.get_bool("continuum.noise");
    const std::string w = c.get_string("continuum.rk3_weights");
    p.weights = w == "donev" ? RK3Weights::donev() : w == "balboa" ? RK3Weights::balboa() : RK3Weights::single_noise();
    ContinuumInit init;
    init.rho0 = c.get_double("continuum.density");
    init.T0 = c.get_double("continuum.temperature");
    init.velocity = c.get_double3("continuum.velocity");
    init.kind = c.get_string("continuum.initial");
    init.amplitude = c.get_double("continuum.wave_amplitude");
    init.mode = c.get_int3("continuum.wave_mode");
    init.cfl = c.get_double("continuum.cfl");
    p.concentration = c.get_bool("continuum.concentration");
    p.chi = c.get_double("continuum.chi");
    init.concentration = c.get_double("continuum.initial_concentration");
    if (p.concentration && !(p.chi > 0)) c.fail("continuum.chi", "continuum.concentration = true needs chi > 0");
    const core::Decomposition& dec = ctx.decomposition;
    for (int d = 0; d < 3; ++d)
      for (int side = 0; side < 2; ++side) {
        const std::string face = face_suffix(d, side);
        FaceBoundary& b = p.boundaries[d][side];
        const std::string key = "continuum.boundary_" + face;
        const std::string name = c.get_string(key);
        if (!boundary_kind_from_name(name, b.kind)) c.fail(key, "unknown boundary \"" + name + "\"");
        const double Tw = c.get_double("continuum.wall_temperature_" + face);
        const double rr = c.get_double("continuum.reservoir_density_" + face);
        b.temperature = Tw > 0 ? Tw : init.T0;
        b.density = rr > 0 ? rr : init.rho0;
        b.velocity = c.get_double3("continuum.wall_velocity_" + face);
        b.concentration = c.get_double("continuum.wall_concentration_" + face);
        if (b.reservoir() && b.concentration < 0) b.concentration = init.concentration;
        if (!dec.grid().active(d)) continue;
        if (b.periodic() && !dec.periodic(d))
          c.fail(key, std::string("grid.periodic is false along ") + "xyz"[d] +
                          ": this face needs a wall or reservoir (noslip_isothermal, noslip_adiabatic, "
                          "slip_isothermal, slip_adiabatic, reservoir)");
        if (!b.periodic() && dec.periodic(d))
          c.fail(key, "\"" + name + "\" on a periodic direction: set grid.periodic to false along " + "xyz"[d]);
      }
    if (!p.gas.hard_sphere && (p.gas.eta0 <= 0 || p.gas.kappa0 <= 0) && p.noise)
      c.fail("continuum.transport", "\"constant\" needs continuum.eta > 0 and continuum.kappa > 0 with noise on");
    try {
      return std::make_unique<Continuum>(ctx, p, init, c.get_string("continuum.scheme"));
    } catch (const Error& e) {
      // The solvers refuse grids (no active direction, blocks thinner than
      // the ghost width): the deck's grid is at fault, not the scheme.
      if (e.kind() == ErrorKind::kConfig) c.fail("grid.cells", e.message() + " (continuum.scheme = \"" +
                                                               c.get_string("continuum.scheme") + "\")");
      throw;
    }
  };
  return t;
}

std::optional<double> Continuum::suggested_dt() const { return solver_->stable_dt(U_, init_.cfl); }

void Continuum::advance(std::int64_t step, double /*time*/, double dt) {
  // The Simulation times the whole step as phase "continuum"; its parts come
  // from the solver's own clocks.
  if (!warned_) {
    warned_ = true;
    const double limit = solver_->stable_dt(U_, 1.0);
    if (dt > limit)
      log_->warn("run.dt = " + std::to_string(dt) + " exceeds the advective/diffusive stability limit " +
                 std::to_string(limit) + " of the initial state (continuum)");
  }
  const auto before = solver_->phase_seconds();
  solver_->advance(U_, dt, step);
  const auto after = solver_->phase_seconds();
  for (std::size_t p = 0; p < 3; ++p) timers_->add(phases_[p], after[p] - before[p]);
}

void Continuum::observables(std::vector<std::pair<std::string, double>>& out) const {
  const auto tot = conserved_totals(U_, *dec_);
  out.emplace_back("continuum.mass", tot[0]);
  out.emplace_back("continuum.momentum_x", tot[1]);
  out.emplace_back("continuum.momentum_y", tot[2]);
  out.emplace_back("continuum.momentum_z", tot[3]);
  out.emplace_back("continuum.energy", tot[4]);
  if (solver_->params().concentration) out.emplace_back("continuum.species_mass", species_total(U_, *dec_));
}

std::vector<OutputField> Continuum::output_fields() const {
  const bool conc = solver_->params().concentration;
  solver_->cell_fields(U_, derived_);
  using namespace core::dimension;
  std::vector<OutputField> out{{"rho", &U_, kRho, kMassDensity},      {"jx", &U_, kJx, kMomentumDensity},
                               {"jy", &U_, kJy, kMomentumDensity},    {"jz", &U_, kJz, kMomentumDensity},
                               {"E", &U_, kEnergy, kEnergyDensity},   {"T", &derived_, 0, kTemperature},
                               {"vx", &derived_, 1, kVelocity},       {"vy", &derived_, 2, kVelocity},
                               {"vz", &derived_, 3, kVelocity}};
  if (conc) {
    out.push_back({"rho_c", &U_, kRhoC, kMassDensity});
    out.push_back({"c", &derived_, 4, kNone});
  }
  return out;
}

void Continuum::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  static constexpr const char* kNames[6] = {"rho", "jx", "jy", "jz", "E", "rho_c"};
  for (int c = 0; c < solver_->num_components(); ++c) file.write_field(group + "/" + kNames[c], U_, c, *dec_);
  file.write_attribute(group, "warned", std::int64_t{warned_ ? 1 : 0});
  // The flux register of the last step (the hybrid refluxes from it), if it has faces.
  const llns::FluxRegister& reg = solver_->flux_register();
  if (!reg.empty()) {
    const llns::FluxRegister::Saved saved = reg.save();
    file.write_vector(group + "/flux_register_faces", saved.rects);
    file.write_vector(group + "/flux_register", saved.values);
  }
}

void Continuum::restore(const io::H5File& file, const std::string& group) {
  static constexpr const char* kNames[6] = {"rho", "jx", "jy", "jz", "E", "rho_c"};
  for (int c = 0; c < solver_->num_components(); ++c) file.read_field(group + "/" + kNames[c], U_, c, *dec_);
  if (solver_->scheme() != "collocated") solver_->fill_ghosts(U_);
  warned_ = file.read_attribute_int(group, "warned") != 0;
  if (file.exists(group + "/flux_register"))
    solver_->flux_register().restore(
        {file.read_vector_int(group + "/flux_register_faces"), file.read_vector_double(group + "/flux_register")});
}

std::optional<Fault> Continuum::check(std::int64_t step) const {
  const core::Box& box = dec_->local_box();
  const IdealGas& gas = solver_->params().gas;
  const bool staggered = solver_->scheme() != "collocated";
  if (staggered) solver_->cell_fields(U_, derived_);
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const double r = U_(kRho, i, j, k);
        double e = U_(kEnergy, i, j, k);
        bool finite = std::isfinite(r) && std::isfinite(e);
        for (int a = 1; a < U_.num_components(); ++a) finite = finite && std::isfinite(U_(a, i, j, k));
        const double j2 = U_(kJx, i, j, k) * U_(kJx, i, j, k) + U_(kJy, i, j, k) * U_(kJy, i, j, k) +
                          U_(kJz, i, j, k) * U_(kJz, i, j, k);
        // Staggered: T from the cell velocity v̄ of the two faces (docs/theory.md §4).
        const double T = !(finite && r > 0) ? 0
                         : staggered        ? derived_(0, i, j, k)
                                            : (e / r - 0.5 * j2 / (r * r)) / gas.cv();
        std::string what;
        if (!finite)
          what = "state is not finite (NaN or inf)";
        else if (r <= 0)
          what = "negative density " + std::to_string(r);
        else if (T <= 0)
          what = "negative temperature " + std::to_string(T);
        if (what.empty()) continue;
        std::ostringstream w;
        w << "step " << step << ", cell (" << box.lo[0] + i << ", " << box.lo[1] + j << ", " << box.lo[2] + k << ")";
        return Fault{w.str(), "continuum: " + what};
      }
  return std::nullopt;
}

const core::Field& Continuum::native_velocities() const {
  if (native_v_.num_components() == 0) native_v_ = dec_->make_field({"vx", "vy", "vz"}, 0);
  if (const auto* st = dynamic_cast<const StaggeredRK3*>(solver_.get())) {
    st->face_velocities(U_, native_v_);
  } else {
    solver_->cell_fields(U_, derived_);
    const core::Box& box = dec_->local_box();
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j)
          for (int i = 0; i < box.n[0]; ++i) native_v_(a, i, j, k) = derived_(1 + a, i, j, k);
  }
  return native_v_;
}

}  // namespace fluctus::sim
