/// \file isotropic_dsmc.hpp
/// \brief Isotropic DSMC: grid-free stochastic collisions of pairs closer than D (registry name "idsmc").
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "fluctus/core/grid.hpp"
#include "fluctus/particles/cell_list.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/particles/stress_sampler.hpp"

namespace fluctus::particles {

/// \brief Checks the parameters both grid-free models need: mass > 0, χ >= 0
/// and a collision diameter D > 0. \throws Error (kConfig) naming `section`.
void check_grid_free_params(const DsmcParams& params, const std::string& section);

/// \brief The CellList of a grid-free model, made on its first sweep from the
/// CollisionContext (the box or the rank's block of ctx.domain, the periodic
/// directions ctx.periodic) and made again if they change.
class PairListCache {
 public:
  /// \param cutoff the collision diameter D (length units)
  explicit PairListCache(double cutoff) : cutoff_(cutoff) {}
  /// \brief The list for `ctx`. \throws Error (kConfig) naming `model` for a
  /// block of a larger domain without ctx.domain, or as CellList's constructors.
  CellList& get(const CollisionContext& ctx, const std::string& model);
  /// \brief The current list, nullptr before the first get().
  [[nodiscard]] const CellList* list() const { return list_.get(); }

 private:
  double cutoff_;
  std::unique_ptr<CellList> list_;
  const ParticleDomain* domain_ = nullptr;
  std::array<bool, 3> periodic_{};
  std::array<int, 3> cells_{};
  std::array<double, 3> origin_{}, length_{};
  core::Box region_{};  // the domain's region the list was made for
};

/// \brief What the two grid-free models share: the parameters, the rate
/// constant Γ, the pair search, the collisional virial, and the sweep that
/// visits every candidate pair (closer than D) in the CellList order.
class GridFreeModel : public CollisionModel {
 public:
  [[nodiscard]] std::size_t bytes_per_cell() const override { return 0; }
  [[nodiscard]] const CollisionVirial* last_virial() const override { return &last_; }
  [[nodiscard]] const CollisionVirial* virial_totals() const override { return &total_; }
  /// \brief Pairs collide at χ times the hard-sphere rate of their diameter D
  /// (both models: n π D² χ ⟨v_r⟩ per particle), so σ² = χ D² (D² for χ = 0).
  [[nodiscard]] double suggested_dt(double number_density, double k_B_T, double dt_over_tau) const override;
  /// \brief True: pairs collide by their real distance.
  [[nodiscard]] bool one_molecule_per_particle() const override { return true; }
  /// \brief Builds the CellList of the domain once (periodic lengths ≥ 2 D,
  /// rank blocks that are unions of the pair search cells; a region made of
  /// whole rank blocks, ParticleDomain::region_of_whole_blocks).
  void check_geometry(const ParticleDomain& domain, const std::array<bool, 3>& periodic) const override;
  bool record_cell_virial(CellVirial* cells) override {
    cell_virial_ = cells;
    return true;
  }
  /// \brief The pair search, nullptr before the first sweep.
  [[nodiscard]] const CellList* cell_list() const { return pairs_.list(); }

 protected:
  /// \brief Velocities and ids of the sweep (the list's slot copies: own
  /// particles, then ghosts), and the per-step constants.
  struct Pairs {
    double* __restrict vx;
    double* __restrict vy;
    double* __restrict vz;
    const std::uint64_t* id;
    double coeff;  ///< Γ Δt
  };
  /// \throws Error (kConfig) naming `section` (check_grid_free_params)
  GridFreeModel(const DsmcParams& params, double gamma, const std::string& section);
  /// \brief Bins the particles, calls collide_pair(pairs, i, j, rx, ry, rz, r2, dv)
  /// for every candidate in the CellList order (it returns true if the pair
  /// collided, with dv the velocity change of i, j getting −dv), adds
  /// m dv ⊗ r_ij to the virial, and writes the velocities back. Collective on a domain.
  template <class F>
  CollisionStats sweep(ParticleStore& store, const CollisionContext& ctx, F&& collide_pair);

  DsmcParams params_;
  double gamma_;

