/// \file structure_set.cpp
/// \brief Time-ordered events of the structures and the particles near them within a DSMC step.
#include "fluctus/structures/structure_set.hpp"

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <utility>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/particle_domain.hpp"

#if FLUCTUS_HAVE_MPI
#include <mpi.h>
#endif

namespace fluctus::structures {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Relative slack of the reach bound (round-off of the flights).
constexpr double kSlack = 1e-9;
// Events of one step beyond which the step is taken as runaway (a particle
// trapped between a structure and a wall, say).
constexpr std::uint64_t kMaxEvents = 1000000;

std::string where_of(std::size_t k) { return "structures[" + std::to_string(k) + "]"; }

}  // namespace

StructureSet::StructureSet(std::vector<Bead> beads, std::vector<Piston> pistons)
    : beads_(std::move(beads)), pistons_(std::move(pistons)) {}

void StructureSet::Candidates::clear() {
  for (auto& a : x) a.clear();
  for (auto& a : v) a.clear();
  id.clear();
  owner.clear();
  slot.clear();
  hits.clear();
  side.clear();
}

void StructureSet::validate(const core::Grid& box, const particles::DomainBoundaries& bc) const {
  std::array<bool, 3> periodic{};
  for (std::size_t d = 0; d < 3; ++d) periodic[d] = bc.face[d][0].kind == particles::BoundaryKind::kPeriodic;
  for (std::size_t k = 0; k < beads_.size(); ++k) {
    const Bead& b = beads_[k];
    if (!(b.radius > 0.0) || !(b.mass > 0.0))
      throw Error(ErrorKind::kConfig, where_of(k), "a bead needs radius > 0 and mass > 0");
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      const double lo = box.origin(d), L = box.length(d);
      if (2.0 * b.radius >= L)
        throw Error(ErrorKind::kConfig, where_of(k),
                    std::string("the bead (diameter ") + std::to_string(2.0 * b.radius) + ") is larger than the box along " +
                        "xyz"[d]);
      if (periodic[u]) {
        // The reach of the events (|r| < L/2 for the minimum image) needs
        // the bead's diameter below half the period.
        if (4.0 * b.radius >= L)
          throw Error(ErrorKind::kConfig, where_of(k),
                      std::string("the bead overlaps (or nearly touches) its periodic image along ") + "xyz"[d] +
                          ": the diameter must be below half the box length");
        if (b.position[u] < lo || b.position[u] >= lo + L)
          throw Error(ErrorKind::kConfig, where_of(k), "the bead's centre is outside the box");
      } else if (b.position[u] - b.radius < lo || b.position[u] + b.radius > lo + L) {
        throw Error(ErrorKind::kConfig, where_of(k), std::string("the bead cuts the wall along ") + "xyz"[d]);
      }
    }
  }
  for (std::size_t k = 0; k < pistons_.size(); ++k) {
    const Piston& p = pistons_[k];
    const auto where = where_of(beads_.size() + k);
    if (!(p.mass > 0.0)) throw Error(ErrorKind::kConfig, where, "a piston needs mass > 0");
    if (periodic[0]) throw Error(ErrorKind::kConfig, where, "a piston needs walls at the x ends (x is periodic)");
    if (!(p.position > box.origin(0) && p.position < box.origin(0) + box.length(0)))
      throw Error(ErrorKind::kConfig, where, "the piston is outside the box (x = " + std::to_string(p.position) + ")");
  }
  // Overlaps: beads with beads (minimum image), beads with pistons, pistons with pistons.
  const auto image_of = [&](double r, std::size_t d) {
    return periodic[d] ? r - box.length(static_cast<int>(d)) * std::nearbyint(r / box.length(static_cast<int>(d))) : r;
  };
  for (std::size_t i = 0; i < beads_.size(); ++i) {
    for (std::size_t j = i + 1; j < beads_.size(); ++j) {
      double r2 = 0.0;
      for (std::size_t d = 0; d < 3; ++d) {
        const double r = image_of(beads_[i].position[d] - beads_[j].position[d], d);
        r2 += r * r;
      }
      const double s = beads_[i].radius + beads_[j].radius;
      if (r2 <= s * s) throw Error(ErrorKind::kConfig, where_of(j), "the bead overlaps " + where_of(i));
    }
    for (std::size_t k = 0; k < pistons_.size(); ++k)
      if (std::fabs(beads_[i].position[0] - pistons_[k].position) <= beads_[i].radius)
        throw Error(ErrorKind::kConfig, where_of(beads_.size() + k), "the piston cuts " + where_of(i));
  }
  for (std::size_t i = 0; i < pistons_.size(); ++i)
    for (std::size_t j = i + 1; j < pistons_.size(); ++j)
      if (pistons_[i].position == pistons_[j].position)
        throw Error(ErrorKind::kConfig, where_of(beads_.size() + j), "two pistons at the same x");
}

