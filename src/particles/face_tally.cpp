/// \file face_tally.cpp
/// \brief FaceTally: face selection and the crossing-by-crossing sums.
#include "fluctus/particles/face_tally.hpp"

#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

namespace {

// The two transverse axes of `axis`, in increasing order.
constexpr std::array<std::array<int, 2>, 3> kTransverse{{{1, 2}, {0, 2}, {0, 1}}};

}  // namespace

FaceTally::FaceTally(const core::Grid& faces, double particle_mass) : grid_(faces), w_(particle_mass) {
  if (!(particle_mass > 0.0))
    throw Error(ErrorKind::kConfig, "particles.tally", "particle_mass must be positive");
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    lo_[u] = faces.origin(d);
    dx_[u] = faces.dx(d);
    inv_dx_[u] = 1.0 / faces.dx(d);
    n_[u] = faces.cells(d);
  }
  for (int d = 0; d < 3; ++d) {
    const auto [a, b] = kTransverse[static_cast<std::size_t>(d)];
    slots_[static_cast<std::size_t>(d)].assign(
        static_cast<std::size_t>(n_[static_cast<std::size_t>(d)] + 1) *
            static_cast<std::size_t>(n_[static_cast<std::size_t>(a)]) *
            static_cast<std::size_t>(n_[static_cast<std::size_t>(b)]),
        -1);
  }
}

std::int32_t FaceTally::slot(int axis, int plane, int ia, int ib) const {
  const auto u = static_cast<std::size_t>(axis);
  const auto [a, b] = kTransverse[u];
  const auto na = static_cast<std::size_t>(n_[static_cast<std::size_t>(a)]);
  const auto nb = static_cast<std::size_t>(n_[static_cast<std::size_t>(b)]);
  return slots_[u][static_cast<std::size_t>(plane) * na * nb + static_cast<std::size_t>(ia) +
                   na * static_cast<std::size_t>(ib)];
}

bool FaceTally::exists(const core::Face& f) const {
  if (f.axis < 0 || f.axis > 2) return false;
  for (std::size_t e = 0; e < 3; ++e) {
    const int top = n_[e] + (static_cast<int>(e) == f.axis ? 1 : 0);
    if (f.cell[e] < 0 || f.cell[e] >= top) return false;
  }
  return true;
}

std::int32_t FaceTally::slot(const core::Face& f) const {
  const auto [a, b] = kTransverse[static_cast<std::size_t>(f.axis)];
  return slot(f.axis, f.plane(), f.cell[static_cast<std::size_t>(a)], f.cell[static_cast<std::size_t>(b)]);
}

namespace {

std::string face_text(const core::Face& f) {
  return "(axis " + std::to_string(f.axis) + ", cell " + std::to_string(f.cell[0]) + ", " +
         std::to_string(f.cell[1]) + ", " + std::to_string(f.cell[2]) + ")";
}

}  // namespace

void FaceTally::select(const core::FaceSet& faces) {
  faces.for_each([&](std::size_t, const core::Face& f, int) {
    if (!exists(f)) throw Error("FaceTally::select: no face " + face_text(f) + " on the tally grid");
    const auto u = static_cast<std::size_t>(f.axis);
    const auto [a, b] = kTransverse[u];
    const auto na = static_cast<std::size_t>(n_[static_cast<std::size_t>(a)]);
    const auto nb = static_cast<std::size_t>(n_[static_cast<std::size_t>(b)]);
    std::int32_t& s = slots_[u][static_cast<std::size_t>(f.plane()) * na * nb +
                                static_cast<std::size_t>(f.cell[static_cast<std::size_t>(a)]) +
                                na * static_cast<std::size_t>(f.cell[static_cast<std::size_t>(b)])];
    if (s >= 0) return;
    s = static_cast<std::int32_t>(flux_.size());
    flux_.emplace_back();
    any_[u] = true;
  });
}

bool FaceTally::selected(const core::Face& f) const { return exists(f) && slot(f) >= 0; }

const FaceFlux& FaceTally::flux(const core::Face& f) const {
  if (!selected(f)) throw Error("FaceTally::flux: face " + face_text(f) + " is not tallied");
  return flux_[static_cast<std::size_t>(slot(f))];
}

FaceFlux FaceTally::sum(const core::FaceSet& faces) const {
  FaceFlux total;
  faces.for_each([&](std::size_t, const core::Face& f, int) { total += flux(f); });
  return total;
}

FaceFlux FaceTally::inflow(const core::FaceSet& faces) const {
  FaceFlux in;
  faces.for_each([&](std::size_t, const core::Face& f, int outward) {
    if (outward == 0) throw Error("FaceTally::inflow: face " + face_text(f) + " bounds no box (unoriented)");
    const FaceFlux& t = flux(f);
    const double s = -static_cast<double>(outward);
    in.mass += s * t.mass;
    for (std::size_t d = 0; d < 3; ++d) in.momentum[d] += s * t.momentum[d];
    in.energy += s * t.energy;
  });
  return in;
}

void FaceTally::reset() {
  for (auto& f : flux_) f = FaceFlux{};
}

void FaceTally::add(std::int32_t s, const double* v, double sign) {
  FaceFlux& f = flux_[static_cast<std::size_t>(s)];
  const double w = sign * w_;
  f.mass += w;
  f.momentum[0] += w * v[0];
  f.momentum[1] += w * v[1];
  f.momentum[2] += w * v[2];
  f.energy += 0.5 * w * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

void FaceTally::record_crossing(int axis, int plane, const double* x, const double* v, double sign) {
  const auto [a, b] = kTransverse[static_cast<std::size_t>(axis)];
  const std::int32_t s = slot(axis, plane, cell_index(a, x[a]), cell_index(b, x[b]));
  if (s >= 0) add(s, v, sign);
}

void FaceTally::record_planes(int d, int i0, int i1, const double* x0, const double* v) {
  const auto u = static_cast<std::size_t>(d);
  const auto [a, b] = kTransverse[u];
  // Plane k is crossed when the flight goes from a cell below k to one at or above it.
  const int step = i1 > i0 ? 1 : -1;
  const double sign = static_cast<double>(step);
  for (int k = i1 > i0 ? i0 + 1 : i0; k != (i1 > i0 ? i1 + 1 : i1); k += step) {
    const double t = (lo_[u] + k * dx_[u] - x0[d]) / v[d];
    const std::int32_t s = slot(d, k, cell_index(a, x0[a] + v[a] * t), cell_index(b, x0[b] + v[b] * t));
    if (s >= 0) add(s, v, sign);
  }
}

}  // namespace fluctus::particles
