/// \file bead.hpp
/// \brief A smooth hard sphere suspended in the particle fluid (docs/theory.md "Suspended structures").
#pragma once

#include <array>

namespace fluctus::structures {

/// \brief A Brownian bead: a smooth hard sphere of radius `radius` and mass
/// `mass` moving ballistically between collisions with the particles.
/// Collisions are elastic and smooth (impulse along the line of centres), so
/// the bead never spins and momentum and energy are conserved exactly.
struct Bead {
  std::array<double, 3> position{0, 0, 0};  ///< centre X (length units)
  std::array<double, 3> velocity{0, 0, 0};  ///< V (length/time units)
  double radius = 1.0;                      ///< a (length units)
  double mass = 1.0;                        ///< M (mass units)
  std::array<double, 3> impulse{0, 0, 0};   ///< Σ of the impulses the particles gave it (momentum units)
};

/// \brief The earliest time t ≥ 0 at which a particle at relative position
/// r = x − X (the minimum image) with relative velocity u = v − V touches a
/// sphere of radius a while approaching it (|r + u t| = a, (r + u t)·u < 0);
/// +∞ if it never does. A particle already on or inside the surface that
/// approaches gives 0 (round-off after a collision); one moving away gives +∞.
[[nodiscard]] double sphere_contact_time(const std::array<double, 3>& r, const std::array<double, 3>& u, double a);

/// \brief The elastic smooth-sphere collision of a particle of mass m and
/// velocity v (overwritten) with the bead, at relative position r = x − X
/// (on the surface up to round-off): with n = r/|r| and u_n = (v − V)·n < 0,
/// the impulse J = −2 m M u_n/(m + M) along n goes to the particle
/// (v' = v + (J/m) n) and −J n to the bead (V' = V − (J/M) n). Adds −J n to
/// bead.impulse. Returns J (momentum units). `scale` ≠ 1 multiplies J: a
/// deliberately broken rule (energy not conserved) for the tests that must fail.
double collide(Bead& bead, const std::array<double, 3>& r, double* v, double m, double scale = 1.0);

}  // namespace fluctus::structures
