/// \file continuum_deck.cpp
/// \brief The `[continuum]` keys and what they give.
#include "fluctus/sim/continuum_deck.hpp"

#include <string>
#include <vector>

#include "fluctus/core/error.hpp"

namespace fluctus::sim {

using namespace llns;

namespace {

/// "x_lo", "y_hi", ...: the face part of the boundary key names.
std::string face_suffix(int d, int side) { return std::string(1, "xyz"[d]) + (side ? "_hi" : "_lo"); }

}  // namespace

void declare_continuum_keys(core::Schema& s) {
  using core::ValueType;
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
}

ContinuumDeck read_continuum_keys(const core::Config& c, const core::Decomposition& decomposition) {
  ContinuumDeck deck;
  LlnsParams& p = deck.params;
  ContinuumInit& init = deck.init;
  deck.scheme = c.get_string("continuum.scheme");
  p.gas.mass = c.get_double("continuum.mass");
  p.gas.diameter = c.get_double("continuum.diameter");
  p.gas.hard_sphere = c.get_string("continuum.transport") == "hard_sphere";
  p.gas.eta0 = c.get_double("continuum.eta");
  p.gas.kappa0 = c.get_double("continuum.kappa");
  p.gas.zeta = c.get_double("continuum.zeta");
  p.noise = c.get_bool("continuum.noise");
  const std::string w = c.get_string("continuum.rk3_weights");
  p.weights = w == "donev" ? RK3Weights::donev() : w == "balboa" ? RK3Weights::balboa() : RK3Weights::single_noise();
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
      if (!decomposition.grid().active(d)) continue;
      if (b.periodic() && !decomposition.periodic(d))
        c.fail(key, std::string("grid.periodic is false along ") + "xyz"[d] +
                        ": this face needs a wall or reservoir (noslip_isothermal, noslip_adiabatic, "
                        "slip_isothermal, slip_adiabatic, reservoir)");
      if (!b.periodic() && decomposition.periodic(d))
        c.fail(key, "\"" + name + "\" on a periodic direction: set grid.periodic to false along " + "xyz"[d]);
    }
  if (!p.gas.hard_sphere && (p.gas.eta0 <= 0 || p.gas.kappa0 <= 0) && p.noise)
    c.fail("continuum.transport", "\"constant\" needs continuum.eta > 0 and continuum.kappa > 0 with noise on");
  return deck;
}

}  // namespace fluctus::sim
