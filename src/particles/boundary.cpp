/// \file boundary.cpp
/// \brief Streaming and face boundaries: periodic, specular, diffuse thermal walls.
#include "fluctus/particles/boundary.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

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

bool face_event(const FaceBoundary& f, int dim, int side, double lo, double hi, double* x, double* v,
                std::uint64_t pid, std::uint32_t step, std::uint32_t& hits, double mass, const core::Rng& rng,
                StreamStats& stats, FaceTally* tally) {
  const double wall = side == 0 ? lo : hi;
  // Domain-face events: plane 0 or cells(dim) of the tally; the outward
  // crossing has sign +1 on the high face, −1 on the low one.
  const double out_sign = side == 1 ? 1.0 : -1.0;
  const int plane = tally != nullptr && side == 1 ? tally->grid().cells(dim) : 0;
  x[dim] = wall;
  switch (f.kind) {
    case BoundaryKind::kPeriodic:
      // A periodic seam is plane 0 of the tally.
      if (tally != nullptr) tally->record_crossing(dim, 0, x, v, out_sign);
      x[dim] = side == 0 ? hi : lo;
      ++stats.wraps;
      break;
    case BoundaryKind::kSpecular:
      if (tally != nullptr) tally->record_crossing(dim, plane, x, v, out_sign);
      v[dim] = -v[dim];
      if (tally != nullptr) tally->record_crossing(dim, plane, x, v, -out_sign);
      ++stats.wall_hits;
      break;
    case BoundaryKind::kDiffuse: {
      if (tally != nullptr) tally->record_crossing(dim, plane, x, v, out_sign);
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
      if (tally != nullptr) tally->record_crossing(dim, plane, x, v, -out_sign);
      ++hits;
      ++stats.wall_hits;
      break;
    }
    case BoundaryKind::kOpen:
      if (tally != nullptr) tally->record_crossing(dim, plane, x, v, out_sign);
      return true;
  }
  return false;
}

void settle_in_box(const DomainBoundaries& bc, const double* lo, const double* hi, double* x, const double* v,
                   FaceTally* tally) {
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    // Keep [lo, hi): a periodic particle on the top face belongs at lo (a wrap:
    // tallied on the seam), a wall or open-face particle on it just inside.
    if (x[d] >= hi[d]) {
      if (bc.face[u][1].kind == BoundaryKind::kPeriodic) {
        if (tally != nullptr) tally->record_crossing(d, 0, x, v, v[d] >= 0.0 ? 1.0 : -1.0);
        x[d] = lo[d];
      } else {
        x[d] = std::nextafter(hi[d], lo[d]);
      }
    }
    if (x[d] < lo[d]) x[d] = lo[d];
  }
}

namespace {

// Bounds per direction of the box, cached for the hot loop.
struct BoxBounds {
  std::array<double, 3> lo, hi, len;
};

BoxBounds bounds_of(const core::Grid& cells) {
  BoxBounds b{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    b.lo[u] = cells.origin(d);
    b.len[u] = cells.length(d);
    b.hi[u] = b.lo[u] + b.len[u];
  }
  return b;
}

void check_tally(const FaceTally* tally, const BoxBounds& b) {
  if (tally == nullptr) return;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const double tol = 1e-12 * b.len[u];
    if (std::fabs(tally->grid().origin(d) - b.lo[u]) > tol ||
        std::fabs(tally->grid().length(d) - b.len[u]) > tol)
      throw Error("particles::stream: the tally grid does not cover the particle box");
  }
}

