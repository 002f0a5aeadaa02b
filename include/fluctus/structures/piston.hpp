/// \file piston.hpp
/// \brief A rigid plane normal to x moving along x in the particle fluid (docs/theory.md "Suspended structures").
#pragma once

namespace fluctus::structures {

/// \brief An adiabatic piston: a rigid plane x = X spanning the transverse
/// box, of mass M, moving along x. Particles reflect elastically off either
/// side and never cross it.
struct Piston {
  double position = 0.0;  ///< X (length units)
  double velocity = 0.0;  ///< V (length/time units)
  double mass = 1.0;      ///< M (mass units)
  double impulse = 0.0;   ///< Σ of the x-impulses the particles gave it (momentum units)
};

/// \brief The time t ≥ 0 at which a particle on side `side` (−1: x < X,
/// +1: x > X) at gap g = side (x − X) ≥ 0 (clamped at 0: round-off) reaches
/// the plane with relative velocity u = v_x − V; +∞ unless it approaches (side u < 0).
[[nodiscard]] double plane_contact_time(double gap, double u, int side);

/// \brief The elastic collision of a particle of mass m and x-velocity v_x
/// (overwritten) with the piston (docs/theory.md): V' = V + 2m(v_x − V)/(M + m),
/// v_x' = v_x + 2M(V − v_x)/(M + m). Adds the impulse to piston.impulse and
/// returns it. `scale` ≠ 1 multiplies both changes (a broken rule for tests).
double collide(Piston& piston, double& v_x, double m, double scale = 1.0);

}  // namespace fluctus::structures
