// Shared set-up of the DSMC regression tests: a hard-sphere gas in reduced
// units (m = 1, d = 1, k_B T = 1) with the physical density chosen so that the
// mean free path is twice the cell size, λ = 1/(sqrt(2) π n d²) = 2 Δx, and
// N_ef = n V_c / particles_per_cell. Also the Couette channel (run_couette)
// that measures the shear viscosity of any collision model, batch by batch.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <numbers>
#include <vector>

#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/sampling.hpp"
#include "batch_estimate.hpp"

namespace fluctus::particles::test {

struct Gas {
  double dx = 1.0;                ///< cell size
  double lambda = 2.0;            ///< mean free path
  double particles_per_cell = 20;
  [[nodiscard]] double n_phys() const { return 1.0 / (std::sqrt(2.0) * std::numbers::pi * lambda); }
  [[nodiscard]] double n_eff() const { return n_phys() * dx * dx * dx / particles_per_cell; }
  /// Mean collision time λ/⟨v⟩ at k_B T = 1, m = 1.
  [[nodiscard]] double tau() const { return lambda / std::sqrt(8.0 / std::numbers::pi); }
};

/// \brief Peculiar temperature k_B T = (Σ m |v − u|²) / (3N) of the store (m = 1).
inline double temperature(const ParticleStore& s) {
  const ParticleTotals t = totals(s, 1.0);
  const double n = static_cast<double>(s.size());
  double u2 = 0;
  for (double p : t.momentum) u2 += (p / n) * (p / n);
  return (2.0 * t.kinetic_energy / n - u2) / 3.0;
}

/// \brief Least-squares slope of y_i against x_i.
inline double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y) {
  const auto n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i] / n;
    my += y[i] / n;
  }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
  }
  return sxy / sxx;
}

/// \brief Mean of independent batch estimates and its standard error.
using fluctus::test::batch_estimate;
using fluctus::test::BatchEstimate;

/// \brief A Couette channel: diffuse walls at y = 0 and y = L moving at ∓u_w
/// along x, both at k_B T = 1, periodic in x and z; `cells` sampling (and
/// tally) slabs across y. Any collision model (Dsmc hands the grid-free ones
/// the periodicity of the faces, so their pairs cross x and z by the minimum image).
struct CouetteChannel {
  std::array<double, 3> box{1.0, 20.0, 1.0};  ///< L_x, channel width L (y), L_z (length units)
  int cells = 80;                              ///< sampling slabs across y
  std::uint64_t particles = 3200;              ///< simulation particles
  double dt = 0.1;                             ///< time step (time units)
  double u_wall = 0.8;                         ///< walls at ∓u_w along x (length/time units)
  double start_fraction = 0.8;                 ///< initial linear profile, ∓start_fraction u_w at the walls
  double skip = 5.0;                           ///< the fit leaves out slabs whose centre is this close to a wall
  int warm_up = 2000, batches = 40, per_batch = 2000;
  std::uint64_t seed = 4242;
};

/// \brief The sampling slabs of the channel (the box the collision model is built on).
inline core::Grid couette_cells(const CouetteChannel& ch) { return core::Grid({1, ch.cells, 1}, ch.box); }

/// \brief One batch of a Couette run: the shear stress (physical units, per
/// unit area and time) and the profile over the fit slabs.
struct CouetteBatch {
  double stress_kinetic = 0;      ///< Σ m v_x v_y flux: trapezoid mean over the planes y = kΔy, walls included
  double stress_collisional = 0;  ///< W_xy/(V t) of the collision virial (0 if the model has none)
  double stress_wall = 0;         ///< mean of the two wall planes: what the walls exchanged (the total stress)
  double du_ds = 0;               ///< slope of u_x against s = ∫ dy η(n̄, T̄)/η(n, T)
  double n_mean = 0, kT_mean = 0; ///< mean number density and k_B T over the fit slabs
  [[nodiscard]] double stress() const { return stress_kinetic + stress_collisional; }
  /// \brief The measured viscosity at (n̄, T̄): −P_xy/(du/ds).
  [[nodiscard]] double eta() const { return -stress() / du_ds; }
};

/// \brief The local viscosity's dependence on number density and k_B T (any
/// constant factor: only ratios are used).
using ViscosityShape = std::function<double(double n, double kT)>;