 private:
  PairListCache pairs_;
  CollisionVirial last_, total_;
  CellVirial* cell_virial_ = nullptr;
};

template <class F>
CollisionStats GridFreeModel::sweep(ParticleStore& store, const CollisionContext& ctx, F&& collide_pair) {
  // A rank without particle cells has no pairs and no ghost links (its
  // neighbours' links stay inside the region: check_geometry).
  if (ctx.domain != nullptr && ctx.domain->empty()) {
    last_ = CollisionVirial{{}, ctx.dt, 1};  // (its time as on every rank: sum_over_ranks)
    total_.add(last_);
    return {};
  }
  CellList& list = pairs_.get(ctx, name());
  list.build(store);
  const Pairs p{list.v(0), list.v(1), list.v(2), list.id(), gamma_ * ctx.dt};
  const double m = params_.mass;
  CollisionStats stats;
  CollisionVirial w;
  list.sweep([&](std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r2) {
    ++stats.candidates;
    double dv[3];
    if (!collide_pair(p, i, j, rx, ry, rz, r2, dv)) return;
    const double r[3] = {rx, ry, rz};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) w.w[static_cast<std::size_t>(3 * a + b)] += (m * dv[a]) * r[b];
    if (cell_virial_ != nullptr) {
      // i's energy gain from its new velocity v' = v + dv: m (v'·dv − |dv|²/2).
      const double dp[3] = {m * dv[0], m * dv[1], m * dv[2]};
      const double dE = m * (p.vx[i] * dv[0] + p.vy[i] * dv[1] + p.vz[i] * dv[2] -
                             0.5 * (dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]));
      const double xi[3] = {list.x(0)[i], list.x(1)[i], list.x(2)[i]};
      const double xj[3] = {list.x(0)[j], list.x(1)[j], list.x(2)[j]};
      cell_virial_->add_pair(xi, xj, dp, dE, r);
    }
    ++stats.collisions;
  });
  list.store_velocities(store);
  w.time = ctx.dt;
  w.sweeps = 1;
  last_ = w;
  total_.add(w);
  return stats;
}

/// \brief The Isotropic DSMC of the hybrid paper (Donev, Alder, Garcia,
/// J. Stat. Mech. P11008, 2009; docs/theory.md §P3.2; docs/theory.md): the
/// collision candidates are the pairs closer than the collision diameter
/// D = DsmcParams::diameter, found with a CellList, so nothing depends on the
/// simulation grid; the gas is Galilean invariant, isotropic and ideal.
///
/// A candidate pair with relative speed v_r collides with probability
/// P = 1 − exp(−Γ v_r Δt), Γ = 3χ/(4D) (χ = DsmcParams::chi): the per-pair
/// rate Γ v_r integrated over the sphere of radius D gives the hard-sphere
/// dilute collision frequency χ n π D² ⟨v_r⟩. A collision gives the pair an
/// isotropic new relative velocity of the same magnitude (scatter_isotropic):
/// momentum and energy are conserved to round-off. The equilibrium is the
/// uniform ideal gas with a Maxwellian (isotropic scattering at a rate that
/// depends on |v_r| only leaves f = Maxwellian × uniform stationary), so the
/// collisional virial averages to zero.
///
/// Random numbers: pair (a, b), a the smaller id, uses the Philox stream
/// (seed, RngPurpose::kCollision, id pair_stream_id(a, b), step, stage
/// kPairStage), block 0 for
/// the acceptance uniform (words 0-1) and block 1 for cos θ (words 0-1) and φ
/// (words 2-3). With the id-ordered CellList sweep the result depends on the
/// particles only, not on their storage order.
///
/// On any number of ranks (CollisionContext::domain): the pairs are those of
/// the CellList sweep, with a ghost layer from the neighbour ranks, so the
/// particle states are bitwise those of one rank; last_virial() and the
/// CollisionStats are this rank's share (sum_over_ranks for the domain's).
class IsotropicDsmc final : public GridFreeModel {
 public:
  /// \param cells the particle cells (this rank's block on a ParticleDomain);
  /// the pair search is set up from the first CollisionContext
  /// \throws Error (kConfig) for non-positive mass, D or χ < 0 (a periodic
  /// length < 2 D or blocks that do not align with the search cells: at the first sweep)
  IsotropicDsmc(const DsmcParams& params, const core::Grid& cells);

  [[nodiscard]] std::string name() const override { return "idsmc"; }
  /// \brief One sweep: bins the particles (the store need not be sorted), then
  /// collides the candidate pairs in the CellList order. Collective on a domain.
  CollisionStats collide(ParticleStore& store, const CollisionContext& ctx) override;

  /// \brief Γ = 3χ/(4D): the collision rate of a pair closer than D per unit relative speed (1/length).
  [[nodiscard]] double rate_per_speed() const { return gamma_; }
};

/// \brief The Rng stage of the pair streams of idsmc and shsd: RngPurpose::kCollision
/// with stage 0 is the cell streams of "dsmc", so the two families never share a draw.
inline constexpr std::uint32_t kPairStage = 1;

/// \brief The 64-bit stream id of the pair of particles with ids a < b: a
/// bijective mix of b xored with a, mixed again (splitmix64 finaliser), so
/// distinct pairs share a stream only by a 2^-64 accident.
[[nodiscard]] std::uint64_t pair_stream_id(std::uint64_t a, std::uint64_t b);


}  // namespace fluctus::particles