std::array<double, 4> StructureSet::momentum_energy() const {
  std::array<double, 4> t{0, 0, 0, 0};
  for (const Bead& b : beads_) {
    for (std::size_t d = 0; d < 3; ++d) {
      t[d] += b.mass * b.velocity[d];
      t[3] += 0.5 * b.mass * b.velocity[d] * b.velocity[d];
    }
  }
  for (const Piston& p : pistons_) {
    t[0] += p.mass * p.velocity;
    t[3] += 0.5 * p.mass * p.velocity * p.velocity;
  }
  return t;
}

std::size_t StructureSet::exclude(particles::ParticleStore& store, const core::Grid& box) const {
  std::array<double, 3> len{};
  for (int d = 0; d < 3; ++d) len[static_cast<std::size_t>(d)] = box.length(d);
  std::size_t removed = 0;
  for (std::size_t i = store.size(); i-- > 0;) {
    bool inside = false;
    for (const Bead& b : beads_) {
      double r2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        const auto u = static_cast<std::size_t>(d);
        double r = store.x(d)[i] - b.position[u];
        r -= len[u] * std::nearbyint(r / len[u]);  // the nearest image (a bead is < L/2 across)
        r2 += r * r;
      }
      inside = inside || r2 < b.radius * b.radius;
    }
    if (inside) {
      store.remove(i);
      ++removed;
      continue;
    }
    for (const Piston& p : pistons_)
      if (store.x(0)[i] == p.position) store.x(0)[i] = std::nextafter(p.position, kInf);
  }
  return removed;
}

std::size_t StructureSet::count_excluded(const particles::ParticleStore& store, const core::Grid& box) const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < store.size(); ++i) {
    bool bad = false;
    for (const Bead& b : beads_) {
      double r2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        const auto u = static_cast<std::size_t>(d);
        double r = store.x(d)[i] - b.position[u];
        r -= box.length(d) * std::nearbyint(r / box.length(d));
        r2 += r * r;
      }
      bad = bad || r2 < b.radius * b.radius;
    }
    for (const Piston& p : pistons_) bad = bad || store.x(0)[i] == p.position;
    n += bad ? 1 : 0;
  }
  return n;
}

