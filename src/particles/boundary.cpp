/// \file boundary.cpp
/// \brief Streaming and face boundaries: periodic, specular, diffuse thermal walls.
#include "fluctus/particles/boundary.hpp"

#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/particle_store.hpp"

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

// Re-traces the step of a particle that ended outside the box, face hit by
// face hit in time order: back to its start-of-step position (inside the box
// by the invariant every step keeps), then fly to the earliest face crossing,
// apply that face, and continue with the time left. Periodic faces are
// crossings too (the particle reappears on the opposite face), so a corner
// hit, a fast particle that crosses a short direction several times, and a
// diffuse re-emission that sends the particle to another wall all come out in
// the right order.
void trace(ParticleStore& s, std::size_t i, const BoxBounds& b, const DomainBoundaries& bc,
           double dt, double mass, const core::Rng& rng, std::uint32_t step, StreamStats& stats) {
  double x[3], v[3];
  for (int d = 0; d < 3; ++d) {
    v[d] = s.v(d)[i];
    x[d] = s.x(d)[i] - v[d] * dt;
    const auto u = static_cast<std::size_t>(d);
    // The back-step can round a particle that started on a face just outside.
    x[d] = std::fmin(std::fmax(x[d], b.lo[u]), b.hi[u]);
  }
  const std::uint64_t pid = s.id()[i];
  std::uint32_t hits = 0;
  double t_left = dt;
  for (int guard = 0; guard < 10000; ++guard) {
    // The earliest face crossing within t_left.
    int dim = -1;
    double t_hit = t_left;
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      double t;
      if (v[d] > 0.0) {
        t = (b.hi[u] - x[d]) / v[d];
      } else if (v[d] < 0.0) {
        t = (b.lo[u] - x[d]) / v[d];
      } else {
        continue;
      }
      if (t < t_hit) {
        t_hit = std::fmax(t, 0.0);
        dim = d;
      }
    }
    for (int d = 0; d < 3; ++d) x[d] += v[d] * t_hit;
    t_left -= t_hit;
    if (dim < 0) break;
    const auto u = static_cast<std::size_t>(dim);
    const int side = v[dim] > 0.0 ? 1 : 0;
    const FaceBoundary& f = bc.face[u][static_cast<std::size_t>(side)];
    const double wall = side == 0 ? b.lo[u] : b.hi[u];
    switch (f.kind) {
      case BoundaryKind::kPeriodic:
        x[dim] = side == 0 ? b.hi[u] : b.lo[u];
        ++stats.wraps;
        break;
      case BoundaryKind::kSpecular:
        x[dim] = wall;
        v[dim] = -v[dim];
        ++stats.wall_hits;
        break;
      case BoundaryKind::kDiffuse: {
        x[dim] = wall;
        const double sigma = std::sqrt(f.k_B_T / mass);
        const double un = rng.uniform(core::RngPurpose::kBoundary, pid, step, 0, hits);
        const double vn = sigma * std::sqrt(-2.0 * std::log(un));
        std::uint32_t m = 0;
        for (int t = 0; t < 3; ++t) {
          if (t == dim) continue;
          v[t] = f.velocity[static_cast<std::size_t>(t)] +
                 sigma * rng.normal(core::RngPurpose::kBoundary, pid, step, 1, 2 * hits + m);
          ++m;
        }
        v[dim] = side == 0 ? vn : -vn;
        ++hits;
        ++stats.wall_hits;
        break;
      }
    }
    if (t_left <= 0.0) break;
  }
  if (t_left > 0.0)
    throw Error(ErrorKind::kNumerical, "particle id " + std::to_string(pid) + ", step " + std::to_string(step),
                "particle crossed a domain face more than 10000 times in one step");
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    // Keep [lo, hi): a periodic particle on the top face belongs at lo, a wall
    // particle on it just inside.
    if (x[d] >= b.hi[u])
      x[d] = bc.face[u][1].kind == BoundaryKind::kPeriodic ? b.lo[u] : std::nextafter(b.hi[u], b.lo[u]);
    if (x[d] < b.lo[u]) x[d] = b.lo[u];
    s.x(d)[i] = x[d];
    s.v(d)[i] = v[d];
  }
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
  // One pass: ballistic move, the rare re-trace of a particle that left the
  // box, and the particle's new cell for the sort (saving it a second read of
  // the positions).
  const CellIndexer indexer(cells);
  std::uint32_t* __restrict cell = store.cell_buffer();
  for (std::size_t i = 0; i < n; ++i) {
    const double x = px[i] + qx[i] * dt;
    const double y = py[i] + qy[i] * dt;
    const double z = pz[i] + qz[i] * dt;
    px[i] = x;
    py[i] = y;
    pz[i] = z;
    const bool out = (x < b.lo[0]) | (x >= b.hi[0]) | (y < b.lo[1]) | (y >= b.hi[1]) |
                     (z < b.lo[2]) | (z >= b.hi[2]);
    if (out) [[unlikely]] {
      trace(store, i, b, bc, dt, mass, rng, step, stats);
      cell[i] = indexer.cell_of(px[i], py[i], pz[i]);
    } else {
      cell[i] = indexer.cell_of(x, y, z);
    }
  }
  store.invalidate_sort();
  store.record_cells();
  return stats;
}

}  // namespace fluctus::particles