// Flies particle i for time dt from x0 (inside the closed box), face hit by
// face hit in time order: fly to the earliest face crossing, apply that face,
// and continue with the time left. The tally counts the first flight from
// x_tally (the stored start-of-step position; x0 may be a back-step of it
// that differs by round-off), so its plane indices are those the particle had. Periodic faces are crossings too (the
// particle reappears on the opposite face), so a corner hit, a fast particle
// that crosses a short direction several times, and a diffuse re-emission
// that sends the particle to another wall all come out in the right order.
// Every flight and face event is tallied. Returns true if the particle left
// through an open face (the caller removes it).
bool trace(ParticleStore& s, std::size_t i, const double* x0, const double* x_tally,
           const BoxBounds& b, const DomainBoundaries& bc, double dt, double mass,
           const core::Rng& rng, std::uint32_t step, StreamStats& stats, FaceTally* tally) {
  double x[3], v[3];
  for (int d = 0; d < 3; ++d) {
    v[d] = s.v(d)[i];
    const auto u = static_cast<std::size_t>(d);
    x[d] = std::fmin(std::fmax(x0[d], b.lo[u]), b.hi[u]);
  }
  const std::uint64_t pid = std::as_const(s).id()[i];
  std::uint32_t hits = 0;
  double t_left = dt;
  bool first = true;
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
    {
      double xe[3];
      for (int d = 0; d < 3; ++d) xe[d] = x[d] + v[d] * t_hit;
      if (tally != nullptr) tally->record_flight(first ? x_tally : x, xe, v);
      first = false;
      for (int d = 0; d < 3; ++d) x[d] = xe[d];
    }
    t_left -= t_hit;
    if (dim < 0) break;
    const int side = v[dim] > 0.0 ? 1 : 0;
    if (face_event(bc.face[static_cast<std::size_t>(dim)][static_cast<std::size_t>(side)], dim, side,
                   b.lo[static_cast<std::size_t>(dim)], b.hi[static_cast<std::size_t>(dim)], x, v, pid, step, hits,
                   mass, rng, stats, tally))
      return true;
    if (t_left <= 0.0) break;
  }
  if (t_left > 0.0)
    throw Error(ErrorKind::kNumerical, "particle id " + std::to_string(pid) + ", step " + std::to_string(step),
                "particle crossed a domain face more than 10000 times in one step");
  settle_in_box(bc, b.lo.data(), b.hi.data(), x, v, tally);
  for (int d = 0; d < 3; ++d) {
    s.x(d)[i] = x[d];
    s.v(d)[i] = v[d];
  }
  return false;
}

// The ballistic move of particles [0, m) of a chunk: x += v dt, whether the
// particle left the box (bit 0 of out[j]) or the owned block of cells (bit 1),
// and its cell in the block for the sort (for the whole grid, the same
// value CellIndexer::cell_of gives: the clamp to [0, n_d − 1] is applied to
// the scaled coordinate before truncating, which commutes with it). Cloned
// per ISA and, without FMA contraction (-ffp-contract=off for this file),
// every clone gives the doubles of the scalar loop. The flags are 32-bit
// words like the cells: with a byte array, the narrowest type set GCC's
// vectorisation factor to 16 lanes of 128-bit registers (every double
// spread over eight of them, spilled), and the kernel took 0.85 ns more per
// particle at 10^6.
struct Chunk {
  double* __restrict x;
  double* __restrict y;
  double* __restrict z;
  const double* __restrict vx;
  const double* __restrict vy;
  const double* __restrict vz;
  std::uint32_t* __restrict cell;
  std::uint32_t* __restrict out;
};

