/// \file face_set.cpp
/// \brief FaceSet: the constructors' checks and the box boundary.
#include "fluctus/core/face_set.hpp"

#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

namespace {

std::string box_text(const Box& b) {
  std::string s = "[";
  for (std::size_t d = 0; d < 3; ++d)
    s += (d ? ", " : "") + std::to_string(b.lo[d]) + ".." + std::to_string(b.lo[d] + b.n[d]);
  return s + ")";
}

void check_axis(int axis, const char* who) {
  if (axis < 0 || axis > 2)
    throw Error(std::string("FaceSet::") + who + ": axis " + std::to_string(axis) + " is not 0, 1 or 2");
}

}  // namespace

void FaceSet::push(const FaceRect& r) {
  if (r.cells.count() == 0) return;
  rects_.push_back(r);
  size_ += r.size();
}

FaceSet FaceSet::rect(const Grid& grid, int axis, int plane, const Box& cells, int outward) {
  check_axis(axis, "rect");
  const auto a = static_cast<std::size_t>(axis);
  if (plane < 0 || plane > grid.cells(axis))
    throw Error("FaceSet::rect: plane " + std::to_string(plane) + " of axis " + std::to_string(axis) +
                " is not in 0.." + std::to_string(grid.cells(axis)));
  if (outward < -1 || outward > 1) throw Error("FaceSet::rect: outward must be -1, 0 or 1");
  FaceRect r{axis, cells, outward};
  r.cells.lo[a] = plane;
  r.cells.n[a] = 1;
  for (std::size_t d = 0; d < 3; ++d) {
    if (d == a) continue;
    if (cells.n[d] < 0 || cells.lo[d] < 0 || cells.lo[d] + cells.n[d] > grid.cells(static_cast<int>(d)))
      throw Error("FaceSet::rect: the cells " + box_text(cells) + " leave the grid along " + "xyz"[d]);
  }
  FaceSet s;
  s.push(r);
  return s;
}

FaceSet FaceSet::plane(const Grid& grid, int axis, int plane) {
  check_axis(axis, "plane");
  return rect(grid, axis, plane, grid.box());
}

FaceSet FaceSet::single(const Grid& grid, const Face& face) {
  check_axis(face.axis, "single");
  Box b{face.cell, {1, 1, 1}};
  return rect(grid, face.axis, face.plane(), b);
}

FaceSet FaceSet::box_boundary(const Grid& grid, const Box& box, const std::array<bool, 3>& periodic) {
  for (std::size_t d = 0; d < 3; ++d)
    if (box.n[d] < 1 || box.lo[d] < 0 || box.lo[d] + box.n[d] > grid.cells(static_cast<int>(d)))
      throw Error("FaceSet::box_boundary: the box " + box_text(box) + " is empty or leaves the grid");
  FaceSet s;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    if (!grid.active(d)) continue;
    if (periodic[u] && box.n[u] == grid.cells(d)) continue;  // closed along d
    const int top = box.lo[u] + box.n[u];
    s.add(rect(grid, d, box.lo[u], box, -1));
    s.add(rect(grid, d, periodic[u] && top == grid.cells(d) ? 0 : top, box, +1));
  }
  return s;
}

FaceSet& FaceSet::add(const FaceSet& other) {
  for (const FaceRect& r : other.rects_) push(r);
  return *this;
}

std::vector<Face> FaceSet::faces() const {
  std::vector<Face> out;
  out.reserve(size_);
  for_each([&](std::size_t, const Face& f, int) { out.push_back(f); });
  return out;
}

double FaceSet::plane_position(const Grid& grid, int axis, int plane) {
  return plane == grid.cells(axis) ? grid.origin(axis) + grid.length(axis) : grid.origin(axis) + plane * grid.dx(axis);
}

}  // namespace fluctus::core
