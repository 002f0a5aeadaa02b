/// \file particles_deck.cpp
/// \brief The `[particles]` keys: declaration, reading, checks.
#include "fluctus/sim/particles_deck.hpp"

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "fluctus/particles/particle_domain.hpp"

namespace fluctus::sim {

namespace {

using particles::BoundaryKind;
using particles::FaceBoundary;

/// "x_lo", "y_hi", ...: the face part of the boundary key names.
std::string face_suffix(int d, int side) { return std::string(1, "xyz"[d]) + (side ? "_hi" : "_lo"); }

}  // namespace

particles::CollisionModelRegistry particle_collision_models() {
  particles::CollisionModelRegistry r;
  particles::register_builtin_collision_models(r);
  return r;
}

void declare_particles_keys(core::Schema& s) {
  using core::ValueType;
  s.section("particles", "DSMC particle fluid: initial gas, collision model, boundaries, sampling onto the "
                         "hydro cells (docs/user-guide.md \"Particles\")");
  std::vector<std::string> models = particle_collision_models().names();
  models.push_back("none");
  s.add({.path = "particles.collision_model", .type = ValueType::kString, .default_value = std::string("dsmc"),
         .choices = models, .units = "",
         .doc = "collision model by registry name (\"dsmc\": Bird's NTC hard spheres; \"idsmc\", \"shsd\": the "
                "grid-free Isotropic DSMC and stochastic hard spheres, every molecule simulated), or "
                "none (free molecular flow)"});
  s.add({.path = "particles.mass", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
         .min_exclusive = true, .units = "mass", .doc = "molecular mass m"});
  s.add({.path = "particles.diameter", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
         .min_exclusive = true, .units = "length", .doc = "hard-sphere diameter d"});
  s.add({.path = "particles.chi", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0, .units = "1",
         .doc = "idsmc, shsd: collision rate of pairs closer than d in units of the hard-sphere rate (idsmc "
                "(3chi/(4d)) v_r, shsd (3chi/d) v_n; docs/theory.md \"Grid-free particle fluids\")"});
  s.add({.path = "particles.density", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
         .min_exclusive = true, .units = "mass/length^3",
         .doc = "initial mass density ρ = n m (with a linear profile: at the low face of profile_axis)"});
  s.add({.path = "particles.particles_per_cell", .type = ValueType::kDouble, .default_value = 10.0, .min = 0.0,
         .min_exclusive = true, .units = "1",
         .doc = "simulation particles per particle cell at the mean density; sets N_ef = n̄ V_c / this"});
  s.add({.path = "particles.temperature", .type = ValueType::kDouble, .default_value = 1.0, .min = 0.0,
         .min_exclusive = true, .units = "energy (k_B = 1)",
         .doc = "initial temperature (with a linear profile: at the low face)"});
  s.add({.path = "particles.velocity", .type = ValueType::kDouble3,
         .default_value = std::array<double, 3>{0, 0, 0}, .units = "length/time",
         .doc = "initial mean velocity (with a linear profile: at the low face)"});
  s.add({.path = "particles.concentration", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
         .max = 1.0, .units = "1",
         .doc = "fraction of species 1 (binary mixture of mechanically identical species 0 and 1; with a "
                "linear profile: at the low face)"});
  s.add({.path = "particles.profile_axis", .type = ValueType::kString, .default_value = std::string("x"),
         .choices = {"x", "y", "z"}, .units = "", .doc = "direction of every linear profile"});
  const char* kProfiled[4][3] = {{"density", "mass/length^3", "mass density"},
                                 {"temperature", "energy (k_B = 1)", "temperature"},
                                 {"velocity", "length/time", "mean velocity"},
                                 {"concentration", "1", "fraction of species 1"}};
  for (const auto& q : kProfiled) {
    const std::string name = q[0];
    s.add({.path = "particles." + name + "_profile", .type = ValueType::kString,
           .default_value = std::string("uniform"), .choices = {"uniform", "linear"}, .units = "",
           .doc = std::string("initial ") + q[2] + ": uniform, or linear along profile_axis from particles." +
                  name + " (low face) to particles." + name + "_hi (high face)"});
    if (name == "velocity")
      s.add({.path = "particles.velocity_hi", .type = ValueType::kDouble3,
             .default_value = std::array<double, 3>{0, 0, 0}, .units = q[1],
             .doc = "mean velocity at the high face of a linear profile"});
    else
      s.add({.path = "particles." + name + "_hi", .type = ValueType::kDouble, .default_value = 0.0, .min = 0.0,
             .max = name == "concentration" ? std::optional<double>(1.0) : std::nullopt, .units = q[1],
             .doc = std::string(q[2]) + " at the high face of a linear profile" +
                    (name == "concentration" ? "" : " (> 0 when linear)")});
  }
  s.add({.path = "particles.refinement", .type = ValueType::kInt3,
         .default_value = std::array<std::int64_t, 3>{1, 1, 1}, .min = 1.0, .units = "1",
         .doc = "particle cells per hydro cell along x, y, z (inactive directions: 1)"});
  s.add({.path = "particles.sample_every", .type = ValueType::kInt, .default_value = std::int64_t{1}, .min = 1.0,
         .units = "steps", .doc = "interval of the samples that make the particles_*_mean output fields"});
  s.add({.path = "particles.sample_stress", .type = ValueType::kBool, .default_value = false, .units = "",
         .doc = "sample the stress tensor, heat flux and pressure per hydro cell (kinetic part over the flight "
                "between collisions, collisional part for idsmc and shsd): output fields particles_Pxx .. "
                "particles_Pzz, particles_qx .. particles_qz, particles_p and their _mean"});
  s.add({.path = "particles.tally_axis", .type = ValueType::kString, .default_value = std::string("none"),
         .choices = {"none", "x", "y", "z"}, .units = "",
         .doc = "count what particles carry across every hydro-cell face normal to this axis (particles::FaceTally): "
                "output fields particles_tally_{mass, jx, jy, jz, energy}, the mean flux through each cell's low "
                "face per unit area and time since the start"});
  s.add({.path = "particles.snapshots", .type = ValueType::kBool, .default_value = false, .units = "",
         .doc = "write every particle (x, v, id, species) to <run.name>_particles_<step>.h5 at each field output"});
  s.add({.path = "particles.dt_over_tau", .type = ValueType::kDouble, .default_value = 0.2, .min = 0.0,
         .min_exclusive = true, .units = "1",
         .doc = "with run.dt = 0: the time step in mean collision times τ = λ/⟨v⟩ of the initial gas "
                "(idsmc, shsd: λ = 1/(√2 π n χ D²), their collision rate)"});
  s.add({.path = "particles.seed", .type = ValueType::kInt, .default_value = std::int64_t{0}, .min = 0.0,
         .max = 4294967295.0, .units = "1", .doc = "key of the particles' random numbers; 0: run.seed"});
  for (int d = 0; d < 3; ++d)
    for (int side = 0; side < 2; ++side) {
      const std::string face = face_suffix(d, side);
      const std::string where = std::string("the ") + (side ? "high" : "low") + " " + "xyz"[d] + " face";
      s.add({.path = "particles.boundary_" + face, .type = ValueType::kString,
             .default_value = std::string("periodic"), .choices = {"periodic", "specular", "diffuse"}, .units = "",
             .doc = "what a particle crossing " + where + " meets; periodic exactly where grid.periodic is"});
      s.add({.path = "particles.wall_temperature_" + face, .type = ValueType::kDouble, .default_value = 0.0,
             .min = 0.0, .units = "energy (k_B = 1)",
             .doc = "temperature of a diffuse wall on " + where + " (0: particles.temperature)"});
      s.add({.path = "particles.wall_velocity_" + face, .type = ValueType::kDouble3,
             .default_value = std::array<double, 3>{0, 0, 0}, .units = "length/time",
             .doc = "velocity of a diffuse wall on " + where + " (its normal component is ignored)"});
    }
}

ParticlesDeck read_particles_keys(const core::Config& c, const core::Decomposition& dec) {
  ParticlesDeck out;
  ParticlesParams& p = out.params;
  p.dsmc.mass = c.get_double("particles.mass");
  p.dsmc.diameter = c.get_double("particles.diameter");
  p.dsmc.chi = c.get_double("particles.chi");
  p.collision_model = c.get_string("particles.collision_model");
  p.refinement = c.get_int3("particles.refinement");
  p.sample_every = c.get_int("particles.sample_every");
  p.snapshots = c.get_bool("particles.snapshots");
  p.sample_stress = c.get_bool("particles.sample_stress");
  {
    const std::string a = c.get_string("particles.tally_axis");
    p.tally_axis = a == "x" ? 0 : a == "y" ? 1 : a == "z" ? 2 : -1;
  }
  p.dt_over_tau = c.get_double("particles.dt_over_tau");
  p.seed = static_cast<std::uint32_t>(c.get_int("particles.seed"));
  particles::GasInit& g = p.init;
  const std::string axis = c.get_string("particles.profile_axis");
  g.axis = axis == "x" ? 0 : axis == "y" ? 1 : 2;
  if (!dec.grid().active(g.axis) &&
      (c.get_string("particles.density_profile") == "linear" ||
       c.get_string("particles.temperature_profile") == "linear" ||
       c.get_string("particles.velocity_profile") == "linear" ||
       c.get_string("particles.concentration_profile") == "linear"))
    c.fail("particles.profile_axis", "\"" + axis + "\" is an inactive direction of the grid (one cell)");
  const auto linear = [&](const std::string& q) { return c.get_string("particles." + q + "_profile") == "linear"; };
  const auto hi = [&](const std::string& q, double lo, bool positive) {
    if (!linear(q)) return lo;
    const double v = c.get_double("particles." + q + "_hi");
    if (positive && !(v > 0)) c.fail("particles." + q + "_hi", "must be > 0 with " + q + "_profile = \"linear\"");
    return v;
  };
  const double rho_lo = c.get_double("particles.density");
  const double rho_hi = hi("density", rho_lo, true);
  g.density_lo = rho_lo;
  g.density_hi = rho_hi;
  g.k_B_T_lo = c.get_double("particles.temperature");
  g.k_B_T_hi = hi("temperature", g.k_B_T_lo, true);
  g.velocity_lo = c.get_double3("particles.velocity");
  g.velocity_hi = linear("velocity") ? c.get_double3("particles.velocity_hi") : g.velocity_lo;
  g.concentration_lo = c.get_double("particles.concentration");
  g.concentration_hi = hi("concentration", g.concentration_lo, false);
  // N_ef from the mean number density: n̄ V_c = N_ef × particles_per_cell.
  p.mean_density = 0.5 * (rho_lo + rho_hi);
  const double ppc = c.get_double("particles.particles_per_cell");
  particles::DomainBoundaries& bc = out.boundaries;
  for (int d = 0; d < 3; ++d)
    for (int side = 0; side < 2; ++side) {
      const std::string face = face_suffix(d, side);
      const std::string key = "particles.boundary_" + face;
      const std::string kind = c.get_string(key);
      FaceBoundary& b = bc.face[static_cast<std::size_t>(d)][static_cast<std::size_t>(side)];
      const double Tw = c.get_double("particles.wall_temperature_" + face);
      if (kind == "periodic") b = FaceBoundary::periodic();
      if (kind == "specular") b = FaceBoundary::specular();
      if (kind == "diffuse")
        b = FaceBoundary::diffuse(Tw > 0 ? Tw : g.k_B_T_lo, c.get_double3("particles.wall_velocity_" + face));
      if (b.kind == BoundaryKind::kPeriodic && !dec.periodic(d))
        c.fail(key, std::string("grid.periodic is false along ") + "xyz"[d] +
                        ": this face needs a wall (specular, diffuse)");
      if (b.kind != BoundaryKind::kPeriodic && dec.periodic(d))
        c.fail(key, "\"" + kind + "\" on a periodic direction: set grid.periodic to false along " + "xyz"[d]);
    }
  const particles::ParticleDomain probe(dec, p.refinement);
  const core::Grid& cells = probe.global_cells();
  const double n_cells = static_cast<double>(cells.num_cells());
  const double total = ppc * n_cells;
  if (total > 4e18) c.fail("particles.particles_per_cell", "more than 4e18 particles");
  g.num_particles = static_cast<std::uint64_t>(std::llround(total));
  p.dsmc.n_eff = p.mean_density / p.dsmc.mass * cells.cell_volume() / ppc;
  p.dsmc.vr_max_init = 5.0 * std::sqrt(std::fmax(g.k_B_T_lo, g.k_B_T_hi) / p.dsmc.mass);
  return out;
}

}  // namespace fluctus::sim
