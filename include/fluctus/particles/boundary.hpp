/// \file boundary.hpp
/// \brief Ballistic streaming and the domain-face boundaries of the particle fluid (docs/theory.md §P3.3).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief What happens to a particle that crosses a domain face.
enum class BoundaryKind : std::uint8_t {
  kPeriodic,  ///< re-enters through the opposite face (both faces of a direction must be periodic)
  kSpecular,  ///< mirror reflection: the normal velocity changes sign
  kDiffuse,   ///< thermal wall: re-emitted from the flux-weighted Maxwellian of the wall
  kOpen,      ///< open face: a leaving particle is removed (entering ones come from a FaceSource)
};

/// \brief One domain face. For a diffuse wall, `k_B_T` is the wall temperature
/// (energy units) and `velocity` its velocity (the component along the face
/// normal is ignored: walls do not move along their normal).
struct FaceBoundary {
  BoundaryKind kind = BoundaryKind::kPeriodic;
  double k_B_T = 1.0;                       ///< k_B T_w (energy units)
  std::array<double, 3> velocity{0, 0, 0};  ///< u_w (length/time units)

  [[nodiscard]] static FaceBoundary periodic() { return {}; }
  [[nodiscard]] static FaceBoundary specular() { return {BoundaryKind::kSpecular, 1.0, {0, 0, 0}}; }
  [[nodiscard]] static FaceBoundary diffuse(double k_B_T, std::array<double, 3> u = {0, 0, 0}) {
    return {BoundaryKind::kDiffuse, k_B_T, u};
  }
  [[nodiscard]] static FaceBoundary open() { return {BoundaryKind::kOpen, 1.0, {0, 0, 0}}; }
};

/// \brief The six faces, face[d][side] with side 0 the low face along d.
struct DomainBoundaries {
  std::array<std::array<FaceBoundary, 2>, 3> face{};

  /// \brief All six faces of one kind (periodic or specular).
  [[nodiscard]] static DomainBoundaries all(FaceBoundary f) {
    DomainBoundaries b;
    for (auto& d : b.face) d = {f, f};
    return b;
  }
  /// \brief Throws Error (kConfig) if a direction is periodic on one face only
  /// or a diffuse wall has k_B_T <= 0.
  void validate() const;
};

/// \brief What one streaming pass did (counts on this rank).
struct StreamStats {
  std::uint64_t wall_hits = 0;  ///< specular and diffuse reflections
  std::uint64_t wraps = 0;      ///< periodic crossings
  std::uint64_t removed = 0;    ///< particles that left through open faces (removed from the store)
};

/// \brief A particle on face (dim, side) of the box [lo, hi] along dim meets
/// that face (the event of stream()'s trace, also used by the structures'
/// event loop): periodic, it reappears on the opposite face; specular, v[dim]
/// changes sign; diffuse, it is re-emitted from the wall's flux-weighted
/// Maxwellian with random numbers (RngPurpose::kBoundary, pid, step) of hit
/// number `hits` (incremented); open, it leaves (returns true). x[dim] is set
/// on the face (the opposite one for a wrap); `tally` (nullptr: none) counts
/// the crossings as stream() does; `stats` counts the hit or wrap.
bool face_event(const FaceBoundary& f, int dim, int side, double lo, double hi, double* x, double* v,
                std::uint64_t pid, std::uint32_t step, std::uint32_t& hits, double mass, const core::Rng& rng,
                StreamStats& stats, FaceTally* tally);

/// \brief Puts a particle that ended a flight on the box [lo, hi] into [lo, hi)
/// as stream() does: on a periodic top face it wraps to lo (tallied on the
/// seam), on any other top face it moves just inside.
void settle_in_box(const DomainBoundaries& bc, const double* lo, const double* hi, double* x, const double* v,
                   FaceTally* tally);

/// \brief Moves every particle ballistically by v dt and applies the face
/// boundaries of the box of `cells` (wall hits happen at the exact crossing
/// time, so a re-emitted particle flies the rest of the step with its new
/// velocity). Diffuse re-emission (Bird 1994 §4.6; Garcia, Numerical Methods
/// for Physics, ch. 10): normal speed σ sqrt(-2 ln U) (the Rayleigh
/// distribution of the flux-weighted Maxwellian), tangential components
/// u_w + σ N(0,1), σ = sqrt(k_B T_w / m). Its random numbers are keyed by
/// (seed, RngPurpose::kBoundary, particle id, step): hit h of the step uses
/// uniform index h (stage 0) and normals 2h, 2h+1 (stage 1). A particle that
/// reaches an open face is removed (StreamStats::removed), the last particle
/// moving into its slot. A particle that leaves the box is re-traced from the
/// back-step x − v dt of its streamed position.
/// \param mass particle mass m (mass units)
StreamStats stream(ParticleStore& store, const core::Grid& cells, const DomainBoundaries& bc,
                   double dt, double mass, const core::Rng& rng, std::uint32_t step);

/// \brief The block of the streaming grid's cells that this rank owns, for a
/// stream on one rank of several (Dsmc on a ParticleDomain): the recorded
/// cells are then the block's own (x fastest within it), and the slots of the
/// particles that streamed out of it are listed, ascending, for
/// Migrator::migrate (which then need not look at the others).
struct OwnedCells {
  core::Box block;                                ///< in the grid's cell indices (may be empty: all leave)
  std::vector<std::uint32_t>* leavers = nullptr;  ///< cleared, then filled
};

/// \brief As stream(), and counts every crossing of the faces `tally` selects
/// (FaceTally; nullptr: none), a removed particle's outward crossing
/// included; the particles move exactly as without a tally. The moved
/// particles' cells stay recorded for the sort. The tally grid must cover the
/// box of `cells` (Error otherwise). With `owned`, the cells are recorded
/// in its block and the particles outside it listed (OwnedCells).
StreamStats stream(ParticleStore& store, const core::Grid& cells, const DomainBoundaries& bc,
                   double dt, double mass, const core::Rng& rng, std::uint32_t step,
                   FaceTally* tally, const OwnedCells* owned = nullptr);

/// \brief Streams particles first .. size() − 1, particle first + k for its own
/// time `times[k]` (time units), with the boundaries, wall random numbers and
/// tally of stream(): for particles just placed on a domain face by a
/// FaceSource, which fly the rest of the step. Removes those that leave
/// through an open face (so the range may shrink and be reordered). The store's
/// sort and recorded cells are invalidated.
StreamStats stream_partial(ParticleStore& store, std::size_t first, const double* times,
                           const core::Grid& cells, const DomainBoundaries& bc, double mass,
                           const core::Rng& rng, std::uint32_t step, FaceTally* tally);

}  // namespace fluctus::particles