// kBlock: the block is part of the grid (one rank of several), so its test is needed.
template <bool kBlock>
[[gnu::always_inline]] inline void ballistic_body(const Chunk& k, std::size_t m, double dt, const BoxBounds& b,
                                                   const std::array<double, 3>& inv_dx,
                                                   const std::array<double, 3>& top,
                                                   const std::array<std::uint32_t, 3>& blo,
                                                   const std::array<std::uint32_t, 3>& bn) {
  const double lo0 = b.lo[0], lo1 = b.lo[1], lo2 = b.lo[2], hi0 = b.hi[0], hi1 = b.hi[1], hi2 = b.hi[2];
  const double s0 = inv_dx[0], s1 = inv_dx[1], s2 = inv_dx[2], t0 = top[0], t1 = top[1], t2 = top[2];
  double* __restrict px = k.x;
  double* __restrict py = k.y;
  double* __restrict pz = k.z;
  const double* __restrict qx = k.vx;
  const double* __restrict qy = k.vy;
  const double* __restrict qz = k.vz;
  std::uint32_t* __restrict cell = k.cell;
  std::uint32_t* __restrict out = k.out;
  const std::uint32_t b0 = blo[0], b1 = blo[1], b2 = blo[2], n0 = bn[0], n1 = bn[1], n2 = bn[2];
#pragma omp simd
  for (std::size_t j = 0; j < m; ++j) {
    const double x = px[j] + qx[j] * dt;
    const double y = py[j] + qy[j] * dt;
    const double z = pz[j] + qz[j] * dt;
    px[j] = x;
    py[j] = y;
    pz[j] = z;
    const bool left_box = (x < lo0) | (x >= hi0) | (y < lo1) | (y >= hi1) | (z < lo2) | (z >= hi2);
    double a = (x - lo0) * s0, c = (y - lo1) * s1, e = (z - lo2) * s2;
    a = a > 0.0 ? a : 0.0;
    c = c > 0.0 ? c : 0.0;
    e = e > 0.0 ? e : 0.0;
    a = a < t0 ? a : t0;
    c = c < t1 ? c : t1;
    e = e < t2 ? e : t2;
    auto i = static_cast<std::uint32_t>(static_cast<std::int32_t>(a));
    auto jj = static_cast<std::uint32_t>(static_cast<std::int32_t>(c));
    auto kk = static_cast<std::uint32_t>(static_cast<std::int32_t>(e));
    if constexpr (kBlock) {
      // Indices in the owned block; below it they wrap to large values.
      i -= b0;
      jj -= b1;
      kk -= b2;
      const bool left_block = (i >= n0) | (jj >= n1) | (kk >= n2);
      out[j] = static_cast<unsigned>(left_box) | (static_cast<unsigned>(left_block) << 1);
    } else {
      out[j] = static_cast<unsigned>(left_box);
    }
    cell[j] = (kk * n1 + jj) * n0 + i;
  }
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void ballistic(
    const Chunk& k, std::size_t m, double dt, const BoxBounds& b, const std::array<double, 3>& inv_dx,
    const std::array<double, 3>& top, const std::array<std::uint32_t, 3>& blo, const std::array<std::uint32_t, 3>& bn) {
  ballistic_body<false>(k, m, dt, b, inv_dx, top, blo, bn);
}
__attribute__((target_clones("avx512f", "avx2", "default"))) void ballistic_block(
    const Chunk& k, std::size_t m, double dt, const BoxBounds& b, const std::array<double, 3>& inv_dx,
    const std::array<double, 3>& top, const std::array<std::uint32_t, 3>& blo, const std::array<std::uint32_t, 3>& bn) {
  ballistic_body<true>(k, m, dt, b, inv_dx, top, blo, bn);
}

// Removal list of one streaming pass, kept between calls so that a run with
// open faces allocates nothing per step once it is large enough.
thread_local std::vector<std::size_t> t_removed;

// The cell-buffer value of a particle that left the owned block (the
// Migrator overwrites it; a block has fewer than 2^32 - 1 cells).
constexpr std::uint32_t kLeaverCell = std::numeric_limits<std::uint32_t>::max();

template <bool kTally>
StreamStats stream_impl(ParticleStore& store, const core::Grid& cells, const DomainBoundaries& bc,
                        double dt, double mass, const core::Rng& rng, std::uint32_t step,
                        FaceTally* tally, const OwnedCells* owned) {
  const BoxBounds b = bounds_of(cells);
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
  // the positions); on one rank of several, the cell in the rank's block and
  // the list of the particles that left it (saving the Migrator that read).
  const CellIndexer indexer(cells);
  std::uint32_t* __restrict cell = store.cell_buffer();
  const core::Box block = owned != nullptr ? owned->block : cells.box();
  std::array<std::uint32_t, 3> blo{}, bn{};  // the block for the vectorised kernel
  for (std::size_t d = 0; d < 3; ++d) {
    blo[d] = static_cast<std::uint32_t>(block.lo[d]);
    bn[d] = static_cast<std::uint32_t>(block.n[d]);
  }
  std::vector<std::uint32_t>* leavers = owned != nullptr ? owned->leavers : nullptr;
  if (owned != nullptr && leavers == nullptr)
    throw Error("particles::stream: OwnedCells without a list for the leavers");
  if (leavers != nullptr) leavers->clear();
  // The cell of particle i in the block, from its position (after a trace).
  const auto place = [&](std::size_t i) {
    std::array<std::int64_t, 3> g{};
    if (!indexer.block_cell(px[i], py[i], pz[i], block, g, cell[i])) {
      cell[i] = kLeaverCell;  // (only with a block: the whole grid holds every clamped index)
      leavers->push_back(static_cast<std::uint32_t>(i));
    }
  };
  t_removed.clear();
  if constexpr (!kTally) {
    // Vectorised in chunks; the few particles that left the box are then
    // re-traced from the back-step x − v dt (what the engine has always done,
    // so states stay bitwise those of the reference).
    std::array<double, 3> inv_dx{}, top{};
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      inv_dx[u] = 1.0 / cells.dx(d);
      top[u] = static_cast<double>(cells.cells(d)) - 0.5;  // truncates to n_d − 1
    }
    constexpr std::size_t kChunk = 256;
    std::uint32_t out[kChunk];
    for (std::size_t i0 = 0; i0 < n; i0 += kChunk) {
      const std::size_t m = std::min(kChunk, n - i0);
      const Chunk k{px + i0, py + i0, pz + i0, qx + i0, qy + i0, qz + i0, cell + i0, out};
      if (owned != nullptr) {
        ballistic_block(k, m, dt, b, inv_dx, top, blo, bn);
      } else {
        ballistic(k, m, dt, b, inv_dx, top, blo, bn);
      }
      for (std::size_t j = 0; j < m; ++j) {
        if (out[j] == 0) [[likely]]
          continue;
        const std::size_t i = i0 + j;
        if ((out[j] & 1) != 0) {
          const double xb[3] = {px[i] - qx[i] * dt, py[i] - qy[i] * dt, pz[i] - qz[i] * dt};
          if (trace(store, i, xb, xb, b, bc, dt, mass, rng, step, stats, nullptr)) {
            t_removed.push_back(i);
            cell[i] = 0;
            continue;
          }
        }
        place(i);
      }
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      const double x0[3] = {px[i], py[i], pz[i]};
      const double x = x0[0] + qx[i] * dt;
      const double y = x0[1] + qy[i] * dt;
      const double z = x0[2] + qz[i] * dt;
      px[i] = x;
      py[i] = y;
      pz[i] = z;
      const bool out = (x < b.lo[0]) | (x >= b.hi[0]) | (y < b.lo[1]) | (y >= b.hi[1]) |
                       (z < b.lo[2]) | (z >= b.hi[2]);
      if (out) [[unlikely]] {
        // The trace starts from the back-step x − v dt (what the engine has
        // always done, so states stay bitwise those of the reference).
        const double xb[3] = {x - qx[i] * dt, y - qy[i] * dt, z - qz[i] * dt};
        if (trace(store, i, xb, x0, b, bc, dt, mass, rng, step, stats, kTally ? tally : nullptr)) {
          t_removed.push_back(i);
          cell[i] = 0;
          continue;
        }
      } else {
        if constexpr (kTally) {
          const double x1[3] = {x, y, z};
          const double v[3] = {qx[i], qy[i], qz[i]};
          tally->record_flight(x0, x1, v);
        }
      }
      place(i);
    }
  }
  // Remove from the highest index down: the particle moved into a freed slot
  // is then never one still to be removed. Its recorded cell moves with it.
  for (auto it = t_removed.rbegin(); it != t_removed.rend(); ++it) {
    const std::size_t last = store.size() - 1;
    cell[*it] = cell[last];
    store.remove(*it);
  }
  if (leavers != nullptr && !t_removed.empty() && !leavers->empty()) {
    // The removals moved particles into other slots: list the leavers again
    // (by their mark; open faces on one rank of several only).
    leavers->clear();
    for (std::size_t i = 0; i < store.size(); ++i)
      if (cell[i] == kLeaverCell) leavers->push_back(static_cast<std::uint32_t>(i));
  }
  stats.removed = t_removed.size();
  store.invalidate_sort();
  store.record_cells();
  return stats;
}

}  // namespace