void StructureSet::select(const particles::ParticleStore& store, const particles::StreamContext& ctx, double vb,
                          double v_max, std::vector<std::uint32_t>& slots) const {
  slots.clear();
  const core::Grid& g = ctx.global_cells;
  const double dt = ctx.dt;
  std::array<bool, 3> diffuse_lo{}, diffuse_hi{};
  bool any_diffuse = false;
  for (std::size_t d = 0; d < 3; ++d) {
    diffuse_lo[d] = ctx.bc.face[d][0].kind == particles::BoundaryKind::kDiffuse;
    diffuse_hi[d] = ctx.bc.face[d][1].kind == particles::BoundaryKind::kDiffuse;
    any_diffuse = any_diffuse || diffuse_lo[d] || diffuse_hi[d];
  }
  // The exact test of one particle: can it reach a structure (moving at up
  // to vb) or a diffuse wall (after which its speed is new) within the step?
  const auto candidate = [&](std::size_t i) {
    const double x[3] = {store.x(0)[i], store.x(1)[i], store.x(2)[i]};
    const double v[3] = {store.v(0)[i], store.v(1)[i], store.v(2)[i]};
    const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (const Bead& b : beads_) {
      double r2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        const double r = image(x[d] - b.position[static_cast<std::size_t>(d)], d);
        r2 += r * r;
      }
      const double reach = b.radius + (speed + vb) * dt * (1.0 + kSlack) + kSlack * b.radius;
      if (r2 <= reach * reach) return true;
    }
    for (const Piston& p : pistons_)
      if (std::fabs(x[0] - p.position) <= (std::fabs(v[0]) + vb) * dt * (1.0 + kSlack) + kSlack * len_[0]) return true;
    if (any_diffuse)
      for (int d = 0; d < 3; ++d) {
        const auto u = static_cast<std::size_t>(d);
        const double reach = std::fabs(v[d]) * dt * (1.0 + kSlack) + kSlack * len_[u];
        if (diffuse_lo[u] && x[d] - g.origin(d) <= reach) return true;
        if (diffuse_hi[u] && g.origin(d) + g.length(d) - x[d] <= reach) return true;
      }
    return false;
  };
  if (!store.sorted()) {
    for (std::size_t i = 0; i < store.size(); ++i)
      if (candidate(i)) slots.push_back(static_cast<std::uint32_t>(i));
    return;
  }
  // Sorted by the local cells: only the cells within reach of a structure or a
  // diffuse wall (reach from the fastest particle of the rank) are looked at.
  const core::Grid& lc = ctx.local_cells;
  std::vector<char>& cell_mask = cell_mask_;  // kept between steps: no allocation once sized
  cell_mask.assign(static_cast<std::size_t>(lc.num_cells()), 0);
  const double R = (v_max + vb) * dt * (1.0 + kSlack);
  // Marks the local cells whose global index along each d lies in [lo_d, hi_d] (periodic wrap).
  const auto mark_range = [&](std::array<double, 3> lo, std::array<double, 3> hi) {
    std::array<std::vector<int>, 3> idx;
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      const int n = g.cells(d);
      const double dx = g.dx(d);
      auto i0 = static_cast<long>(std::floor((lo[u] - g.origin(d)) / dx)) - 1;
      auto i1 = static_cast<long>(std::floor((hi[u] - g.origin(d)) / dx)) + 1;
      if (i1 - i0 + 1 >= n) {
        i0 = 0;
        i1 = n - 1;
      }
      std::vector<char> seen(static_cast<std::size_t>(n), 0);
      for (long i = i0; i <= i1; ++i) {
        long w = i;
        if (periodic_[u]) {
          w = ((i % n) + n) % n;
        } else if (i < 0 || i >= n) {
          continue;
        }
        const long l = w - ctx.block.lo[u];
        if (l < 0 || l >= ctx.block.n[u] || seen[static_cast<std::size_t>(w)]) continue;
        seen[static_cast<std::size_t>(w)] = 1;
        idx[u].push_back(static_cast<int>(l));
      }
    }
    for (const int k : idx[2])
      for (const int j : idx[1])
        for (const int i : idx[0])
          cell_mask[static_cast<std::size_t>((k * ctx.block.n[1] + j) * ctx.block.n[0] + i)] = 1;
  };
  const std::array<double, 3> glo = {g.origin(0), g.origin(1), g.origin(2)};
  const std::array<double, 3> ghi = {glo[0] + g.length(0), glo[1] + g.length(1), glo[2] + g.length(2)};
  for (const Bead& b : beads_) {
    std::array<double, 3> lo{}, hi{};
    for (std::size_t d = 0; d < 3; ++d) {
      lo[d] = b.position[d] - b.radius - R;
      hi[d] = b.position[d] + b.radius + R;
    }
    mark_range(lo, hi);
  }
  for (const Piston& p : pistons_) {
    std::array<double, 3> lo = glo, hi = ghi;
    lo[0] = p.position - R;
    hi[0] = p.position + R;
    mark_range(lo, hi);
  }
  for (std::size_t d = 0; d < 3; ++d) {
    if (diffuse_lo[d]) {
      std::array<double, 3> hi = ghi;
      hi[d] = glo[d] + R;
      mark_range(glo, hi);
    }
    if (diffuse_hi[d]) {
      std::array<double, 3> lo = glo;
      lo[d] = ghi[d] - R;
      mark_range(lo, ghi);
    }
  }
  for (std::size_t c = 0; c < cell_mask.size(); ++c) {
    if (cell_mask[c] == 0) continue;
    for (std::uint32_t i = store.cell_begin(c); i < store.cell_end(c); ++i)
      if (candidate(i)) slots.push_back(i);
  }
  std::sort(slots.begin(), slots.end());
}

void StructureSet::gather(const particles::ParticleStore& store, const particles::StreamContext& ctx,
                          const std::vector<std::uint32_t>& slots, Candidates& c) const {
  constexpr int kWords = 7;  // x, v, id bits
  std::vector<double> mine(slots.size() * kWords);
  for (std::size_t k = 0; k < slots.size(); ++k) {
    const std::uint32_t i = slots[k];
    for (int d = 0; d < 3; ++d) {
      mine[k * kWords + static_cast<std::size_t>(d)] = store.x(d)[i];
      mine[k * kWords + 3 + static_cast<std::size_t>(d)] = store.v(d)[i];
    }
    mine[k * kWords + 6] = std::bit_cast<double>(store.id()[i]);
  }
  std::vector<double> all;
  std::vector<int> owner;
  std::vector<std::uint32_t> slot;
  const int ranks = ctx.domain != nullptr ? ctx.domain->size() : 1;
  if (ranks == 1) {
    all = std::move(mine);
    owner.assign(slots.size(), ctx.domain != nullptr ? ctx.domain->rank() : 0);
    slot = slots;
  } else {
#if FLUCTUS_HAVE_MPI
    MPI_Comm comm = ctx.domain->comm().native();
    const int n = static_cast<int>(slots.size());
    std::vector<int> counts(static_cast<std::size_t>(ranks)), words(static_cast<std::size_t>(ranks)),
        offsets(static_cast<std::size_t>(ranks) + 1, 0);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
    for (std::size_t r = 0; r < counts.size(); ++r) {
      words[r] = counts[r] * kWords;
      offsets[r + 1] = offsets[r] + words[r];
    }
    all.resize(static_cast<std::size_t>(offsets.back()));
    MPI_Allgatherv(mine.data(), n * kWords, MPI_DOUBLE, all.data(), words.data(), offsets.data(), MPI_DOUBLE, comm);
    std::vector<int> slot_offsets(static_cast<std::size_t>(ranks) + 1, 0);
    for (std::size_t r = 0; r < counts.size(); ++r) slot_offsets[r + 1] = slot_offsets[r] + counts[r];
    slot.resize(static_cast<std::size_t>(slot_offsets.back()));
    MPI_Allgatherv(slots.data(), n, MPI_UINT32_T, slot.data(), counts.data(), slot_offsets.data(), MPI_UINT32_T, comm);
    for (int r = 0; r < ranks; ++r) owner.insert(owner.end(), static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]), r);
