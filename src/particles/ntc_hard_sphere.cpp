/// \file ntc_hard_sphere.cpp
/// \brief The NTC hard-sphere collision sweep.
#include "fluctus/particles/ntc_hard_sphere.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

namespace {

// Rng's open uniform of a 64-bit word, {1, 3, ..., 2^53 - 1} / 2^53 (the same
// value Rng::uniform gives for these bits).
inline double open_uniform(std::uint64_t w) {
  return (static_cast<double>(w >> 12) + 0.5) * 0x1p-52;
}

// Lemire's multiply-shift: a 32-bit word to an index in [0, n); the bias is
// below n / 2^32, negligible for the tens of particles in a cell.
inline std::uint32_t pick(std::uint32_t w, std::uint32_t n) {
  return static_cast<std::uint32_t>((std::uint64_t{w} * n) >> 32);
}

}  // namespace

NtcHardSphere::NtcHardSphere(const DsmcParams& params, const core::Grid& cells)
    : params_(params),
      vr_max_(static_cast<std::size_t>(cells.num_cells()), params.vr_max_init),
      remainder_(static_cast<std::size_t>(cells.num_cells()), 0.0) {
  if (!(params.mass > 0.0) || !(params.diameter > 0.0) || !(params.n_eff > 0.0) ||
      !(params.vr_max_init > 0.0) || !(params.collision_rate_scale >= 0.0))
    throw Error(ErrorKind::kConfig, "particles.dsmc",
                "mass, diameter, n_eff and vr_max_init must be positive, collision_rate_scale >= 0");
}

void NtcHardSphere::set_state(std::vector<double> vr_max, std::vector<double> remainder) {
  if (vr_max.size() != vr_max_.size() || remainder.size() != remainder_.size())
    throw Error("NtcHardSphere::set_state: per-cell arrays do not match the cells");
  vr_max_ = std::move(vr_max);
  remainder_ = std::move(remainder);
}

std::size_t NtcHardSphere::scratch_bytes() const {
  return sizeof(std::uint32_t) * (order_.capacity() + ncand_.capacity() + block_index_.capacity()) +
         sizeof(std::uint64_t) * (block_id_.capacity() + w01_.capacity() + w23_.capacity());
}

