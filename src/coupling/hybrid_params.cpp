/// \file hybrid_params.cpp
/// \brief The continuum gas of a particle fluid; the hybrid's geometric checks.
#include "fluctus/coupling/hybrid_params.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::coupling {

ConsistentGas consistent_gas(const std::string& model, const particles::DsmcParams& p) {
  const std::string where = "particles.collision_model";
  if (model == "shsd")
    throw Error(ErrorKind::kConfig, where,
                "\"shsd\" is a non-ideal fluid (its pressure has a collisional part, docs/theory.md) and the "
                "continuum is an ideal gas: the interface would not be in mechanical equilibrium; use \"dsmc\"");
  if (model == "idsmc")
    throw Error(ErrorKind::kConfig, where,
                "\"idsmc\" in the hybrid needs the continuum's conductivity kinetic + collisional, whose "
                "collisional part is not derived yet; use \"dsmc\"");
  if (model != "dsmc")
    throw Error(ErrorKind::kConfig, where,
                "the hybrid couples a collisional particle fluid (\"dsmc\"), not \"" + model + "\"");
  ConsistentGas g;
  g.continuum.mass = p.mass;
  g.continuum.diameter = p.diameter;
  g.continuum.hard_sphere = true;
  g.continuum.zeta = 0.0;
  g.reservoir = g.continuum;
  g.noise_scale = std::sqrt(p.n_eff);
  g.interaction_range = 0.0;
  return g;
}

double reservoir_length_needed(const ConsistentGas& gas, double k_B_T_max, double mass, double dt_particle) {
  return gas.interaction_range + 3.0 * std::sqrt(2.0 * k_B_T_max / mass) * dt_particle;
}

double particle_courant(double speed_max, double k_B_T_max, double mass, double dt_particle,
                        const core::Grid& cells) {
  double dx = std::numeric_limits<double>::infinity();
  for (int d = 0; d < 3; ++d)
    if (cells.active(d)) dx = std::min(dx, cells.dx(d));
  if (!std::isfinite(dx)) return 0.0;
  return (speed_max + 3.0 * std::sqrt(2.0 * k_B_T_max / mass)) * dt_particle / dx;
}

void check_hybrid_steps(const HybridParams& params, const ConsistentGas& gas, const core::Grid& hydro,
                        const core::Grid& cells, double dt, double k_B_T_max, double speed_max) {
  const double mass = gas.continuum.mass;
  const double dt_p = dt / params.substeps;
  const double courant = particle_courant(speed_max, k_B_T_max, mass, dt_p, cells);
  if (courant > 1.0)
    throw Error(ErrorKind::kConfig, "hybrid.substeps",
                "the particle Courant number (|u| + 3 sqrt(2 k_B T/m)) dt/(K dx) is " + std::to_string(courant) +
                    " > 1 at dt = " + std::to_string(dt) + ", K = " + std::to_string(params.substeps) +
                    ": raise K to at least " + std::to_string(static_cast<int>(std::ceil(params.substeps * courant))));
  const double need = reservoir_length_needed(gas, k_B_T_max, mass, dt_p);
  for (int d = 0; d < 3; ++d) {
    if (params.patch.n[d] >= hydro.cells(d)) continue;  // no shell along d
    const double dx = hydro.dx(d);
    const char axis = "xyz"[d];
    if (params.reservoir_width * dx < need)
      throw Error(ErrorKind::kConfig, "hybrid.reservoir_width",
                  std::to_string(params.reservoir_width) + " cell(s) of " + std::to_string(dx) + " along " + axis +
                      " are shorter than the " + std::to_string(need) +
                      " the reservoir needs (interaction range + 3 sqrt(2 k_B T/m) dt/K): widen it or raise K");
    if (params.patch.n[d] * dx < need)
      throw Error(ErrorKind::kConfig, "hybrid.patch_n",
                  std::string("the patch is ") + std::to_string(params.patch.n[d] * dx) + " thick along " + axis +
                      ", thinner than the " + std::to_string(need) +
                      " a reservoir particle can reach in one substep: make it thicker or raise K");
  }
}

}  // namespace fluctus::coupling