#else
    throw Error("StructureSet: several ranks without MPI");
#endif
  }
  const std::size_t m = owner.size();
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), std::size_t{0});
  const auto id_of = [&](std::size_t k) { return std::bit_cast<std::uint64_t>(all[k * kWords + 6]); };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return id_of(a) < id_of(b); });
  c.clear();
  for (const std::size_t k : order) {
    for (std::size_t d = 0; d < 3; ++d) {
      c.x[d].push_back(all[k * kWords + d]);
      c.v[d].push_back(all[k * kWords + 3 + d]);
    }
    c.id.push_back(id_of(k));
    c.owner.push_back(owner[k]);
    c.slot.push_back(slot[k]);
    c.hits.push_back(0);
    for (const Piston& p : pistons_) c.side.push_back(static_cast<std::int8_t>(side_of(all[k * kWords], p)));
  }
}

bool StructureSet::process(Candidates& c, const particles::StreamContext& ctx, double vb, int my_rank,
                           particles::StreamStats* stats, particles::FaceTally* tally, std::uint64_t& collisions,
                           std::uint64_t& events) {
  const core::Grid& g = ctx.global_cells;
  const std::size_t n = c.size(), nb = beads_.size(), np = pistons_.size();
  const double m = ctx.mass;
  double lo[3], hi[3];
  for (int d = 0; d < 3; ++d) {
    lo[d] = g.origin(d);
    hi[d] = lo[d] + g.length(d);
  }
  const double vb2 = vb * vb;
  const auto too_fast = [&]() {
    for (const Bead& b : beads_)
      if (b.velocity[0] * b.velocity[0] + b.velocity[1] * b.velocity[1] + b.velocity[2] * b.velocity[2] > vb2)
        return true;
    for (const Piston& p : pistons_)
      if (p.velocity * p.velocity > vb2) return true;
    return false;
  };
  if (too_fast()) return false;
  // Event kinds.
  enum Kind { kNone, kFace, kBead, kPiston, kBeadWall, kPistonWall, kBeadBead, kPistonPiston, kBeadPiston };
  double t = 0.0;
  int last_kind = kNone;
  particles::StreamStats scratch;
  for (std::uint64_t e = 0;; ++e) {
    if (e > kMaxEvents)
      throw Error(ErrorKind::kNumerical, "step " + std::to_string(ctx.step),
                  "structures: more than 10^6 events in one step (last kind " + std::to_string(last_kind) + ", time " +
                      std::to_string(t) + ")");
    double best = ctx.dt - t;
    Kind kind = kNone;
    std::size_t who = 0, what = 0;
    int dim = 0;
    for (std::size_t p = 0; p < n; ++p) {
      const double x[3] = {c.x[0][p], c.x[1][p], c.x[2][p]};
      const double v[3] = {c.v[0][p], c.v[1][p], c.v[2][p]};
      for (int d = 0; d < 3; ++d) {
        double tf;
        if (v[d] > 0.0) {
          tf = (hi[d] - x[d]) / v[d];
        } else if (v[d] < 0.0) {
          tf = (lo[d] - x[d]) / v[d];
        } else {
          continue;
        }
        if (tf < best) {
          best = std::fmax(tf, 0.0);
          kind = kFace;
          who = p;
          dim = d;
        }
      }
      for (std::size_t b = 0; b < nb; ++b) {
        const Bead& B = beads_[b];
        std::array<double, 3> r{}, u{};
        for (int d = 0; d < 3; ++d) {
          const auto e = static_cast<std::size_t>(d);
          r[e] = image(x[d] - B.position[e], d);
          u[e] = v[d] - B.velocity[e];
        }
        const double tc = sphere_contact_time(r, u, B.radius);
        if (tc < best) {
          best = tc;
          kind = kBead;
          who = p;
          what = b;
        }
      }
      for (std::size_t k = 0; k < np; ++k) {
        const Piston& P = pistons_[k];
        const int s = c.side[p * np + k];
        const double tc = plane_contact_time(s * (x[0] - P.position), v[0] - P.velocity, s);
        if (tc < best) {
          best = tc;
          kind = kPiston;
          who = p;
          what = k;
        }
      }
    }
    // The structures' own events: walls, and each other.
    for (std::size_t b = 0; b < nb; ++b) {
      const Bead& B = beads_[b];
      for (int d = 0; d < 3; ++d) {
        const auto e = static_cast<std::size_t>(d);
        if (periodic_[e]) continue;
        double tw = kInf;
        if (B.velocity[e] > 0.0) tw = std::fmax(hi[d] - B.radius - B.position[e], 0.0) / B.velocity[e];
        if (B.velocity[e] < 0.0) tw = std::fmax(B.position[e] - B.radius - lo[d], 0.0) / -B.velocity[e];
        if (tw < best) {
          best = tw;
          kind = kBeadWall;
          who = b;
          dim = d;
        }
      }
      for (std::size_t b2 = b + 1; b2 < nb; ++b2) {
        std::array<double, 3> r{}, u{};
        for (int d = 0; d < 3; ++d) {
          const auto e = static_cast<std::size_t>(d);
          r[e] = image(B.position[e] - beads_[b2].position[e], d);
          u[e] = B.velocity[e] - beads_[b2].velocity[e];
        }
        const double tc = sphere_contact_time(r, u, B.radius + beads_[b2].radius);
        if (tc < best) {
          best = tc;
          kind = kBeadBead;
          who = b;
          what = b2;
        }
      }
      for (std::size_t k = 0; k < np; ++k) {
        const Piston& P = pistons_[k];
        const int s = B.position[0] < P.position ? -1 : 1;
        const double tc = plane_contact_time(s * (B.position[0] - P.position) - B.radius, B.velocity[0] - P.velocity, s);
        if (tc < best) {
          best = tc;
          kind = kBeadPiston;
          who = b;
          what = k;
        }
      }
    }
    for (std::size_t k = 0; k < np; ++k) {
      const Piston& P = pistons_[k];
      double tw = kInf;
      if (P.velocity > 0.0) tw = std::fmax(hi[0] - P.position, 0.0) / P.velocity;
      if (P.velocity < 0.0) tw = std::fmax(P.position - lo[0], 0.0) / -P.velocity;
      if (tw < best) {
        best = tw;
        kind = kPistonWall;
        who = k;
      }
      for (std::size_t k2 = k + 1; k2 < np; ++k2) {
        const int s = P.position < pistons_[k2].position ? -1 : 1;
        const double tc = plane_contact_time(s * (P.position - pistons_[k2].position), P.velocity - pistons_[k2].velocity, s);
        if (tc < best) {
          best = tc;
          kind = kPistonPiston;
          who = k;
          what = k2;
        }
      }
    }
    // Everyone flies to the event.
    for (std::size_t p = 0; p < n; ++p) {
      double x0[3], x1[3], v[3];
      for (std::size_t d = 0; d < 3; ++d) {
        x0[d] = c.x[d][p];
        v[d] = c.v[d][p];
        x1[d] = x0[d] + v[d] * best;
        c.x[d][p] = x1[d];
      }
      if (tally != nullptr && c.owner[p] == my_rank) tally->record_flight(x0, x1, v);
    }
    for (Bead& B : beads_)
      for (int d = 0; d < 3; ++d) {
        const auto e = static_cast<std::size_t>(d);
        B.position[e] += B.velocity[e] * best;
        if (periodic_[e]) {
          if (B.position[e] >= hi[d]) B.position[e] -= len_[e];
          if (B.position[e] < lo[d]) B.position[e] += len_[e];
        }
      }
    for (Piston& P : pistons_) P.position += P.velocity * best;
    t += best;
    last_kind = kind;
    if (kind == kNone) break;
    ++events;
    switch (kind) {
      case kFace: {
        double x[3] = {c.x[0][who], c.x[1][who], c.x[2][who]};
        double v[3] = {c.v[0][who], c.v[1][who], c.v[2][who]};
        const int side = v[dim] > 0.0 ? 1 : 0;
        const bool mine = c.owner[who] == my_rank;
        particles::face_event(ctx.bc.face[static_cast<std::size_t>(dim)][static_cast<std::size_t>(side)], dim, side,
                              lo[dim], hi[dim], x, v, c.id[who], ctx.step, c.hits[who], m, ctx.rng,
                              mine && stats != nullptr ? *stats : scratch, mine ? tally : nullptr);
        for (std::size_t d = 0; d < 3; ++d) {
          c.x[d][who] = x[d];
          c.v[d][who] = v[d];
        }
        break;
      }
      case kBead: {
        Bead& B = beads_[what];
        std::array<double, 3> r{};
        double v[3];
        for (int d = 0; d < 3; ++d) {
          const auto e = static_cast<std::size_t>(d);
          r[e] = image(c.x[e][who] - B.position[e], d);
          v[d] = c.v[e][who];
        }
        collide(B, r, v, m, impulse_scale_);
        for (std::size_t d = 0; d < 3; ++d) c.v[d][who] = v[d];
        ++collisions;
        break;
      }
      case kPiston: {
        Piston& P = pistons_[what];
        c.x[0][who] = P.position;  // on the plane (its side is kept in c.side)
        collide(P, c.v[0][who], m, impulse_scale_);
        ++collisions;
        break;
      }
      case kBeadWall:
        beads_[who].velocity[static_cast<std::size_t>(dim)] = -beads_[who].velocity[static_cast<std::size_t>(dim)];
        break;
      case kPistonWall:
        pistons_[who].velocity = -pistons_[who].velocity;
        break;
      case kBeadBead: {
        // Two smooth spheres: the bead collision with the second as the "particle".
        Bead& A = beads_[who];
        Bead& B = beads_[what];
        std::array<double, 3> r{};
        double v[3];
        for (int d = 0; d < 3; ++d) {
          const auto e = static_cast<std::size_t>(d);
          r[e] = image(B.position[e] - A.position[e], d);
          v[d] = B.velocity[e];
        }
        const double J = collide(A, r, v, B.mass);
        for (std::size_t d = 0; d < 3; ++d) B.velocity[d] = v[d];
        (void)J;
        break;
      }
      case kPistonPiston: {
        double v = pistons_[what].velocity;
        collide(pistons_[who], v, pistons_[what].mass);
        pistons_[what].velocity = v;
        break;
      }
      case kBeadPiston: {
        double v = beads_[who].velocity[0];
        collide(pistons_[what], v, beads_[who].mass);
        beads_[who].velocity[0] = v;
        break;
      }
      case kNone:
        break;
    }
    if (too_fast()) return false;
  }
  // Round-off: no particle ends inside a bead or on the wrong side of a piston.
  for (std::size_t p = 0; p < n; ++p) {
    double x[3] = {c.x[0][p], c.x[1][p], c.x[2][p]};
    const double v[3] = {c.v[0][p], c.v[1][p], c.v[2][p]};
    particles::settle_in_box(ctx.bc, lo, hi, x, v, c.owner[p] == my_rank ? tally : nullptr);
    for (const Bead& B : beads_) {
      double r[3], r2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        r[d] = image(x[d] - B.position[static_cast<std::size_t>(d)], d);
        r2 += r[d] * r[d];
      }
      for (int tries = 0; r2 < B.radius * B.radius && tries < 8; ++tries) {
        const double s = B.radius / std::sqrt(r2) * (1.0 + 4.0 * (tries + 1) * DBL_EPSILON);
        r2 = 0.0;
        for (int d = 0; d < 3; ++d) {
          x[d] = B.position[static_cast<std::size_t>(d)] + r[d] * s;
          if (periodic_[static_cast<std::size_t>(d)]) {
            if (x[d] >= hi[d]) x[d] -= len_[static_cast<std::size_t>(d)];
            if (x[d] < lo[d]) x[d] += len_[static_cast<std::size_t>(d)];
          }
          r[d] = image(x[d] - B.position[static_cast<std::size_t>(d)], d);
          r2 += r[d] * r[d];
        }
      }
    }
    for (std::size_t k = 0; k < np; ++k) {
      const int s = c.side[p * np + k];
      if (s * (x[0] - pistons_[k].position) <= 0.0) x[0] = std::nextafter(pistons_[k].position, s * kInf);
    }
    for (std::size_t d = 0; d < 3; ++d) c.x[d][p] = x[d];
  }
  return true;
}

