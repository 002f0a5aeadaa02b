/// \file amar_coupler.cpp
/// \brief Crossing-by-crossing particle fluxes through the patch boundary, in
/// exact fixed point, the removal of the particles outside, and the reflux.
#include "fluctus/coupling/amar_coupler.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::coupling {

namespace {

constexpr int kComp = 5;  // ρ, j_x, j_y, j_z, E

std::uint64_t face_key(const core::Grid& g, int axis, const std::array<int, 3>& c) {
  // Planes run 0..cells, so the plane axis has cells + 1 values.
  const std::uint64_t n0 = static_cast<std::uint64_t>(g.cells(0)) + 1, n1 = static_cast<std::uint64_t>(g.cells(1)) + 1,
                      n2 = static_cast<std::uint64_t>(g.cells(2)) + 1;
  return ((static_cast<std::uint64_t>(axis) * n2 + static_cast<std::uint64_t>(c[2])) * n1 +
          static_cast<std::uint64_t>(c[1])) *
             n0 +
         static_cast<std::uint64_t>(c[0]);
}

}  // namespace

AmarCoupler::AmarCoupler(const core::Decomposition& dec, const core::Grid& particle_cells,
                         const std::array<int, 3>& refinement, const std::array<bool, 3>& periodic,
                         const HybridParams& params, const ReservoirParams& reservoir)
    : dec_(&dec),
      hydro_(dec.grid()),
      particle_cells_(particle_cells),
      indexer_(particle_cells),
      refinement_(refinement),
      periodic_(periodic),
      params_(params),
      reservoir_(dec.grid(), dec.local_box(), periodic, reservoir),
      faces_(core::FaceSet::box_boundary(dec.grid(), params.patch, periodic)),
      weight_(reservoir.mass * reservoir.n_eff) {
  if (params.substeps < 1) throw Error(ErrorKind::kConfig, "hybrid.substeps", "must be >= 1");
  // The stream must not change a velocity that crosses the patch boundary:
  // the grown box keeps a cell from every wall (docs/theory.md).
  const core::Box& g = reservoir_.grown_box();
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    if (!hydro_.active(d) || periodic[u] || params.patch.n[u] == hydro_.cells(d)) continue;
    if (g.lo[u] < 1 || g.lo[u] + g.n[u] > hydro_.cells(d) - 1)
      throw Error(ErrorKind::kConfig, "hybrid.patch_lo",
                  std::string("along ") + "xyz"[d] +
                      " the patch and its reservoir must stay at least one cell away from the walls "
                      "(a particle must not hit a wall in the substep it crosses the patch boundary)");
  }
  faces_.for_each([&](std::size_t n, const core::Face& f, int) {
    face_of_.emplace(face_key(hydro_, f.axis, f.cell), static_cast<std::uint32_t>(n));
    double a = 1.0;
    for (int e = 0; e < 3; ++e)
      if (e != f.axis) a *= hydro_.dx(e);
    area_.push_back(a);
  });
  // 2^s units: a crossing carries at most w (1 + v²/2); with |v| < 10^3 that is
  // below w 2^20, and 2^s w 2^20 <= 2^90 leaves 2^37 crossings per face of headroom.
  const int s = 70 - static_cast<int>(std::ceil(std::log2(weight_)));
  scale_ = std::ldexp(1.0, s);
  acc_.assign(faces_.size() * kComp, 0);
  phi_p_.assign(faces_.size() * static_cast<std::size_t>(llns::FluxRegister::kMaxComp), 0.0);
}

void AmarCoupler::begin_step() { std::fill(acc_.begin(), acc_.end(), Fixed{0}); }

std::size_t AmarCoupler::fill_reservoir(particles::ParticleStore& store, const core::Field& U0, const core::Field& U1,
                                        const core::Field& G0, const core::Field& G1, int substep, std::uint32_t key,
                                        const core::Rng& rng) const {
  return reservoir_.fill(store, U0, U1, G0, G1, substep, params_.substeps, key, rng);
}

std::array<int, 3> AmarCoupler::hydro_cell(double x, double y, double z) const {
  const double p[3] = {x, y, z};
  std::array<int, 3> h{};
  for (int d = 0; d < 3; ++d)
    h[static_cast<std::size_t>(d)] =
        static_cast<int>(indexer_.index(p[d], d) / refinement_[static_cast<std::size_t>(d)]);
  return h;
}

std::int64_t AmarCoupler::face_index(int axis, const std::array<int, 3>& cell) const {
  const auto it = face_of_.find(face_key(hydro_, axis, cell));
  return it == face_of_.end() ? -1 : static_cast<std::int64_t>(it->second);
}

