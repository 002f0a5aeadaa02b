/// \file face_tally.hpp
/// \brief Mass, momentum and energy carried across chosen faces, counted crossing by crossing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fluctus/core/face_set.hpp"
#include "fluctus/core/grid.hpp"

namespace fluctus::particles {

/// \brief What particles carried across one face, signed along the face's
/// axis: a crossing in +axis adds (w, w v, w v²/2), one in −axis subtracts it
/// (w = FaceTally::particle_mass()). So the value is the time-integrated flux
/// in the +axis direction — the coupler's Φ_p (docs/theory.md §P4).
struct FaceFlux {
  double mass = 0.0;                        ///< Σ ± w (mass units)
  std::array<double, 3> momentum{0, 0, 0};  ///< Σ ± w v (momentum units)
  double energy = 0.0;                      ///< Σ ± w v²/2 (energy units)

  FaceFlux& operator+=(const FaceFlux& o) {
    mass += o.mass;
    for (std::size_t d = 0; d < 3; ++d) momentum[d] += o.momentum[d];
    energy += o.energy;
    return *this;
  }
};

/// \brief Tallies the crossings of a chosen set of faces of a tally grid (e.g.
/// the hydro cells over a refined particle grid, or the particle cells
/// themselves). The tally grid must cover the particle box exactly.
///
/// Faces are core::Face of the tally grid (planes 0..cells(d) of axis d, the
/// transverse cells picking the face), selected as core::FaceSet. Planes 0 and
/// cells(d) are the domain faces: there the streaming counts every event — a
/// particle leaving through an open face, a wall hit as an outward then an
/// inward crossing (so a wall face tallies the momentum and energy the wall
/// exchanged), a periodic wrap as one crossing of plane 0 (in a periodic
/// direction plane cells(d) is plane 0 and never counts) — and a FaceSource
/// counts every particle it injects. Interior planes count each flight that
/// crosses them, with a particle on a plane belonging to the cell above it (the
/// CellIndexer rule), so the tally through a closed set of faces equals, to
/// round-off, the change of what lies inside (inflow()).
class FaceTally {
 public:
  /// \param faces the tally grid (same origin and lengths as the particle cells)
  /// \param particle_mass w, what one simulation particle carries (mass units):
  ///        m for simulation totals, m N_ef for physical ones
  FaceTally(const core::Grid& faces, double particle_mass);

  [[nodiscard]] const core::Grid& grid() const { return grid_; }
  [[nodiscard]] double particle_mass() const { return w_; }

  /// \brief Tallies every face of `faces` (faces of the tally grid); throws
  /// Error if one does not exist. Selecting a face twice is harmless.
  void select(const core::FaceSet& faces);
  [[nodiscard]] bool selected(const core::Face& face) const;
  [[nodiscard]] std::size_t num_selected() const { return flux_.size(); }

  /// \brief The tally of one selected face (throws Error if it is not selected).
  [[nodiscard]] const FaceFlux& flux(const core::Face& face) const;
  /// \brief Σ over `faces` (each selected, else Error) of the tallies along +axis.
  [[nodiscard]] FaceFlux sum(const core::FaceSet& faces) const;
  /// \brief What entered the box `faces` bound: Σ −outward × tally over the
  /// oriented faces of a core::FaceSet::box_boundary (Error for an unoriented or
  /// unselected face).
  [[nodiscard]] FaceFlux inflow(const core::FaceSet& faces) const;
  /// \brief Zeroes every tally (the selection stays).
  void reset();

  /// \brief Cell index of coordinate x along `axis` on the tally grid, floor((x −
  /// origin)/dx) clamped to [0, cells − 1] (the same arithmetic as CellIndexer).
  [[nodiscard]] int cell_index(int axis, double x) const {
    const auto u = static_cast<std::size_t>(axis);
    const double s = (x - lo_[u]) * inv_dx_[u];
    if (!(s > 0.0)) return 0;
    const auto i = static_cast<std::int64_t>(s);
    return i < n_[u] ? static_cast<int>(i) : n_[u] - 1;
  }

  /// \brief Counts the interior planes crossed by a straight flight from x0 to
  /// x1 with velocity v (both ends in the closed box). Hot path of streaming.
  void record_flight(const double* x0, const double* x1, const double* v) {
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      if (n_[u] < 2 || !any_[u]) continue;
      const int i0 = cell_index(d, x0[d]), i1 = cell_index(d, x1[d]);
      if (i0 != i1) record_planes(d, i0, i1, x0, v);
    }
  }
  /// \brief Counts one crossing of plane `plane` of `axis` at point x (the
  /// other two coordinates pick the face) with velocity v, sign +1 along +axis,
  /// −1 along −axis. Used at domain faces by streaming and by FaceSource.
  void record_crossing(int axis, int plane, const double* x, const double* v, double sign);

 private:
  void record_planes(int d, int i0, int i1, const double* x0, const double* v);
  [[nodiscard]] std::int32_t slot(int axis, int plane, int ia, int ib) const;
  [[nodiscard]] bool exists(const core::Face& face) const;
  [[nodiscard]] std::int32_t slot(const core::Face& face) const;
  void add(std::int32_t s, const double* v, double sign);

  core::Grid grid_;
  double w_;
  std::array<double, 3> lo_{}, dx_{}, inv_dx_{};
  std::array<int, 3> n_{};
  std::array<bool, 3> any_{false, false, false};  // a face of this axis is selected
  // slots_[d][plane * n_a n_b + ia + n_a ib] (ia, ib the transverse cells in
  // increasing axis order): index into flux_, or -1.
  std::array<std::vector<std::int32_t>, 3> slots_;
  std::vector<FaceFlux> flux_;
};

}  // namespace fluctus::particles
