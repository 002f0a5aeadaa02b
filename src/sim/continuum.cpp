#include "fluctus/sim/continuum.hpp"

#include "fluctus/sim/continuum_deck.hpp"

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
  ComponentType t;
  t.name = "continuum";
  t.doc = "fluctuating compressible Navier-Stokes (LLNS) solver";
  t.declare = declare_continuum_keys;
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    const core::Config& c = ctx.config;
    const ContinuumDeck deck = read_continuum_keys(c, ctx.decomposition);
    try {
      return std::make_unique<Continuum>(ctx, deck.params, deck.init, deck.scheme);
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
