/// \file ntc_hard_sphere.hpp
/// \brief Bird's no-time-counter DSMC collisions of hard spheres (registry name "dsmc").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/particles/collision_model.hpp"

namespace fluctus::particles {

/// \brief No-time-counter hard-sphere collisions within cells (Bird 1994;
/// Alexander & Garcia, Computers in Physics 11:588, 1997; docs/theory.md §P3.1).
///
/// In cell c (volume V_c, N_c particles) the sweep tests
/// M_c = N_c (N_c − 1) N_ef π d² v_r,max Δt / (2 V_c) + r_c candidate pairs,
/// floor(M_c) of them, carrying the remainder r_c to the next step as Bird does
/// (M_c is multiplied by DsmcParams::collision_rate_scale, 1 except in the
/// broken variants of the transport tests).
/// A pair is accepted with probability v_r / v_r,max and then scattered
/// isotropically (scatter_isotropic). v_r,max is kept per cell and raised to
/// any candidate's v_r that exceeds it (before the acceptance test).
///
/// Cut cells (CollisionContext::cuts, docs/theory.md "Cut cells"): M_c uses
/// the free volume; a cell split by a plane takes each side as a cell of its
/// own (no pair across it).
///
/// Pairs are drawn by rank among the cell's ids (ParticleStore::cell_id_order), and every
/// random number is keyed by (seed, RngPurpose::kCollision, global cell id,
/// step): candidate k uses Philox blocks 2k (two 32-bit words pick i and j, two
/// form the acceptance uniform) and 2k+1 (cos θ and φ), the same bits as
/// Rng::uniform indices 4k..4k+3. So a cell's collisions depend only on its
/// particles, not on their storage order or the rank that owns the cell.
class NtcHardSphere final : public CollisionModel {
 public:
  NtcHardSphere(const DsmcParams& params, const core::Grid& cells);

  [[nodiscard]] std::string name() const override { return "dsmc"; }
  [[nodiscard]] bool takes_cut_cells() const override { return true; }
  CollisionStats collide(ParticleStore& store, const CollisionContext& ctx) override;
  [[nodiscard]] std::size_t bytes_per_cell() const override { return 2 * sizeof(double); }
  [[nodiscard]] std::size_t scratch_bytes() const override;

  /// \brief v_r,max of every cell (length/time units).
  [[nodiscard]] const std::vector<double>& vr_max() const { return vr_max_; }
  /// \brief The fractional candidate count carried to the next step, per cell.
  [[nodiscard]] const std::vector<double>& remainder() const { return remainder_; }
  /// \brief Restores per-cell state; sizes must match the cells.
  void set_state(std::vector<double> vr_max, std::vector<double> remainder);
  /// \brief Hard spheres of diameter d: hard_sphere_time_step with σ² = d².
  [[nodiscard]] double suggested_dt(double number_density, double k_B_T, double dt_over_tau) const override;
  /// \brief Datasets cell_id, vr_max and remainder under `group` (gathered in rank order).
  void save(io::H5File& file, const std::string& group, const ParticleDomain& domain) const override;
  void restore(const io::H5File& file, const std::string& group, const ParticleDomain& domain) override;
  /// \brief v_r,max and remainders follow their cells; a new cell starts at
  /// DsmcParams::vr_max_init with no remainder.
  void remap_cells(const core::Grid& cells, const std::vector<std::int64_t>& from) override;
  /// \brief Whether the sweep tests eight cells' candidates at once on a CPU
  /// with AVX-512 (the default) or one candidate at a time. Both give bitwise
  /// the same states; for tests and benchmarks.
  void set_vectorised(bool on) { vectorised_ = on; }

 private:
  // One cell split by a plane (CutCells::Split): each side collides on its own.
  void collide_split(ParticleStore& store, const CutCells::Split& split, const CollisionContext& ctx, double coeff,
                     CollisionStats& stats);

  DsmcParams params_;
  std::vector<double> vr_max_;
  std::vector<double> split_remainder_;
  std::vector<double> remainder_;
  // Scratch of the sweep, kept between steps: a cell's slots in id order, the
  // candidate counts of a chunk of cells, and its candidates' Philox counters and words.
  std::vector<std::uint32_t> order_, ncand_, block_index_;
  std::vector<std::uint64_t> block_id_, w01_, w23_;
  // The vectorised sweep's rounds: their lengths and starts, and per
  // candidate its cell and four words (slots, acceptance, cos θ, φ).
  std::vector<std::uint32_t> round_len_, round_start_, round_cell_;
  std::vector<std::uint64_t> round_words_;
  bool vectorised_ = true;
};

}  // namespace fluctus::particles
