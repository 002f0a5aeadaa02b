/// \file boundary.cpp
/// \brief Streaming and face boundaries: periodic, specular, diffuse thermal walls.
#include "fluctus/particles/boundary.hpp"

#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

void DomainBoundaries::validate() const {
  static const char* const kAxis[3] = {"x", "y", "z"};
  for (int d = 0; d < 3; ++d) {
    const auto& f = face[static_cast<std::size_t>(d)];
    if ((f[0].kind == BoundaryKind::kPeriodic) != (f[1].kind == BoundaryKind::kPeriodic))
      throw Error(ErrorKind::kConfig, "particles.boundary",
                  std::string("direction ") + kAxis[d] + " is periodic on one face only");
    for (const auto& s : f)
      if (s.kind == BoundaryKind::kDiffuse && !(s.k_B_T > 0.0))
        throw Error(ErrorKind::kConfig, "particles.boundary",
                    std::string("diffuse wall along ") + kAxis[d] + " needs k_B_T > 0");
  }
}

namespace {

// Bounds per direction of the box, cached for the hot loop.
struct BoxBounds {
  std::array<double, 3> lo, hi, len;
};

// Handles a particle outside the box along d (rare branch). Loops because a
// fast particle can cross a short direction more than once in one step.
void apply_face(ParticleStore& s, std::size_t i, int d, const BoxBounds& b,
                const DomainBoundaries& bc, double mass, const core::Rng& rng,
                std::uint32_t step, std::uint32_t& hits, StreamStats& stats) {
  const auto u = static_cast<std::size_t>(d);
  double* x = s.x(d);
  double* v = s.v(d);
  for (int guard = 0; guard < 1000; ++guard) {
    int side;
    if (x[i] < b.lo[u]) {
      side = 0;
    } else if (x[i] >= b.hi[u]) {
      side = 1;
    } else {
      return;
    }
    const FaceBoundary& f = bc.face[u][static_cast<std::size_t>(side)];
    const double wall = side == 0 ? b.lo[u] : b.hi[u];
    switch (f.kind) {
      case BoundaryKind::kPeriodic: {
        // A particle more than a box length out goes round the loop again.
        // Round-off must not bounce it between the faces: x + L can round up
        // onto hi for x just below lo, and x - L down below lo for x just above hi.
        if (side == 0) {
          x[i] += b.len[u];
          if (x[i] >= b.hi[u]) x[i] = b.lo[u];
        } else {
          x[i] -= b.len[u];
          if (x[i] < b.lo[u]) x[i] = b.lo[u];
        }
        ++stats.wraps;
        break;
      }
      case BoundaryKind::kSpecular: {
        x[i] = 2.0 * wall - x[i];
        v[i] = -v[i];
        // A particle reflected exactly onto the top face stays inside [lo, hi).
        if (x[i] >= b.hi[u]) x[i] = std::nextafter(b.hi[u], b.lo[u]);
        ++stats.wall_hits;
        break;
      }
      case BoundaryKind::kDiffuse: {
        // Time since the particle crossed the wall; it flies that long with the new velocity.
        const double t_after = v[i] != 0.0 ? (x[i] - wall) / v[i] : 0.0;
        const double sigma = std::sqrt(f.k_B_T / mass);
        const std::uint64_t pid = s.id()[i];
        const double un = rng.uniform(core::RngPurpose::kBoundary, pid, step, 0, hits);
        const double vn = sigma * std::sqrt(-2.0 * std::log(un));
        int m = 0;
        for (int t = 0; t < 3; ++t) {
          if (t == d) continue;
          const double vt = f.velocity[static_cast<std::size_t>(t)] +
                            sigma * rng.normal(core::RngPurpose::kBoundary, pid, step, 1, 2 * hits + static_cast<std::uint32_t>(m));
          s.x(t)[i] += (vt - s.v(t)[i]) * t_after;
          s.v(t)[i] = vt;
          ++m;
        }
        v[i] = side == 0 ? vn : -vn;
        x[i] = wall + v[i] * t_after;
        if (x[i] >= b.hi[u]) x[i] = std::nextafter(b.hi[u], b.lo[u]);
        ++hits;
        ++stats.wall_hits;
        // The tangential moves may have taken the particle out along a direction
        // already handled: the caller re-checks all directions.
        break;
      }
    }
  }
  throw Error(ErrorKind::kNumerical, "particle id " + std::to_string(s.id()[i]) + ", step " + std::to_string(step),
              "particle crossed the domain more than 1000 times in one step");
}

}  // namespace

StreamStats stream(ParticleStore& store, const core::Grid& cells, const DomainBoundaries& bc,
                   double dt, double mass, const core::Rng& rng, std::uint32_t step) {
  BoxBounds b{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    b.lo[u] = cells.origin(d);
    b.len[u] = cells.length(d);
    b.hi[u] = b.lo[u] + b.len[u];
  }
  StreamStats stats;
  const std::size_t n = store.size();
  double* __restrict px = store.x(0);
  double* __restrict py = store.x(1);
  double* __restrict pz = store.x(2);
  const double* __restrict qx = store.v(0);
  const double* __restrict qy = store.v(1);
  const double* __restrict qz = store.v(2);
  // Branch-free ballistic move (vectorises), then a pass that only branches
  // for the few particles that left the box.
  for (std::size_t i = 0; i < n; ++i) {
    px[i] += qx[i] * dt;
    py[i] += qy[i] * dt;
    pz[i] += qz[i] * dt;
  }
  const bool any_diffuse = [&] {
    for (const auto& f : bc.face)
      for (const auto& s : f)
        if (s.kind == BoundaryKind::kDiffuse) return true;
    return false;
  }();
  for (std::size_t i = 0; i < n; ++i) {
    const bool out = (px[i] < b.lo[0]) | (px[i] >= b.hi[0]) | (py[i] < b.lo[1]) |
                     (py[i] >= b.hi[1]) | (pz[i] < b.lo[2]) | (pz[i] >= b.hi[2]);
    if (!out) [[likely]] continue;
    std::uint32_t hits = 0;
    // A diffuse re-emission moves the tangential coordinates, so repeat until inside.
    for (int pass = 0; pass < 100; ++pass) {
      for (int d = 0; d < 3; ++d) apply_face(store, i, d, b, bc, mass, rng, step, hits, stats);
      if (!any_diffuse) break;
      const bool still = (px[i] < b.lo[0]) | (px[i] >= b.hi[0]) | (py[i] < b.lo[1]) |
                         (py[i] >= b.hi[1]) | (pz[i] < b.lo[2]) | (pz[i] >= b.hi[2]);
      if (!still) break;
    }
  }
  store.invalidate_sort();
  return stats;
}

}  // namespace fluctus::particles