void StructureSet::before_stream(particles::ParticleStore& store, const particles::StreamContext& ctx) {
  const core::Grid& g = ctx.global_cells;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    lo_[u] = g.origin(d);
    len_[u] = g.length(d);
    periodic_[u] = ctx.bc.face[u][0].kind == particles::BoundaryKind::kPeriodic;
  }
  // The fastest particle (over all ranks: the speed bound must be the same everywhere).
  double v2max = 0.0;
  {
    const double* __restrict vx = std::as_const(store).v(0);
    const double* __restrict vy = std::as_const(store).v(1);
    const double* __restrict vz = std::as_const(store).v(2);
    const std::size_t n = store.size();
#pragma GCC ivdep
    for (std::size_t i = 0; i < n; ++i) {
      const double s = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
      v2max = s > v2max ? s : v2max;
    }
  }
  if (ctx.domain != nullptr && ctx.domain->size() > 1) v2max = ctx.domain->comm().max(v2max);
  const double v_max = std::sqrt(v2max);
  // The bound on the structures' speeds: the fastest now plus four head-on
  // hits of the fastest particle on the lightest structure.
  double vs = 0.0, m_min = kInf;
  for (const Bead& b : beads_) {
    vs = std::fmax(vs, std::sqrt(b.velocity[0] * b.velocity[0] + b.velocity[1] * b.velocity[1] +
                                 b.velocity[2] * b.velocity[2]));
    m_min = std::fmin(m_min, b.mass);
  }
  for (const Piston& p : pistons_) {
    vs = std::fmax(vs, std::fabs(p.velocity));
    m_min = std::fmin(m_min, p.mass);
  }
  double vb = vs + 8.0 * ctx.mass * (v_max + vs) / (m_min + ctx.mass) + 1e-12;
  const std::vector<Bead> beads0 = beads_;
  const std::vector<Piston> pistons0 = pistons_;
  const int my_rank = ctx.domain != nullptr ? ctx.domain->rank() : 0;
  std::uint64_t collisions = 0, events = 0;
  for (int attempt = 0;; ++attempt) {
    select(store, ctx, vb, v_max, slots_);
    gather(store, ctx, slots_, cand_);
    Candidates work = cand_;
    collisions = 0;
    events = 0;
    if (process(work, ctx, vb, my_rank, nullptr, nullptr, collisions, events)) break;
    beads_ = beads0;
    pistons_ = pistons0;
    ++stats_.redos;
    vb *= 2.0;
    if (attempt > 60) throw Error(ErrorKind::kNumerical, "step " + std::to_string(ctx.step), "structures: no speed bound holds");
  }
  // The accepted events once more, now with the counts and the tally (the same doubles).
  beads_ = beads0;
  pistons_ = pistons0;
  pending_stats_ = particles::StreamStats{};
  collisions = 0;
  events = 0;
  process(cand_, ctx, kInf, my_rank, &pending_stats_, ctx.tally, collisions, events);
  stats_.collisions += collisions;
  stats_.events += events;
  stats_.candidates += cand_.size();
  ++stats_.steps;
  // Out of the ballistic pass: this rank's candidates stand still in it.
  for (const std::uint32_t i : slots_)
    for (int d = 0; d < 3; ++d) store.v(d)[i] = 0.0;
}