StreamStats stream(ParticleStore& store, const core::Grid& cells, const DomainBoundaries& bc,
                   double dt, double mass, const core::Rng& rng, std::uint32_t step) {
  return stream_impl<false>(store, cells, bc, dt, mass, rng, step, nullptr, nullptr);
}

StreamStats stream(ParticleStore& store, const core::Grid& cells, const DomainBoundaries& bc,
                   double dt, double mass, const core::Rng& rng, std::uint32_t step,
                   FaceTally* tally, const OwnedCells* owned) {
  if (owned != nullptr) {
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      if (owned->block.lo[u] < 0 || owned->block.n[u] < 0 || owned->block.lo[u] + owned->block.n[u] > cells.cells(d))
        throw Error("particles::stream: the owned block is not a block of the grid's cells");
    }
    if (owned->block.count() >= static_cast<std::int64_t>(kLeaverCell))
      throw Error(ErrorKind::kConfig, "particles", "more than 2^32 - 2 particle cells on one rank");
  }
  if (tally == nullptr) return stream_impl<false>(store, cells, bc, dt, mass, rng, step, nullptr, owned);
  check_tally(tally, bounds_of(cells));
  return stream_impl<true>(store, cells, bc, dt, mass, rng, step, tally, owned);
}

StreamStats stream_partial(ParticleStore& store, std::size_t first, const double* times,
                           const core::Grid& cells, const DomainBoundaries& bc, double mass,
                           const core::Rng& rng, std::uint32_t step, FaceTally* tally) {
  const BoxBounds b = bounds_of(cells);
  check_tally(tally, b);
  StreamStats stats;
  const std::size_t n = store.size();
  std::vector<std::size_t>& removed = t_removed;  // kept between calls: no allocation per step
  removed.clear();
  for (std::size_t i = first; i < n; ++i) {
    const double x0[3] = {store.x(0)[i], store.x(1)[i], store.x(2)[i]};
    // Every flight goes through trace: these particles start on a face.
    if (trace(store, i, x0, x0, b, bc, times[i - first], mass, rng, step, stats, tally))
      removed.push_back(i);
  }
  for (auto it = removed.rbegin(); it != removed.rend(); ++it) store.remove(*it);
  stats.removed = removed.size();
  store.invalidate_sort();
  return stats;
}

}  // namespace fluctus::particles