/// \brief Runs the channel and returns one CouetteBatch per batch.
///
/// The stress: in a steady state P_xy = P^kin_xy(y) + P^coll_xy(y) is the same
/// at every y. The kinetic part is counted crossing by crossing by FaceTally
/// through the planes y = kΔy; at a wall plane no pair straddles it, so there
/// the tally is the whole stress. ∫ P^coll dy over the channel is Σ Δp_x r_y
/// per unit area and time (the collision virial W_xy), so the trapezoid mean
/// of the plane tallies plus W_xy/(V t) is P_xy exactly, with the noise of all
/// the planes. The gradient: u_x against s = ∫ dy η(n̄, T̄)/η(n(y), T(y)) over
/// the fit slabs (s from the cumulative sum over all slabs), so that with a
/// uniform stress du/ds = −P_xy/η(n̄, T̄) whatever the viscous heating does to
/// n and T, as long as the true η has the shape `eta_shape`.
inline std::vector<CouetteBatch> run_couette(const CouetteChannel& ch, const DsmcParams& p,
                                             std::unique_ptr<CollisionModel> model,
                                             const ViscosityShape& eta_shape) {
  const double dy = ch.box[1] / ch.cells;
  const double area = ch.box[0] * ch.box[2], volume = area * ch.box[1];
  const core::Grid cells = couette_cells(ch);
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[1] = {FaceBoundary::diffuse(1.0, {-ch.u_wall, 0, 0}), FaceBoundary::diffuse(1.0, {ch.u_wall, 0, 0})};
  const core::Rng rng(ch.seed);
  Dsmc dsmc(cells, bc, p, std::move(model), rng);
  GasInit init;
  init.num_particles = ch.particles;
  init.axis = 1;
  // Start near the linear profile (only shortens the warm-up).
  init.velocity_lo = {-ch.start_fraction * ch.u_wall, 0, 0};
  init.velocity_hi = {ch.start_fraction * ch.u_wall, 0, 0};
  init_gas(dsmc.store(), cells, init, p.mass, rng, 0, ch.particles);

  FaceTally tally(cells, p.mass * p.n_eff);  // physical mass per simulation particle
  for (int k = 0; k <= ch.cells; ++k) tally.select(core::FaceSet::plane(tally.grid(), 1, k));
  HydroSampler sampler(cells, p.mass, p.n_eff);
  const auto step = [&](bool tallied) {
    const auto s = static_cast<std::uint32_t>(dsmc.step_count());
    stream(dsmc.store(), cells, bc, ch.dt, p.mass, rng, s, tallied ? &tally : nullptr);
    // Dsmc::step() with the tallied stream: sort, collide, count the step
    // (the count keys the next step's random numbers).
    dsmc.sort();
    dsmc.collide(ch.dt);
    dsmc.set_step_count(s + 1);
  };
  const auto virial_xy = [&] {
    const CollisionVirial* w = dsmc.model() ? dsmc.model()->virial_totals() : nullptr;
    return w ? w->w[1] : 0.0;  // W_xy, index 3a + b
  };
  for (int s = 0; s < ch.warm_up; ++s) step(false);
  std::vector<CouetteBatch> out;
  for (int b = 0; b < ch.batches; ++b) {
    tally.reset();
    sampler.reset();
    const double w0 = virial_xy();
    for (int s = 0; s < ch.per_batch; ++s) {
      step(true);
      sampler.accumulate(dsmc.store());
    }
    const double t = ch.per_batch * ch.dt;
    CouetteBatch r;
    for (int k = 0; k <= ch.cells; ++k) {
      const double f = tally.sum(core::FaceSet::plane(tally.grid(), 1, k)).momentum[0] / (area * t);
      r.stress_kinetic += (k == 0 || k == ch.cells ? 0.5 : 1.0) * f / ch.cells;
      if (k == 0 || k == ch.cells) r.stress_wall += 0.5 * f;
    }
    r.stress_collisional = (virial_xy() - w0) / (volume * t);
    const core::Field avg = sampler.average();
    std::vector<double> n(static_cast<std::size_t>(ch.cells)), kT(n.size()), u(n.size());
    std::vector<bool> fit(n.size());
    int nf = 0;
    for (int j = 0; j < ch.cells; ++j) {
      const auto i = static_cast<std::size_t>(j);
      const double rho = avg(0, 0, j, 0);
      const double v[3] = {avg(1, 0, j, 0) / rho, avg(2, 0, j, 0) / rho, avg(3, 0, j, 0) / rho};
      n[i] = rho / p.mass;
      u[i] = v[0];
      kT[i] = (2.0 / 3.0) * p.mass * (avg(4, 0, j, 0) / rho - 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
      const double yc = (j + 0.5) * dy;
      fit[i] = yc > ch.skip && yc < ch.box[1] - ch.skip;
      if (fit[i]) {
        r.n_mean += n[i];
        r.kT_mean += kT[i];
        ++nf;
      }
    }
    r.n_mean /= nf;
    r.kT_mean /= nf;
    const double eta_ref = eta_shape(r.n_mean, r.kT_mean);
    std::vector<double> s_fit, u_fit;
    double s = 0;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const double ds = dy * eta_ref / eta_shape(n[i], kT[i]);
      s += 0.5 * ds;
      if (fit[i]) {
        s_fit.push_back(s);
        u_fit.push_back(u[i]);
      }
      s += 0.5 * ds;
    }
    r.du_ds = least_squares_slope(s_fit, u_fit);
    out.push_back(r);
  }
  return out;
}

}  // namespace fluctus::particles::test
