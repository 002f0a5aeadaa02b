/// \file flux_register.cpp
/// \brief FluxRegister: which rank holds which face, reflux, save and restore.
#include "fluctus/llns/flux_register.hpp"

#include <algorithm>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::llns {

namespace {

constexpr std::size_t kRectInts = 8;  // axis, lo[3], n[3], outward

}  // namespace

FluxRegister::FluxRegister(const core::Decomposition& decomposition) : dec_(&decomposition) {}

void FluxRegister::set_faces(const core::FaceSet& faces) {
  const core::Grid& grid = dec_->grid();
  const core::Box& box = dec_->local_box();
  faces_ = faces;
  face_ = faces.faces();
  outward_.assign(face_.size(), 0);
  holder_.assign(face_.size(), 0);
  for (auto& l : local_) l.clear();
  faces.for_each([&](std::size_t n, const core::Face& f, int outward) {
    outward_[n] = outward;
    const auto a = static_cast<std::size_t>(f.axis);
    for (int e = 0; e < 3; ++e) {
      const auto u = static_cast<std::size_t>(e);
      if (f.cell[u] < 0 || f.cell[u] > grid.cells(e) || (e != f.axis && f.cell[u] == grid.cells(e)))
        throw Error("FluxRegister::set_faces: face " + std::to_string(n) + " is not a face of the grid");
    }
    std::array<int, 3> l{};
    for (std::size_t e = 0; e < 3; ++e) {
      l[e] = f.cell[e] - box.lo[e];
      if (e != a && (l[e] < 0 || l[e] >= box.n[e])) return;  // the face is not beside this block
    }
    const int top = box.lo[a] + box.n[a];
    const int N = grid.cells(f.axis);
    if (l[a] >= 0 && l[a] < box.n[a]) {
      holder_[n] = 2;  // the low face of an owned cell
    } else if (l[a] == box.n[a]) {
      holder_[n] = top == N ? 2 : 1;  // the top face: owned only on the non-periodic domain top
    } else if (f.plane() == 0 && dec_->periodic(f.axis) && top == N) {
      l[a] = box.n[a];  // the periodic seam, seen from the top block
      holder_[n] = 1;
    } else {
      return;
    }
    local_[a].push_back({n, l});
  });
  values_.assign(face_.size() * kMaxComp, 0.0);
}

void FluxRegister::clear() { std::fill(values_.begin(), values_.end(), 0.0); }

void FluxRegister::reflux(core::Field& U, std::span<const double> particle_fluxes) const {
  if (particle_fluxes.size() != values_.size())
    throw Error("FluxRegister::reflux: " + std::to_string(particle_fluxes.size()) + " particle fluxes for " +
                std::to_string(face_.size()) + " faces of " + std::to_string(kMaxComp) + " components");
  const core::Grid& grid = dec_->grid();
  const core::Box& box = dec_->local_box();
  const int ncomp = std::min(U.num_components(), kMaxComp);
  for (std::size_t n = 0; n < face_.size(); ++n) {
    const int out = outward_[n];
    if (out == 0)
      throw Error("FluxRegister::reflux: face " + std::to_string(n) +
                  " has no outer side (build the faces with FaceSet::box_boundary or an oriented rect)");
    const core::Face& f = face_[n];
    const auto a = static_cast<std::size_t>(f.axis);
    std::array<int, 3> g = f.cell;
    if (out < 0) --g[a];  // the box lies above: the continuum cell is below
    const int N = grid.cells(f.axis);
    if (g[a] < 0 || g[a] >= N) {
      if (!dec_->periodic(f.axis)) continue;  // no cell beyond a wall
      g[a] = (g[a] + N) % N;
    }
    std::array<int, 3> l{};
    bool here = true;
    for (std::size_t e = 0; e < 3; ++e) {
      l[e] = g[e] - box.lo[e];
      here = here && l[e] >= 0 && l[e] < box.n[e];
    }
    if (!here) continue;
    // The cell above the face received +Φ/Δx, the one below −Φ/Δx.
    const double s = static_cast<double>(out) / grid.dx(f.axis);
    for (int c = 0; c < ncomp; ++c) {
      const std::size_t m = n * kMaxComp + static_cast<std::size_t>(c);
      U(c, l[0], l[1], l[2]) += s * (particle_fluxes[m] - values_[m]);
    }
  }
}

FluxRegister::Saved FluxRegister::save() const {
  Saved s;
  for (const core::FaceRect& r : faces_.rects()) {
    s.rects.push_back(r.axis);
    for (std::size_t e = 0; e < 3; ++e) s.rects.push_back(r.cells.lo[e]);
    for (std::size_t e = 0; e < 3; ++e) s.rects.push_back(r.cells.n[e]);
    s.rects.push_back(r.outward);
  }
  // The owner's values; the others add −0, which leaves every double (−0 included) as it is.
  s.values.assign(values_.size(), -0.0);
  for (std::size_t n = 0; n < face_.size(); ++n)
    if (owned(n))
      for (std::size_t c = 0; c < kMaxComp; ++c) s.values[n * kMaxComp + c] = values_[n * kMaxComp + c];
  dec_->comm().sum_in_place(s.values);
  return s;
}

void FluxRegister::restore(const Saved& saved) {
  if (saved.rects.size() % kRectInts != 0)
    throw Error("FluxRegister::restore: " + std::to_string(saved.rects.size()) +
                " integers do not describe face rectangles (8 each)");
  const core::Grid& grid = dec_->grid();
  core::FaceSet faces;
  for (std::size_t r = 0; r < saved.rects.size(); r += kRectInts) {
    const auto at = [&](std::size_t i) { return static_cast<int>(saved.rects[r + i]); };
    const core::Box cells{{at(1), at(2), at(3)}, {at(4), at(5), at(6)}};
    const int axis = at(0);
    if (axis < 0 || axis > 2 || cells.n[static_cast<std::size_t>(axis)] != 1)
      throw Error("FluxRegister::restore: face rectangle " + std::to_string(r / kRectInts) + " is malformed");
    faces.add(core::FaceSet::rect(grid, axis, cells.lo[static_cast<std::size_t>(axis)], cells, at(7)));
  }
  set_faces(faces);
  if (saved.values.size() != values_.size())
    throw Error("FluxRegister::restore: " + std::to_string(saved.values.size()) + " values for " +
                std::to_string(face_.size()) + " faces");
  for (std::size_t n = 0; n < face_.size(); ++n)
    if (local(n))
      for (std::size_t c = 0; c < kMaxComp; ++c) values_[n * kMaxComp + c] = saved.values[n * kMaxComp + c];
}

}  // namespace fluctus::llns
