/// \file stress_sampler.hpp
/// \brief The particle fluid's stress tensor, heat flux and pressure per hydro
/// cell: kinetic parts from the flight between collisions, collisional
/// (virial) parts from the pair collisions (docs/theory.md, "Stress, heat flux
/// and pressure of the particle fluid").
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief The collisional transfer of one sweep per hydro cell of this rank:
/// W_ab = Σ Δp_i,a r_ij,b (momentum × length) and U_b = Σ ΔE_i r_ij,b
/// (energy × length), Δp_i, ΔE_i what particle i gained (its partner j lost
/// them), r_ij = x_i − x_j (minimum image). Each collision counts half in the
/// cell of each particle (so the cells add up to the pair totals of
/// CollisionVirial); a half whose particle is in another rank's cell is not
/// kept (see StressSampler).
class CellVirial {
 public:
  static constexpr int kValues = 12;  ///< W_ab (index 3a + b), then U_b (9 + b)

  /// \param hydro the global hydro grid; \param box this rank's hydro block
  CellVirial(const core::Grid& hydro, const core::Box& box);

  void clear();
  /// \brief One collision, both particles in simulation units (mass m, not m N_ef).
  void add_pair(const double* xi, const double* xj, const double* dp, double dE, const double* r) {
    add_half(xi, dp, dE, r);
    add_half(xj, dp, dE, r);  // j lost −Δp with r_ji = −r_ij: the same product
  }
  /// \brief The values of local cell (i, j, k) of the block (x fastest).
  [[nodiscard]] const double* cell(int i, int j, int k) const {
    return &w_[static_cast<std::size_t>(kValues) *
               static_cast<std::size_t>((k * box_.n[1] + j) * box_.n[0] + i)];
  }

 private:
  void add_half(const double* x, const double* dp, double dE, const double* r) {
    int l[3];
    for (int d = 0; d < 3; ++d) {
      const double s = (x[d] - lo_[d]) * inv_dx_[d];
      int g = s > 0.0 ? static_cast<int>(s) : 0;
      if (g >= n_[d]) g = n_[d] - 1;
      l[d] = g - box_.lo[static_cast<std::size_t>(d)];
      if (l[d] < 0 || l[d] >= box_.n[static_cast<std::size_t>(d)]) return;
    }
    double* w = &w_[static_cast<std::size_t>(kValues) *
                    static_cast<std::size_t>((l[2] * box_.n[1] + l[1]) * box_.n[0] + l[0])];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) w[3 * a + b] += 0.5 * dp[a] * r[b];
    for (int b = 0; b < 3; ++b) w[9 + b] += 0.5 * dE * r[b];
  }

  core::Box box_;
  double lo_[3], inv_dx_[3];
  int n_[3];
  std::vector<double> w_;
};

/// \brief Component names of the stress fields: the pressure tensor P_ab
/// (Pxx, Pxy, Pxz, Pyy, Pyz, Pzz), the heat flux q (qx, qy, qz) and the
/// pressure p = tr P / 3 (pressure and energy-flux units).
[[nodiscard]] const std::vector<std::string>& stress_component_names();

/// \brief Samples the stress, heat flux and pressure of the particle fluid on
/// this rank's hydro cells, instantaneous and averaged.
///
/// Kinetic part: the velocity moments M_ab = Σ m v_a v_b, Q_a = Σ (m/2) v² v_a
/// (with ρ, j, E) of each hydro cell, per volume and times N_ef, averaged over
/// the flight — half the moments before the collisions of a step (after the
/// stream) and half after them — then P_ab = M_ab − j_a j_b/ρ and q_a = Q_a −
/// E u_a − u_b M_ab + ρ u² u_a with u = j/ρ (the peculiar velocities' moments).
/// Averaged fields take P and q of the averaged moments (the instantaneous
/// ones, from one step's moments about the cell's own mean velocity, are
/// biased low by the sample-mean factors (N−1)/N (P) and (N−1)(N−2)/N² (q)
/// for N particles in the cell; the averages are not). The post-collision
/// moments alone (snapshot) are kept too: their stress is low by 2r/(1+r),
/// r = e^{−pΔt/η} (docs/theory.md), a broken variant for the tests.
///
/// Collisional part (models that record a CellVirial: idsmc, shsd): P^c_ab =
/// N_ef (W_ab + W_ba)/(2 V Δt), q^c_b = N_ef U_b/(V Δt) of the step's sweep. On
/// more than one rank a pair that straddles two ranks' cells keeps only the
/// half of the rank that collided it, so the collisional part of the cells
/// along rank boundaries depends on the decomposition.
class StressSampler {
 public:
  /// \param particle_cells this rank's particle cells, refining its hydro block by `refinement`
  StressSampler(const core::Decomposition& decomposition, const core::Grid& particle_cells,
                const std::array<int, 3>& refinement, double mass, double n_eff);

  /// \brief The moments before the collisions (store sorted on the particle cells).
  void pre_collision(const ParticleStore& store);
  /// \brief The moments after the collisions of a step of length dt; with
  /// `collisional`, the virial() the sweep recorded (then cleared).
  void post_collision(const ParticleStore& store, double dt, bool collisional);
  /// \brief Where the collision model records the sweep's transfer.
  [[nodiscard]] CellVirial& virial() { return virial_; }

  /// \brief Adds the current step's flight moments, snapshot moments and
  /// collisional parts to the running sums.
  void accumulate();
  [[nodiscard]] std::int64_t samples() const { return samples_; }
  /// \brief P_ab, q_a, p of the last step (stress_component_names()).
  [[nodiscard]] const core::Field& instantaneous() const { return now_; }
  /// \brief P_ab, q_a, p of the averages; `snapshot`: from the post-collision
  /// moments instead of the flight (the broken variant).
  [[nodiscard]] core::Field averages(bool snapshot = false) const;
  /// \brief The same for the samples taken since `sums_then` and `samples_then`
  /// were copied from sums() and samples() (batch means, for error bars).
  [[nodiscard]] core::Field averages_since(const core::Field& sums_then, std::int64_t samples_then,
                                           bool snapshot = false) const;

  /// \brief The running sums (flight moments, snapshot moments, collisional
  /// parts; named components) and the sample count, for checkpoints.
  [[nodiscard]] core::Field& sums() { return sum_; }
  [[nodiscard]] const core::Field& sums() const { return sum_; }
  void set_samples(std::int64_t n) { samples_ = n; }

 private:
  void moments(const ParticleStore& store, core::Field& out) const;

  const core::Decomposition* dec_;
  core::Grid cells_;
  std::array<int, 3> f_;
  double mass_, n_eff_;
  CellVirial virial_;
  core::Field pre_, post_;  ///< moments (14 components)
  core::Field coll_;        ///< P^c_ab (6), q^c (3) of the last step
  core::Field now_;         ///< instantaneous P, q, p
  core::Field sum_;         ///< Σ flight moments (14), Σ post moments (14), Σ collisional (9)
  std::int64_t samples_ = 0;
};

}  // namespace fluctus::particles
