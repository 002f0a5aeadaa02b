/// \file piston.cpp
/// \brief Contact time and elastic collision of a particle with the piston.
#include "fluctus/structures/piston.hpp"

#include <cmath>
#include <limits>

namespace fluctus::structures {

double plane_contact_time(double gap, double u, int side) {
  const double closing = -static_cast<double>(side) * u;
  if (!(closing > 0.0)) return std::numeric_limits<double>::infinity();
  return std::fmax(gap, 0.0) / closing;
}

double collide(Piston& piston, double& v_x, double m, double scale) {
  const double M = piston.mass, V = piston.velocity, v = v_x;
  // The 1D elastic collision (docs/theory.md "Suspended structures").
  const double V_new = V + scale * (2.0 * m * (v - V) / (M + m));
  v_x = v + scale * (2.0 * M * (V - v) / (M + m));
  const double impulse = M * (V_new - V);
  piston.velocity = V_new;
  piston.impulse += impulse;
  return impulse;
}

}  // namespace fluctus::structures