CollisionStats NtcHardSphere::collide(ParticleStore& store, const CollisionContext& ctx) {
  if (!store.sorted()) throw Error("NtcHardSphere::collide: the store is not sorted by cell");
  if (store.num_cells() != vr_max_.size())
    throw Error("NtcHardSphere::collide: the store's cells are not the model's cells");
  CollisionStats stats;
  // Candidates per cell = N (N - 1) * coeff * v_r,max (PHYSICS.md §3.1).
  const double coeff = params_.collision_rate_scale * params_.n_eff * std::numbers::pi *
                       params_.diameter * params_.diameter * ctx.dt /
                       (2.0 * ctx.cells.cell_volume());
  double* __restrict vx = store.v(0);
  double* __restrict vy = store.v(1);
  double* __restrict vz = store.v(2);
  const std::size_t ncell = store.num_cells();
  // Cells a chunk at a time (64 of them, so the scratch stays a few kB):
  // first every cell's candidate count (and the remainder carried on), then
  // the Philox blocks of all the chunk's candidates in one vectorised call
  // (both blocks of every candidate: cheaper than a scalar call for the
  // accepted ones), then the pairs cell by cell.
  constexpr std::size_t kChunk = 64, kAhead = 4;
  if (ncand_.size() < kChunk) ncand_.resize(kChunk);
  for (std::size_t c0 = 0; c0 < ncell; c0 += kChunk) {
    const std::size_t c1 = std::min(ncell, c0 + kChunk);
    std::size_t blocks = 0;
    // Without branches (so it vectorises): a cell of 0 or 1 particles has
    // n (n - 1) = ±0, so its select is its remainder (< 1) and nothing changes.
    for (std::size_t c = c0; c < c1; ++c) {
      const double n = store.cell_count(c);
      const double select = n * (n - 1.0) * coeff * vr_max_[c] + remainder_[c];
      const auto ncand = static_cast<std::uint32_t>(select);
      remainder_[c] = select - ncand;
      ncand_[c - c0] = ncand;
    }
    for (std::size_t c = c0; c < c1; ++c) {
      const std::uint32_t ncand = ncand_[c - c0];
      if (ncand == 0) continue;
      if (block_id_.size() < blocks + 2 * ncand) {
        const std::size_t want = blocks + 2 * ncand + blocks / 2;
        for (auto* v : {&block_id_, &w01_, &w23_}) v->reserve(want);  // exactly, not doubled
        block_index_.reserve(want);
        block_id_.resize(want);
        block_index_.resize(want);
        w01_.resize(want);
        w23_.resize(want);
      }
      // Random numbers are keyed by the GLOBAL linear cell id of the particle
      // grid, so a cell collides the same way whichever rank owns it.
      const std::uint64_t cell_id = ctx.global_cell_id(c);
      for (std::uint32_t b = 0; b < 2 * ncand; ++b) {
        block_id_[blocks + b] = cell_id;
        block_index_[blocks + b] = b;
      }
      blocks += 2 * ncand;
    }
    ctx.rng.blocks(core::RngPurpose::kCollision, ctx.step, 0, block_id_.data(), block_index_.data(), blocks,
                   w01_.data(), w23_.data());
    const std::uint64_t* w01 = w01_.data();
    const std::uint64_t* w23 = w23_.data();
    for (std::size_t c = c0; c < c1; ++c) {
      if (c + kAhead < ncell) {
        // The velocities and ids of the cell kAhead on: the two random
        // particles a candidate touches per cell defeat the hardware
        // prefetcher (-0.8 ns per particle-step at 10^6).
        const std::uint32_t b = store.cell_begin(c + kAhead), e = store.cell_end(c + kAhead) - 1;
        __builtin_prefetch(vx + b, 1);
        __builtin_prefetch(vy + b, 1);
        __builtin_prefetch(vz + b, 1);
        __builtin_prefetch(std::as_const(store).id() + b);
        __builtin_prefetch(vx + e, 1);
        __builtin_prefetch(vy + e, 1);
        __builtin_prefetch(vz + e, 1);
        __builtin_prefetch(std::as_const(store).id() + e);
      }
      const std::uint32_t ncand = ncand_[c - c0];
      if (ncand == 0) continue;
      const std::uint32_t n = store.cell_count(c);
      if (order_.size() < n) order_.resize(2 * n);
      store.cell_id_order(c, order_.data());
      double vr_max = vr_max_[c];
      for (std::uint32_t k = 0; k < ncand; ++k, w01 += 2, w23 += 2) {
        // Candidate k: block 2k picks i and j (words 0, 1) and the acceptance
        // uniform (words 2-3); block 2k + 1 the direction (words 0-1, 2-3).
        const std::uint32_t ii = pick(static_cast<std::uint32_t>(w01[0]), n);
        std::uint32_t jj = pick(static_cast<std::uint32_t>(w01[0] >> 32), n - 1);
        jj += static_cast<std::uint32_t>(jj >= ii);
        const std::uint32_t i = order_[ii], j = order_[jj];
        // Accept with probability v_r / v_r,max, compared in squares: no square
        // root ahead of the (unpredictable) branch. The same outcome as
        // v_r < u v_r,max except within an ulp of the boundary; v_r,max is
        // raised exactly as with v_r (the sqrt only where it can be raised).
        const double gx = vx[i] - vx[j], gy = vy[i] - vy[j], gz = vz[i] - vz[j];
        const double vr2 = gx * gx + gy * gy + gz * gz;
        if (vr2 > vr_max * vr_max) [[unlikely]]
          vr_max = std::fmax(vr_max, std::sqrt(vr2));
        const double limit = open_uniform(w23[0]) * vr_max;
        if (vr2 < limit * limit) continue;
        const double cos_theta = 2.0 * open_uniform(w01[1]) - 1.0;
        double v1[3] = {vx[i], vy[i], vz[i]};
        double v2[3] = {vx[j], vy[j], vz[j]};
        scatter_isotropic(v1, v2, cos_theta, unit_circle_of_word(w23[1]));  // u_φ = open_uniform(w23[1])
        vx[i] = v1[0];
        vy[i] = v1[1];
        vz[i] = v1[2];
        vx[j] = v2[0];
        vy[j] = v2[1];
        vz[j] = v2[2];
        ++stats.collisions;
      }
      vr_max_[c] = vr_max;
      stats.candidates += ncand;
    }
  }
  return stats;
}

}  // namespace fluctus::particles
