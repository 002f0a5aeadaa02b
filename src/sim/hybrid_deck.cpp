/// \file hybrid_deck.cpp
/// \brief The `[hybrid]` keys and their checks against `[continuum]` and `[particles]`.
#include "fluctus/sim/hybrid_deck.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/sim/particle_engine.hpp"

namespace fluctus::sim {

namespace {

double norm(const std::array<double, 3>& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

}  // namespace

void declare_hybrid_keys(core::Schema& s) {
  using core::ValueType;
  s.section("hybrid",
            "a particle patch inside the continuum, coupled by state and flux (AMAR, docs/theory.md); the "
            "continuum is [continuum], the particle fluid [particles]");
  s.add({.path = "hybrid.patch_lo", .type = ValueType::kInt3, .min = 0.0, .units = "cells",
         .doc = "first hydro cell of the particle patch along x, y, z (required)"});
  s.add({.path = "hybrid.patch_n", .type = ValueType::kInt3, .min = 1.0, .units = "cells",
         .doc = "hydro cells of the patch along x, y, z (required; the whole direction where the grid is inactive)"});
  s.add({.path = "hybrid.reservoir_width", .type = ValueType::kInt, .default_value = std::int64_t{1}, .min = 1.0,
         .units = "cells",
         .doc = "hydro cells of reservoir around the patch, refilled every substep; must reach farther than 3 "
                "sqrt(2 k_B T/m) dt/K"});
  s.add({.path = "hybrid.substeps", .type = ValueType::kInt, .default_value = std::int64_t{1}, .min = 1.0,
         .units = "1", .doc = "K: particle substeps per continuum step (dt_P = run.dt/K; particle Courant number <= 1)"});
  s.add({.path = "hybrid.reservoir_gradients", .type = ValueType::kString, .default_value = std::string("auto"),
         .choices = {"auto", "mean", "state", "none"}, .units = "",
         .doc = "gradients of u and T in the reservoir's Chapman-Enskog distribution: from a running mean of the "
                "continuum, from its state, or none (Maxwellian); auto: state if continuum.noise is false, else mean"});
  s.add({.path = "hybrid.mean_steps", .type = ValueType::kDouble, .default_value = 100.0, .min = 0.0,
         .min_exclusive = true, .units = "steps",
         .doc = "e-folding time of the running mean the reservoir's gradients come from (reservoir_gradients = mean)"});
}

HybridDeck read_hybrid_keys(const core::Config& c, const core::Decomposition& dec) {
  for (const char* section : {"continuum", "particles"})
    if (!c.has_section(section))
      c.fail("hybrid", std::string("the hybrid needs a [") + section + "] section (the " +
                           (section[0] == 'c' ? "continuum solver" : "particle fluid of the patch") + ")");
  HybridDeck deck;
  deck.continuum = read_continuum_keys(c, dec);
  deck.particles = read_particles_keys(c, dec);
  const core::Grid& grid = dec.grid();
  coupling::HybridParams& h = deck.hybrid;
  h.patch.lo = c.get_int3("hybrid.patch_lo");
  h.patch.n = c.get_int3("hybrid.patch_n");
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const std::string axis(1, "xyz"[d]);
    if (h.patch.lo[u] + h.patch.n[u] > grid.cells(d))
      c.fail("hybrid.patch_n", "the patch, cells " + std::to_string(h.patch.lo[u]) + " to " +
                                   std::to_string(h.patch.lo[u] + h.patch.n[u] - 1) + " along " + axis +
                                   ", leaves the grid of " + std::to_string(grid.cells(d)) + " cells");
    if (!grid.active(d) && h.patch.n[u] != 1)
      c.fail("hybrid.patch_n", axis + " is inactive (one cell): the patch spans it, patch_n = 1");
  }
  h.reservoir_width = static_cast<int>(c.get_int("hybrid.reservoir_width"));
  h.substeps = static_cast<int>(c.get_int("hybrid.substeps"));
  h.mean_steps = c.get_double("hybrid.mean_steps");
  const std::string grad = c.get_string("hybrid.reservoir_gradients");
  const bool noise = deck.continuum.params.noise;
  h.gradients = grad == "mean"    ? coupling::ReservoirGradients::kMean
                : grad == "state" ? coupling::ReservoirGradients::kState
                : grad == "none"  ? coupling::ReservoirGradients::kNone
                : noise           ? coupling::ReservoirGradients::kMean
                                  : coupling::ReservoirGradients::kState;
  check_particle_step_keys(c, h.substeps, "hybrid.substeps");