void AmarCoupler::record_crossings(const particles::ParticleStore& store, const std::array<const double*, 3>& x0,
                                   const std::array<const double*, 3>& v0) {
  const double* x1[3] = {store.x(0), store.x(1), store.x(2)};
  const double* v1[3] = {store.v(0), store.v(1), store.v(2)};
  for (std::size_t p = 0; p < store.size(); ++p) {
    const std::array<int, 3> h0 = hydro_cell(x0[0][p], x0[1][p], x0[2][p]);
    const std::array<int, 3> h1 = hydro_cell(x1[0][p], x1[1][p], x1[2][p]);
    const bool in0 = in_patch(h0[0], h0[1], h0[2]), in1 = in_patch(h1[0], h1[1], h1[2]);
    if (in0 == in1) continue;  // a convex patch: no crossing, or out and back in (impossible in one substep)
    if (v0[0][p] != v1[0][p] || v0[1][p] != v1[1][p] || v0[2][p] != v1[2][p])
      throw Error(ErrorKind::kNumerical, "particle " + std::to_string(store.id()[p]),
                  "its velocity changed in the substep it crossed the patch boundary (a wall within reach)");
    // Steps along each axis (−1, 0, +1, periodic wraps undone) and when they happen.
    std::array<int, 3> step{};
    std::array<double, 3> when{};
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      int s = h1[u] - h0[u];
      const int N = hydro_.cells(d);
      if (periodic_[u]) {
        if (s > N / 2) s -= N;
        if (s < -N / 2) s += N;
      }
      if (s < -1 || s > 1)
        throw Error(ErrorKind::kNumerical, "particle " + std::to_string(store.id()[p]),
                    std::string("moved ") + std::to_string(s) + " hydro cells along " + "xyz"[d] +
                        " in one substep: raise hybrid.substeps");
      step[u] = s;
      if (s != 0) {
        const double plane = hydro_.origin(d) + (h0[u] + (s > 0 ? 1 : 0)) * hydro_.dx(d);
        when[u] = (plane - x0[u][p]) / v0[u][p];
      }
    }
    std::array<int, 3> order{0, 1, 2};
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
      if ((step[ua] != 0) != (step[ub] != 0)) return step[ua] != 0;
      return when[ua] < when[ub] || (when[ua] == when[ub] && a < b);
    });
    std::array<int, 3> cell = h0;
    bool inside = in0;
    for (const int d : order) {
      const auto u = static_cast<std::size_t>(d);
      if (step[u] == 0) break;
      const int N = hydro_.cells(d);
      std::array<int, 3> next = cell;
      next[u] = (next[u] + step[u] + N) % N;
      const bool next_inside = in_patch(next[0], next[1], next[2]);
      if (next_inside != inside) {
        std::array<int, 3> f = cell;
        f[u] = step[u] > 0 ? cell[u] + 1 : cell[u];
        if (periodic_[u]) f[u] %= N;
        const std::int64_t n = face_index(d, f);
        if (n < 0)
          throw Error(ErrorKind::kRuntime, "particle " + std::to_string(store.id()[p]),
                      "crossed into or out of the patch through a face that is not on its boundary");
        const double vx = v0[0][p], vy = v0[1][p], vz = v0[2][p];
        const double sign = static_cast<double>(step[u]) * weight_ * scale_;
        const double vals[kComp] = {sign, sign * vx, sign * vy, sign * vz, 0.5 * sign * (vx * vx + vy * vy + vz * vz)};
        for (int c = 0; c < kComp; ++c) acc_[static_cast<std::size_t>(n) * kComp + static_cast<std::size_t>(c)] +=
                                        static_cast<Fixed>(std::nearbyint(vals[c]));
        inside = next_inside;
      }
      cell = next;
    }
  }
}

std::size_t AmarCoupler::remove_outside(particles::ParticleStore& store) const {
  std::size_t removed = 0;
  for (std::size_t p = store.size(); p-- > 0;) {
    const std::array<int, 3> h = hydro_cell(store.x(0)[p], store.x(1)[p], store.x(2)[p]);
    if (!in_patch(h[0], h[1], h[2])) {
      store.remove(p);
      ++removed;
    }
  }
  return removed;
}

void AmarCoupler::finish_step(const core::Comm& comm) {
  // Exact sums over ranks: each 128-bit two's-complement value as four 32-bit
  // limbs held in doubles (sums of < 2^20 ranks' limbs are exact below 2^53).
  __extension__ typedef unsigned __int128 UFixed;
  std::vector<double> limbs(acc_.size() * 4);
  for (std::size_t m = 0; m < acc_.size(); ++m) {
    const auto u = static_cast<UFixed>(acc_[m]);
    for (int l = 0; l < 4; ++l)
      limbs[4 * m + static_cast<std::size_t>(l)] = static_cast<double>(static_cast<std::uint32_t>(u >> (32 * l)));
  }
  comm.sum_in_place(limbs);
  const std::size_t K = static_cast<std::size_t>(llns::FluxRegister::kMaxComp);
  for (std::size_t n = 0; n < faces_.size(); ++n)
    for (std::size_t c = 0; c < static_cast<std::size_t>(kComp); ++c) {
      const std::size_t m = n * kComp + c;
      UFixed u = 0;
      for (int l = 3; l >= 0; --l)
        u = (u << 32) + static_cast<UFixed>(static_cast<std::uint64_t>(limbs[4 * m + static_cast<std::size_t>(l)]));
      phi_p_[n * K + c] = static_cast<double>(static_cast<Fixed>(u)) / scale_ / area_[n];
    }
}

void AmarCoupler::reflux(const llns::FluxRegister& reg, core::Field& U) const { reg.reflux(U, phi_p_); }

}  // namespace fluctus::coupling