void StructureSet::after_stream(particles::ParticleStore& store, const particles::StreamContext& ctx,
                                particles::StreamStats& stats) {
  const int my_rank = ctx.domain != nullptr ? ctx.domain->rank() : 0;
  const particles::CellIndexer indexer(ctx.global_cells);
  std::uint32_t* cell = store.cell_buffer();
  std::vector<std::uint32_t> leaving;
  for (std::size_t k = 0; k < cand_.size(); ++k) {
    if (cand_.owner[k] != my_rank) continue;
    const std::uint32_t i = cand_.slot[k];
    for (std::size_t d = 0; d < 3; ++d) {
      store.x(static_cast<int>(d))[i] = cand_.x[d][k];
      store.v(static_cast<int>(d))[i] = cand_.v[d][k];
    }
    std::array<std::int64_t, 3> gi{};
    if (!indexer.block_cell(cand_.x[0][k], cand_.x[1][k], cand_.x[2][k], ctx.block, gi, cell[i])) {
      if (ctx.leavers == nullptr) throw Error("StructureSet: a particle left the only block");
      cell[i] = std::numeric_limits<std::uint32_t>::max();
      leaving.push_back(i);
    }
  }
  if (ctx.leavers != nullptr) {
    // The stream listed nothing of ours unless it stood outside the block
    // already; the list is the stream's others plus our leavers, ascending.
    auto& l = *ctx.leavers;
    l.erase(std::remove_if(l.begin(), l.end(),
                           [&](std::uint32_t i) { return std::binary_search(slots_.begin(), slots_.end(), i); }),
            l.end());
    l.insert(l.end(), leaving.begin(), leaving.end());
    std::sort(l.begin(), l.end());
  }
  store.invalidate_sort();
  store.record_cells();
  stats.wall_hits += pending_stats_.wall_hits;
  stats.wraps += pending_stats_.wraps;
  update_cuts(ctx);
}

