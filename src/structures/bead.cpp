/// \file bead.cpp
/// \brief Contact time and elastic collision of a particle with a smooth hard sphere.
#include "fluctus/structures/bead.hpp"

#include <cmath>
#include <limits>

namespace fluctus::structures {

double sphere_contact_time(const std::array<double, 3>& r, const std::array<double, 3>& u, double a) {
  const double ru = r[0] * u[0] + r[1] * u[1] + r[2] * u[2];
  if (!(ru < 0.0)) return std::numeric_limits<double>::infinity();  // moving apart (or at rest)
  const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  const double c = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - a * a;
  if (c <= 0.0) return 0.0;  // on or inside the surface, approaching: collide now
  const double disc = ru * ru - uu * c;
  if (disc < 0.0) return std::numeric_limits<double>::infinity();  // misses
  // The smaller root of uu t² + 2 ru t + c = 0 in the form without
  // cancellation (ru < 0): t = c / (−ru + sqrt(disc)).
  return c / (-ru + std::sqrt(disc));
}

double collide(Bead& bead, const std::array<double, 3>& r, double* v, double m, double scale) {
  const double rr = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  const double n[3] = {r[0] / rr, r[1] / rr, r[2] / rr};
  double un = 0.0;
  for (int d = 0; d < 3; ++d) un += (v[d] - bead.velocity[static_cast<std::size_t>(d)]) * n[d];
  const double M = bead.mass;
  const double J = -2.0 * m * M * un / (m + M) * scale;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    v[d] += (J / m) * n[d];
    bead.velocity[u] -= (J / M) * n[d];
    bead.impulse[u] -= J * n[d];
  }
  return J;
}

}  // namespace fluctus::structures
