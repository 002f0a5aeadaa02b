/// \file face_set.hpp
/// \brief Faces of the global grid, named one way for the flux register, the
/// particle face tally and the particle face sources.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "fluctus/core/grid.hpp"

namespace fluctus::core {

/// \brief One face of the grid: the low face along `axis` of global cell
/// `cell`, i.e. plane `cell[axis]` of `axis`. Planes run 0..cells(axis): plane
/// 0 and plane cells(axis) are the domain faces (in a periodic direction the
/// top one is plane 0, see FaceSet::box_boundary).
struct Face {
  int axis = 0;
  std::array<int, 3> cell{0, 0, 0};

  [[nodiscard]] int plane() const { return cell[static_cast<std::size_t>(axis)]; }
  friend bool operator==(const Face&, const Face&) = default;
};

/// \brief A rectangle of faces on one plane: the low `axis`-faces of the cells
/// of `cells` (cells.n[axis] == 1, cells.lo[axis] the plane). `outward` orients
/// the faces against the box they bound: +1, the box lies below the plane (its
/// high faces; outward is +axis); −1, above (its low faces); 0, no box (a plane
/// or single faces).
struct FaceRect {
  int axis = 0;
  Box cells;
  int outward = 0;

  [[nodiscard]] int plane() const { return cells.lo[static_cast<std::size_t>(axis)]; }
  [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(cells.count()); }
  friend bool operator==(const FaceRect&, const FaceRect&) = default;
};

/// \brief A set of faces of one grid, as rectangles (FaceRect). Faces are
/// numbered rectangle by rectangle, within one by the transverse cells with x
/// fastest (so a plane's faces run ia fastest, then ib: axis 0 (y, z), 1 (x, z),
/// 2 (x, y)). Built from a box of cells ("the boundary faces of this box"), a
/// whole plane, a rectangle of a plane or single faces; the constructors check
/// the faces exist on the grid (Error otherwise). Not deduplicated: a face added
/// twice is in the set twice.
class FaceSet {
 public:
  FaceSet() = default;

  /// \brief The boundary faces of `box`: its low and high planes along every
  /// active direction of `grid` (an inactive direction has no faces), oriented
  /// outward (FaceRect::outward). In a periodic direction the top plane
  /// cells(d) is named plane 0, and a box spanning the whole periodic direction
  /// has no faces along it (it is closed there).
  [[nodiscard]] static FaceSet box_boundary(const Grid& grid, const Box& box,
                                            const std::array<bool, 3>& periodic = {false, false, false});
  /// \brief Every face of plane `plane` (0..cells(axis)) of `axis`, unoriented.
  [[nodiscard]] static FaceSet plane(const Grid& grid, int axis, int plane);
  /// \brief The faces of plane `plane` of `axis` over the transverse cells of
  /// `cells` (cells' own lo/n along `axis` are ignored), with orientation `outward`.
  [[nodiscard]] static FaceSet rect(const Grid& grid, int axis, int plane, const Box& cells, int outward = 0);
  /// \brief One face, unoriented.
  [[nodiscard]] static FaceSet single(const Grid& grid, const Face& face);

  /// \brief Appends the faces of `other` (of the same grid).
  FaceSet& add(const FaceSet& other);

  [[nodiscard]] const std::vector<FaceRect>& rects() const { return rects_; }
  /// \brief Number of faces.
  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] bool empty() const { return size_ == 0; }
  /// \brief Every face with its number and orientation: f(n, face, outward), in order.
  template <class F>
  void for_each(F&& f) const {
    std::size_t n = 0;
    for (const FaceRect& r : rects_) {
      Face face{r.axis, {}};
      for (int k = r.cells.lo[2]; k < r.cells.lo[2] + r.cells.n[2]; ++k)
        for (int j = r.cells.lo[1]; j < r.cells.lo[1] + r.cells.n[1]; ++j)
          for (int i = r.cells.lo[0]; i < r.cells.lo[0] + r.cells.n[0]; ++i) {
            face.cell = {i, j, k};
            f(n++, static_cast<const Face&>(face), r.outward);
          }
    }
  }
  /// \brief The faces in order (for_each's).
  [[nodiscard]] std::vector<Face> faces() const;

  /// \brief Coordinate of plane `plane` of `axis`: origin + plane Δx, and
  /// exactly origin + length for the top plane (length units).
  [[nodiscard]] static double plane_position(const Grid& grid, int axis, int plane);

  friend bool operator==(const FaceSet&, const FaceSet&) = default;

 private:
  void push(const FaceRect& r);
  std::vector<FaceRect> rects_;
  std::size_t size_ = 0;
};

}  // namespace fluctus::core