double StructureSet::free_fraction(const std::array<double, 3>& lo, const std::array<double, 3>& hi,
                                   const std::array<double, 3>& c, double a) {
  constexpr int kQ = 16;
  const double hy = (hi[1] - lo[1]) / kQ, hz = (hi[2] - lo[2]) / kQ;
  double covered = 0.0;
  for (int k = 0; k < kQ; ++k) {
    const double z = lo[2] + (k + 0.5) * hz - c[2];
    for (int j = 0; j < kQ; ++j) {
      const double y = lo[1] + (j + 0.5) * hy - c[1];
      const double h2 = a * a - y * y - z * z;
      if (h2 <= 0.0) continue;
      const double h = std::sqrt(h2);
      const double x0 = std::fmax(lo[0], c[0] - h), x1 = std::fmin(hi[0], c[0] + h);
      if (x1 > x0) covered += x1 - x0;
    }
  }
  const double full = (hi[0] - lo[0]) * kQ * kQ;
  return std::fmax(0.0, 1.0 - covered / full);
}

void StructureSet::update_cuts(const particles::StreamContext& ctx) {
  const core::Grid& g = ctx.global_cells;
  const auto ncell = static_cast<std::size_t>(ctx.local_cells.num_cells());
  if (scale_.size() != ncell) scale_.assign(ncell, 1.0);
  for (const std::uint32_t c : scaled_cells_) scale_[c] = 1.0;
  scaled_cells_.clear();
  const auto& B = ctx.block;
  // A guard against a sliver of free volume: the count stays finite.
  constexpr double kMaxScale = 1e6;
  for (const Bead& b : beads_) {
    std::array<std::vector<int>, 3> idx;  // local indices along d of the cells the bead may cut
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      const int n = g.cells(d);
      const double dx = g.dx(d);
      const auto i0 = static_cast<long>(std::floor((b.position[u] - b.radius - g.origin(d)) / dx));
      const auto i1 = static_cast<long>(std::floor((b.position[u] + b.radius - g.origin(d)) / dx));
      for (long i = i0; i <= i1; ++i) {
        const long w = periodic_[u] ? ((i % n) + n) % n : i;
        if (w < 0 || w >= n) continue;
        const long l = w - B.lo[u];
        if (l >= 0 && l < B.n[u]) idx[u].push_back(static_cast<int>(l));
      }
    }
    for (const int k : idx[2])
      for (const int j : idx[1])
        for (const int i : idx[0]) {
          const int gl[3] = {i + B.lo[0], j + B.lo[1], k + B.lo[2]};
          std::array<double, 3> lo{}, hi{}, c{};
          for (int d = 0; d < 3; ++d) {
            const auto u = static_cast<std::size_t>(d);
            lo[u] = g.origin(d) + gl[d] * g.dx(d);
            hi[u] = lo[u] + g.dx(d);
            // The bead's image nearest the cell's centre.
            c[u] = 0.5 * (lo[u] + hi[u]) - image(0.5 * (lo[u] + hi[u]) - b.position[u], d);
          }
          const double f = free_fraction(lo, hi, c, b.radius);
          const auto cell = static_cast<std::uint32_t>((k * B.n[1] + j) * B.n[0] + i);
          if (scale_[cell] == 1.0) scaled_cells_.push_back(cell);
          // Several beads in one cell: their covered fractions add (they do not overlap).
          const double prev_free = 1.0 / scale_[cell];
          const double free = std::fmax(0.0, prev_free - (1.0 - f));
          scale_[cell] = free > 1.0 / kMaxScale ? 1.0 / free : (free > 0.0 ? kMaxScale : 0.0);
        }
  }
  splits_.clear();
  for (const Piston& p : pistons_) {
    const auto i = static_cast<long>(std::floor((p.position - g.origin(0)) / g.dx(0)));
    const long l = i - B.lo[0];
    if (i < 0 || i >= g.cells(0) || l < 0 || l >= B.n[0]) continue;
    const double x0 = g.origin(0) + static_cast<double>(i) * g.dx(0);
    const double f_lo = (p.position - x0) / g.dx(0), f_hi = 1.0 - f_lo;
    for (int k = 0; k < B.n[2]; ++k)
      for (int j = 0; j < B.n[1]; ++j) {
        particles::CutCells::Split s;
        s.cell = static_cast<std::uint32_t>((k * B.n[1] + j) * B.n[0] + l);
        s.plane_x = p.position;
        s.scale_lo = f_lo > 0.0 ? std::fmin(1.0 / f_lo, kMaxScale) : 0.0;
        s.scale_hi = f_hi > 0.0 ? std::fmin(1.0 / f_hi, kMaxScale) : 0.0;
        splits_.push_back(s);
      }
  }
  std::sort(splits_.begin(), splits_.end(), [](const auto& a, const auto& b) { return a.cell < b.cell; });
  cuts_.volume_scale = scaled_cells_.empty() ? nullptr : scale_.data();
  cuts_.splits = splits_.data();
  cuts_.num_splits = splits_.size();
}

}  // namespace fluctus::structures