  if (deck.continuum.scheme != "collocated")
    c.fail("continuum.scheme",
           "the hybrid needs \"collocated\": the staggered momenta sit on faces, and the flux register of their "
           "control volumes does not bound the patch's cells");
  if (deck.continuum.params.concentration)
    c.fail("continuum.concentration", "the hybrid does not carry a concentration yet: the face tally counts no species");
  ParticlesParams& pp = deck.particles.params;
  try {
    deck.gas = coupling::consistent_gas(pp.collision_model, pp.dsmc);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::kConfig) c.fail(e.where(), e.message());
    throw;
  }
  const double rho0 = deck.continuum.init.rho0;
  if (std::fabs(pp.mean_density - rho0) > 1e-12 * rho0)
    c.fail("particles.density", "the hybrid fills its patch from the continuum: set it to continuum.density = " +
                                    num(rho0) + " (it sets N_ef with particles_per_cell)");
  if (pp.init.density_lo != pp.init.density_hi)
    c.fail("particles.density_profile", "the patch is filled from the continuum's state: no particle profile");
  pp.init.num_particles = 0;  // the patch is filled from the continuum's initial state

  // The continuum's gas is the particle fluid's unless the deck says otherwise.
  llns::LlnsParams& lp = deck.continuum.params;
  const auto given = [&](const char* key) { return c.where(key) != c.source_name(); };
  const llns::IdealGas& g = deck.gas.continuum;
  const auto override_warning = [&](const char* key, const std::string& deck_value, const std::string& consistent) {
    deck.warnings.push_back(c.where(key) + ": " + key + " = " + deck_value + " overrides the particle fluid's " +
                            consistent + ": the interface will not be in equilibrium");
  };
  llns::IdealGas out = g;
  if (given("continuum.mass") && lp.gas.mass != g.mass) {
    override_warning("continuum.mass", num(lp.gas.mass), num(g.mass));
    out.mass = lp.gas.mass;
  }
  if (given("continuum.diameter") && lp.gas.diameter != g.diameter) {
    override_warning("continuum.diameter", num(lp.gas.diameter), num(g.diameter));
    out.diameter = lp.gas.diameter;
  }
  if (given("continuum.transport") && !lp.gas.hard_sphere) {
    override_warning("continuum.transport", "\"constant\" (eta " + num(lp.gas.eta0) + ", kappa " + num(lp.gas.kappa0) + ")",
                     "hard-sphere eta(T), kappa(T)");
    out.hard_sphere = false;
    out.eta0 = lp.gas.eta0;
    out.kappa0 = lp.gas.kappa0;
  }
  if (given("continuum.zeta") && lp.gas.zeta != g.zeta) {
    override_warning("continuum.zeta", num(lp.gas.zeta), num(g.zeta));
    out.zeta = lp.gas.zeta;
  }
  lp.gas = out;
  lp.noise_scale = deck.gas.noise_scale;
  deck.continuum.init.fluctuation_scale = deck.gas.noise_scale;

  // Where the patch touches a wall, the particles must meet the continuum's wall.
  for (int d = 0; d < 3; ++d)
    for (int side = 0; side < 2; ++side) {
      const auto ud = static_cast<std::size_t>(d), us = static_cast<std::size_t>(side);
      const bool touches = side == 0 ? h.patch.lo[ud] == 0 : h.patch.lo[ud] + h.patch.n[ud] == grid.cells(d);
      const auto& b = lp.boundaries[ud][us];
      if (!grid.active(d) || !touches || b.periodic()) continue;
      const particles::FaceBoundary& pb = deck.particles.boundaries.face[ud][us];
      const std::string key = std::string("particles.boundary_") + "xyz"[d] + (side ? "_hi" : "_lo");
      const bool slip = b.kind == llns::BoundaryKind::kSlipAdiabatic;
      const bool diffuse = b.kind == llns::BoundaryKind::kNoSlipIsothermal;
      if (slip && pb.kind == particles::BoundaryKind::kSpecular) continue;
      if (diffuse && pb.kind == particles::BoundaryKind::kDiffuse && pb.k_B_T == b.temperature &&
          pb.velocity == b.velocity)
        continue;
      c.fail(key, "the patch touches this face: the particles' wall must be the continuum's (specular for "
                  "slip_adiabatic, diffuse at the same temperature and velocity for noslip_isothermal; the "
                  "others have no particle wall)");
    }

  // The hottest and fastest the run starts with.
  deck.k_B_T_max = deck.continuum.init.T0;
  deck.speed_max = norm(deck.continuum.init.velocity);
  for (int d = 0; d < 3; ++d)
    for (int side = 0; side < 2; ++side) {
      const auto& b = lp.boundaries[static_cast<std::size_t>(d)][static_cast<std::size_t>(side)];
      if (b.periodic()) continue;
      deck.k_B_T_max = std::max(deck.k_B_T_max, b.temperature);
      deck.speed_max = std::max(deck.speed_max, norm(b.velocity));
    }
  if (deck.continuum.init.kind == "sound_wave" || deck.continuum.init.kind == "shear_wave")  // velocity amplitude
    deck.speed_max += deck.continuum.init.amplitude * std::sqrt(llns::IdealGas::kGamma * deck.k_B_T_max / g.mass);
  const double dt = c.get_double("run.dt");
  if (dt > 0) {
    try {
      coupling::check_hybrid_steps(h, deck.gas, grid, particles::refine(grid, pp.refinement), dt, deck.k_B_T_max,
                                   deck.speed_max);
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::kConfig) c.fail(e.where(), e.message());
      throw;
    }
  }
  return deck;
}

}  // namespace fluctus::sim
