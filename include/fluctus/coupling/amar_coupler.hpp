/// \file amar_coupler.hpp
/// \brief The AMAR state-flux coupler between a particle patch and the
/// continuum (Garcia, Bell, Crutchfield, Alder, JCP 154:134, 1999; Donev,
/// Bell, Garcia, Alder, MMS 8:871, 2010; docs/theory.md "The hybrid step").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/coupling/hybrid_params.hpp"
#include "fluctus/coupling/reservoir.hpp"
#include "fluctus/llns/flux_register.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::coupling {

/// \brief The pieces of one hybrid step that join the continuum and the
/// particles, for a driver (sim::Hybrid) that runs, per continuum step:
///
/// 1. the continuum step, its register on faces() recording Φ_H;
/// 2. begin_step(); for each substep k: fill_reservoir(); the particle stream;
///    record_crossings() (before the particles are sorted or moved to other
///    ranks); sort and collide; remove_outside();
/// 3. finish_step() (collective: Φ_p of every face on every rank); overwrite
///    the patch cells (coupling::overwrite_patch); reflux(): U ← U − Φ_H + Φ_p.
///
/// Φ_p is counted crossing by crossing from each particle's hydro cell before
/// and after the stream (the floor rule of the particle cells, the one the
/// sampling and remove_outside use, so the patch's content changes by exactly
/// the counted crossings), in signed fixed point (2⁻ˢ units, s from the
/// particle mass), summed over ranks exactly: Φ_p does not depend on the order
/// in which particles are met, so the run is bitwise the same on any rank count.
/// A particle's velocity does not change in the stream (the patch and its
/// reservoir stay clear of walls, checked), so it crosses with the velocity it has.
class AmarCoupler {
 public:
  /// \param decomposition the continuum's (hydro) decomposition
  /// \param particle_cells the GLOBAL particle cells (the hydro cells refined by `refinement`)
  /// \param periodic the periodic directions of the domain
  /// \throws Error (kConfig) from Reservoir, or (where "hybrid.patch_lo") when the
  /// patch and its reservoir do not stay a cell away from a non-periodic domain face.
  AmarCoupler(const core::Decomposition& decomposition, const core::Grid& particle_cells,
              const std::array<int, 3>& refinement, const std::array<bool, 3>& periodic, const HybridParams& params,
              const ReservoirParams& reservoir);

  [[nodiscard]] const HybridParams& params() const { return params_; }
  [[nodiscard]] const Reservoir& reservoir() const { return reservoir_; }
  /// \brief The patch boundary faces, for the continuum's flux register (set_faces).
  [[nodiscard]] const core::FaceSet& faces() const { return faces_; }

  /// \brief Zeroes Φ_p (start of a continuum step).
  void begin_step();
  /// \brief Reservoir::fill for substep k of K, keyed by `key` (the particle step key).
  std::size_t fill_reservoir(particles::ParticleStore& store, const core::Field& U0, const core::Field& U1,
                             const core::Field& G0, const core::Field& G1, int substep, std::uint32_t key,
                             const core::Rng& rng) const;
  /// \brief Adds to Φ_p every crossing of a patch boundary face by the stream
  /// that moved the particles of `store` from positions x0 (x0[d][p]; the
  /// velocities were v0[d][p]). Throws Error (kNumerical) for a particle that
  /// moved more than one hydro cell along an axis (Courant number > 1) or whose
  /// velocity changed while it crossed (a wall in reach).
  void record_crossings(const particles::ParticleStore& store, const std::array<const double*, 3>& x0,
                        const std::array<const double*, 3>& v0);
  /// \brief Removes the particles whose hydro cell is outside the patch. Returns how many.
  std::size_t remove_outside(particles::ParticleStore& store) const;
  /// \brief Sums Φ_p over the ranks of `comm` (collective) into particle_fluxes():
  /// per face (the register's numbering) and component (ρ, j, E), per face area, along +axis.
  void finish_step(const core::Comm& comm);
  /// \brief Φ_p of the last finish_step, in the layout of llns::FluxRegister::values().
  [[nodiscard]] const std::vector<double>& particle_fluxes() const { return phi_p_; }
  /// \brief Step 4: U ← U − Φ_H + Φ_p on the continuum cells next to the patch.
  void reflux(const llns::FluxRegister& reg, core::Field& U) const;

  /// \brief Whether hydro cell (i, j, k) (global, inside the grid) is in the patch.
  [[nodiscard]] bool in_patch(int i, int j, int k) const { return params_.patch.contains(i, j, k); }
  /// \brief The hydro cell of a position, by the particle cells' floor rule.
  [[nodiscard]] std::array<int, 3> hydro_cell(double x, double y, double z) const;

 private:
  __extension__ typedef __int128 Fixed;
  [[nodiscard]] std::int64_t face_index(int axis, const std::array<int, 3>& cell) const;

  const core::Decomposition* dec_;
  core::Grid hydro_;
  core::Grid particle_cells_;
  particles::CellIndexer indexer_;
  std::array<int, 3> refinement_;
  std::array<bool, 3> periodic_;
  HybridParams params_;
  Reservoir reservoir_;
  core::FaceSet faces_;
  std::unordered_map<std::uint64_t, std::uint32_t> face_of_;  // (axis, cell) -> face number
  std::vector<double> area_;                                   // per face
  double weight_;                                              // m N_ef: mass of one simulation particle
  double scale_;                                               // 2^s
  std::vector<Fixed> acc_;                                     // Φ_p in 2^-s units, 5 per face
  std::vector<double> phi_p_;
};

}  // namespace fluctus::coupling
