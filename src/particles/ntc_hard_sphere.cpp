/// \file ntc_hard_sphere.cpp
/// \brief The NTC hard-sphere collision sweep.
#include "fluctus/particles/ntc_hard_sphere.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "fluctus/core/detail/rng_kernels.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "rank16_avx512.hpp"

namespace fluctus::particles {

namespace {

// Rng's open uniform of a 64-bit word, {1, 3, ..., 2^53 - 1} / 2^53 (the same
// value Rng::uniform gives for these bits), for F = double and U = uint64_t,
// or GCC vectors of them (the AVX-512 rounds): w >> 12 < 2^52 becomes a
// double exactly by its bits under the exponent of 2^52, less 2^52.
// (Written to `u`: a vector returned by a function without the AVX-512
// target would change the ABI.)
template <class F, class U>
[[gnu::always_inline]] inline void open_uniform_to(const U& w, F& u) {
  constexpr std::uint64_t kTwo52 = 0x4330000000000000;  // 2^52's bits
  u = ((__builtin_bit_cast(F, (w >> 12) | kTwo52) - 0x1p52) + 0.5) * 0x1p-52;
}
inline double open_uniform(std::uint64_t w) {
  double u;
  open_uniform_to(w, u);
  return u;
}

// Lemire's multiply-shift: a 32-bit word to an index in [0, n); the bias is
// below n / 2^32, negligible for the tens of particles in a cell.
inline std::uint32_t pick(std::uint32_t w, std::uint32_t n) {
  return static_cast<std::uint32_t>((std::uint64_t{w} * n) >> 32);
}

// The ranks ii != jj of a candidate's two particles among a cell's n, from
// the low and high words of its first random word.
inline void pick_pair(std::uint64_t w, std::uint32_t n, std::uint32_t& ii, std::uint32_t& jj) {
  ii = pick(static_cast<std::uint32_t>(w), n);
  jj = pick(static_cast<std::uint32_t>(w >> 32), n - 1);
  jj += static_cast<std::uint32_t>(jj >= ii);
}

#if defined(__x86_64__)
const bool kHaveAvx512 = core::detail::simd_isa_available(core::detail::SimdIsa::kAvx512);
// The all-lanes mask of the zero-masking forms: GCC 12's unmasked forms pass
// an undefined vector that -Wmaybe-uninitialized reports (as in core/rng.cpp).
constexpr __mmask8 kAll = 0xFF;

struct Rounds {
  // Round r's k-th candidate (k < len[r]), at start[r] + k: its slots i | j << 32,
  // its acceptance, cos θ and φ words, and its cell (local index). The lists
  // follow each other, with 8 entries to spare at the end. The pairs pass
  // fills them (and counts len from 0), the kernel reads them.
  std::uint64_t* pair;
  std::uint64_t* w_accept;
  std::uint64_t* w_theta;
  std::uint64_t* w_phi;
  std::uint32_t* cell;
  const std::uint32_t* start;
  std::uint32_t* len;
  std::uint32_t count;
};

// Eight doubles and eight unsigned 64-bit words as GCC vectors (their
// arithmetic is AVX-512's in the functions below).
using F64x8 = double __attribute__((vector_size(64)));
using U64x8 = std::uint64_t __attribute__((vector_size(64)));

// The new velocities of one component of pairs (i, j) in the lanes of
// `accept` (scatter_isotropic's last loop), written back.
[[gnu::target("avx512f,avx2")]] inline void scatter_component(__m512d a, __m512d b, __m512d h, __mmask8 accept,
                                                             __m256i i, __m256i j, double* v) {
  const __m512d half = _mm512_set1_pd(0.5);
  const __m512d cm = _mm512_mul_pd(half, _mm512_add_pd(a, b));
  const __m512d dh = _mm512_mul_pd(half, h);
  _mm512_mask_i32scatter_pd(v, accept, i, _mm512_add_pd(cm, dh), 8);
  _mm512_mask_i32scatter_pd(v, accept, j, _mm512_sub_pd(cm, dh), 8);
}

// The candidates of a chunk of cells, eight cells at a time: round r takes
// the r-th candidate of every cell that has more than r, so the lanes of a
// vector are different cells, hence different particles, and a cell's
// candidates still come in their order, each seeing the velocities and
// v_r,max its predecessors left. Every lane does the scalar loop's exactly
// rounded operations in the same order (no FMA contraction in this file), so
// the velocities, v_r,max and the counts are bitwise those of the scalar
// loop. The pairs pass lays the rounds out; vr is the chunk's v_r,max (by
// local cell). Returns the collisions.
[[gnu::target("avx512f,avx2")]] std::uint64_t collide_rounds_avx512(const Rounds& rounds, double* vr, double* vx,
                                                                   double* vy, double* vz) {
  std::uint64_t collisions = 0;
  const __m512d one = _mm512_set1_pd(1.0), zero = _mm512_setzero_pd();
  for (std::uint32_t r = 0; r < rounds.count; ++r) {
    const std::size_t at = rounds.start[r];
    for (std::uint32_t g = 0; g < rounds.len[r]; g += 8) {
      const std::uint32_t lanes = std::min<std::uint32_t>(8, rounds.len[r] - g);
      const auto valid = static_cast<__mmask8>((1u << lanes) - 1u);
      // (The loads may read the next round's first entries, or the 8 spare
      // ones past the last: those lanes are masked off.)
      const __m256i lc = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rounds.cell + at + g));
      const __m512i ij = _mm512_loadu_si512(rounds.pair + at + g);
      const __m256i i = _mm512_maskz_cvtepi64_epi32(kAll, ij);
      const __m256i j = _mm512_maskz_cvtepi64_epi32(kAll, _mm512_maskz_srli_epi64(kAll, ij, 32));
      const __m512i w_accept = _mm512_loadu_si512(rounds.w_accept + at + g);
      const __m512i w_theta = _mm512_loadu_si512(rounds.w_theta + at + g);
      const __m512i w_phi = _mm512_loadu_si512(rounds.w_phi + at + g);
      const __m512d xi = _mm512_mask_i32gather_pd(zero, valid, i, vx, 8);
      const __m512d yi = _mm512_mask_i32gather_pd(zero, valid, i, vy, 8);
      const __m512d zi = _mm512_mask_i32gather_pd(zero, valid, i, vz, 8);
      const __m512d xj = _mm512_mask_i32gather_pd(zero, valid, j, vx, 8);
      const __m512d yj = _mm512_mask_i32gather_pd(zero, valid, j, vy, 8);
      const __m512d zj = _mm512_mask_i32gather_pd(zero, valid, j, vz, 8);
      __m512d vmax = _mm512_mask_i32gather_pd(one, valid, lc, vr, 8);
      const __m512d gx = _mm512_sub_pd(xi, xj), gy = _mm512_sub_pd(yi, yj), gz = _mm512_sub_pd(zi, zj);
      const __m512d vr2 =
          _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(gx, gx), _mm512_mul_pd(gy, gy)), _mm512_mul_pd(gz, gz));
      const __m512d g_mag = _mm512_maskz_sqrt_pd(kAll, vr2);
      const __mmask8 raise = _mm512_cmp_pd_mask(vr2, _mm512_mul_pd(vmax, vmax), _CMP_GT_OQ);
      vmax = _mm512_mask_max_pd(vmax, raise, vmax, g_mag);
      _mm512_mask_i32scatter_pd(vr, valid, lc, vmax, 8);
      F64x8 u_accept, u_theta;
      open_uniform_to(U64x8(w_accept), u_accept);
      const __m512d limit = _mm512_mul_pd(u_accept, vmax);
      const __mmask8 accept =
          valid & static_cast<__mmask8>(~_mm512_cmp_pd_mask(vr2, _mm512_mul_pd(limit, limit), _CMP_LT_OQ));
      if (accept == 0) continue;
      collisions += static_cast<std::uint64_t>(__builtin_popcount(accept));
      // scatter_isotropic, lane by lane (its few lines again, in intrinsics:
      // the square roots and the select have no generic vector form).
      open_uniform_to(U64x8(w_theta), u_theta);
      const __m512d cos_theta = _mm512_sub_pd(_mm512_mul_pd(_mm512_set1_pd(2.0), u_theta), one);
      const __m512d s2 = _mm512_sub_pd(one, _mm512_mul_pd(cos_theta, cos_theta));
      const __m512d sin_theta = _mm512_maskz_sqrt_pd(kAll, _mm512_mask_mov_pd(zero, _mm512_cmp_pd_mask(s2, zero, _CMP_GT_OQ), s2));
      F64x8 cos_phi, sin_phi;
      detail::unit_circle_of_bits(U64x8(w_phi), cos_phi, sin_phi);
      const __m512d gs = _mm512_mul_pd(g_mag, sin_theta);
      const __m512d hx = _mm512_mul_pd(gs, cos_phi), hy = _mm512_mul_pd(gs, sin_phi),
                    hz = _mm512_mul_pd(g_mag, cos_theta);
      scatter_component(xi, xj, hx, accept, i, j, vx);
      scatter_component(yi, yj, hy, accept, i, j, vy);
      scatter_component(zi, zj, hz, accept, i, j, vz);
    }
  }
  return collisions;
}

// The rounds of a chunk's ncand[0, m): round r has as many candidates as
// the chunk has cells with more than r. A count of the cells by candidates
// (len[r]: exactly r + 1), summed from the last round down, gives the
// lengths, and their running sum the starts. Returns the rounds.
std::uint32_t size_rounds(const std::uint32_t* ncand, std::size_t m, std::vector<std::uint32_t>& len,
                          std::vector<std::uint32_t>& start) {
  std::uint32_t rounds = 0;
  for (std::size_t c = 0; c < m; ++c) rounds = std::max(rounds, ncand[c]);
  if (len.size() < rounds) {
    len.resize(rounds);
    start.resize(rounds);
  }
  std::fill_n(len.begin(), rounds, 0u);
  for (std::size_t c = 0; c < m; ++c)
    if (ncand[c] > 0) ++len[ncand[c] - 1];
  for (std::uint32_t r = rounds; r-- > 1;) len[r - 1] += len[r];
  std::uint32_t at = 0;
  for (std::uint32_t r = 0; r < rounds; ++r) {
    start[r] = at;
    at += len[r];
  }
  return rounds;
}

// The pairs pass of the vectorised sweep over cells [c0, c1): every
// candidate's two slots (the picks do not depend on the velocities) and its
// words, laid out by rounds. A cell of up to 16 ids below 2^32 picks its
// particles of rank ii and jj from the rank vector (rank16_low_words), with
// no list of its slots in id order; any other takes them from cell_id_order.
template <class Prefetch>
[[gnu::target("avx512f,avx2")]] void lay_out_rounds_avx512(const ParticleStore& store, std::size_t c0, std::size_t c1,
                                                          const std::uint32_t* ncand, const std::uint64_t* w01,
                                                          const std::uint64_t* w23, std::vector<std::uint32_t>& order,
                                                          const Rounds& out, const Prefetch& prefetch) {
  const bool low_words = store.ids_below_2_32();
  const std::uint64_t* ids = store.id();
  std::uint32_t q = 0;
  for (std::size_t c = c0; c < c1; ++c) {
    prefetch(c);
    const std::uint32_t nc = ncand[c - c0];
    if (nc == 0) continue;
    const std::uint32_t b = store.cell_begin(c), n = store.cell_count(c);
    const auto put = [&](std::uint32_t k, std::uint32_t i, std::uint32_t j) {
      const std::uint32_t at = out.start[k] + out.len[k]++;
      out.pair[at] = i | std::uint64_t{j} << 32;
      out.w_accept[at] = w23[2 * q];
      out.w_theta[at] = w01[2 * q + 1];
      out.w_phi[at] = w23[2 * q + 1];
      out.cell[at] = static_cast<std::uint32_t>(c - c0);
    };
    if (low_words && n <= 16) {
      const __m512i rank = detail::rank16_low_words(ids + b, n);
      for (std::uint32_t k = 0; k < nc; ++k, ++q) {
        std::uint32_t ii, jj;
        pick_pair(w01[2 * q], n, ii, jj);
        put(k, b + detail::lane_of_rank(rank, ii), b + detail::lane_of_rank(rank, jj));
      }
    } else {
      if (order.size() < n) order.resize(2 * n);
      store.cell_id_order(c, order.data());
      for (std::uint32_t k = 0; k < nc; ++k, ++q) {
        std::uint32_t ii, jj;
        pick_pair(w01[2 * q], n, ii, jj);
        put(k, order[ii], order[jj]);
      }
    }
  }
}
#endif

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

double NtcHardSphere::suggested_dt(double number_density, double k_B_T, double dt_over_tau) const {
  return hard_sphere_time_step(number_density, k_B_T, params_.mass, params_.diameter * params_.diameter,
                               dt_over_tau);
}

void NtcHardSphere::save(io::H5File& file, const std::string& group, const ParticleDomain& domain) const {
  // The cells this rank holds (none on an empty block, whose one placeholder cell is not saved).
  const std::size_t n = std::min(domain.num_local_cells(), vr_max_.size());
  std::vector<std::int64_t> ids(n);
  for (std::size_t c = 0; c < n; ++c) ids[c] = static_cast<std::int64_t>(domain.global_cell_id(c));
  file.write_gathered(group + "/cell_id", ids);
  const auto end = static_cast<std::ptrdiff_t>(n);
  file.write_gathered(group + "/vr_max", std::vector<double>(vr_max_.begin(), vr_max_.begin() + end));
  file.write_gathered(group + "/remainder", std::vector<double>(remainder_.begin(), remainder_.begin() + end));
}

void NtcHardSphere::remap_cells(const core::Grid& cells, const std::vector<std::int64_t>& from) {
  const auto n = static_cast<std::size_t>(cells.num_cells());
  if (from.size() > n) throw Error("NtcHardSphere::remap_cells: more sources than cells");
  std::vector<double> vr(n, params_.vr_max_init), rem(n, 0.0);
  for (std::size_t c = 0; c < from.size(); ++c)
    if (from[c] >= 0) {
      vr[c] = vr_max_.at(static_cast<std::size_t>(from[c]));
      rem[c] = remainder_.at(static_cast<std::size_t>(from[c]));
    }
  vr_max_ = std::move(vr);
  remainder_ = std::move(rem);
}

void NtcHardSphere::restore(const io::H5File& file, const std::string& group, const ParticleDomain& domain) {
  if (!file.exists(group + "/cell_id"))
    throw Error(ErrorKind::kConfig, file.path(), "cannot restart: the checkpoint has no collision-model state");
  const std::vector<std::int64_t> ids = file.read_vector_int(group + "/cell_id");
  const std::vector<double> vr = file.read_vector_double(group + "/vr_max");
  const std::vector<double> rem = file.read_vector_double(group + "/remainder");
  if (vr.size() != ids.size() || rem.size() != ids.size())
    throw Error(ErrorKind::kIo, file.path(), "collision-model arrays of different lengths in " + group);
  // Cells the checkpoint does not hold keep their state.
  for (std::size_t q = 0; q < ids.size(); ++q)
    if (const auto c = domain.local_cell_of(static_cast<std::uint64_t>(ids[q]))) {
      vr_max_[*c] = vr[q];
      remainder_[*c] = rem[q];
    }
}

std::size_t NtcHardSphere::scratch_bytes() const {
  return sizeof(std::uint32_t) *
             (order_.capacity() + ncand_.capacity() + block_index_.capacity() + round_len_.capacity() +
              round_start_.capacity() + round_cell_.capacity()) +
         sizeof(std::uint64_t) * (block_id_.capacity() + w01_.capacity() + w23_.capacity() + round_words_.capacity());
}

CollisionStats NtcHardSphere::collide(ParticleStore& store, const CollisionContext& ctx) {
  if (!store.sorted()) throw Error("NtcHardSphere::collide: the store is not sorted by cell");
  if (store.num_cells() != vr_max_.size())
    throw Error("NtcHardSphere::collide: the store's cells are not the model's cells");
  CollisionStats stats;
  // Candidates per cell = N (N - 1) * coeff * v_r,max (docs/theory.md §P3.1).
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
  // accepted ones), then the pairs: cell by cell, or, on a CPU with AVX-512,
  // laid out by rounds and tested eight cells at a time (the same states).
  constexpr std::size_t kChunk = 64, kAhead = 4;
  if (ncand_.size() < kChunk) ncand_.resize(kChunk);
  const double* scale = ctx.cuts != nullptr ? ctx.cuts->volume_scale : nullptr;
  const CutCells::Split* splits = ctx.cuts != nullptr ? ctx.cuts->splits : nullptr;
  const std::size_t num_splits = ctx.cuts != nullptr ? ctx.cuts->num_splits : 0;
  std::size_t next_split = 0;
  // A split cell keeps its remainder (its sides round their counts at random).
  split_remainder_.resize(num_splits);
  for (std::size_t k = 0; k < num_splits; ++k) {
    if (splits[k].cell >= ncell || (k > 0 && splits[k].cell <= splits[k - 1].cell))
      throw Error("NtcHardSphere::collide: split cells must be distinct local cells in increasing order");
    split_remainder_[k] = remainder_[splits[k].cell];
  }
  const double* split_remainder = split_remainder_.data();
  // The velocities and ids of a cell a few ahead: the two random particles a
  // candidate touches per cell defeat the hardware prefetcher (-0.8 ns per
  // particle-step at 10^6).
  const std::uint64_t* ids = std::as_const(store).id();
  const auto prefetch_cell = [&](std::size_t c) {
    const std::uint32_t b = store.cell_begin(c), e = store.cell_end(c) - 1;
    for (const std::uint32_t k : {b, e}) {
      __builtin_prefetch(vx + k, 1);
      __builtin_prefetch(vy + k, 1);
      __builtin_prefetch(vz + k, 1);
      __builtin_prefetch(ids + k);
    }
  };
#if defined(__x86_64__)
  // Eight cells' candidates at once where the CPU has AVX-512 (the same
  // states: collide_rounds_avx512); slots are 32-bit signed gather indices.
  const bool vector_rounds = vectorised_ && kHaveAvx512 && store.size() < (std::size_t{1} << 31);
#endif
  for (std::size_t c0 = 0; c0 < ncell; c0 += kChunk) {
    const std::size_t c1 = std::min(ncell, c0 + kChunk);
    std::size_t blocks = 0;
    // Without branches (so it vectorises): a cell of 0 or 1 particles has
    // n (n - 1) = ±0, so its select is its remainder (< 1) and nothing changes.
    if (scale == nullptr) {
      for (std::size_t c = c0; c < c1; ++c) {
        const double n = store.cell_count(c);
        const double select = n * (n - 1.0) * coeff * vr_max_[c] + remainder_[c];
        const auto ncand = static_cast<std::uint32_t>(select);
        remainder_[c] = select - ncand;
        ncand_[c - c0] = ncand;
      }
    } else {
      // Cut cells: the count in the free volume V_c / scale (the same
      // doubles as above in whole cells, where scale is 1).
      for (std::size_t c = c0; c < c1; ++c) {
        const double n = store.cell_count(c);
        const double select = n * (n - 1.0) * coeff * vr_max_[c] * scale[c] + remainder_[c];
        const auto ncand = static_cast<std::uint32_t>(select);
        remainder_[c] = select - ncand;
        ncand_[c - c0] = ncand;
      }
    }
    // Split cells collide side by side after the sweep (collide_split): none here.
    for (; next_split < num_splits && splits[next_split].cell < c1; ++next_split) {
      const std::size_t c = splits[next_split].cell;
      remainder_[c] = split_remainder[next_split];
      ncand_[c - c0] = 0;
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
#if defined(__x86_64__)
    if (vector_rounds) {
      // The rounds' sizes; the pairs pass (every candidate's two slots: the
      // picks do not depend on the velocities) fills their lists (round_len_
      // counted again from 0); then the rounds.
      const std::uint32_t rounds = size_rounds(ncand_.data(), c1 - c0, round_len_, round_start_);
      const std::size_t span = blocks / 2 + 8;  // the candidates, and 8 entries to spare
      std::fill_n(round_len_.begin(), rounds, 0u);
      if (round_cell_.size() < span) {
        round_cell_.reserve(span);  // exactly, not doubled
        round_cell_.resize(span);
        round_words_.reserve(4 * span);
        round_words_.resize(4 * span);
      }
      std::uint32_t* cell = round_cell_.data();
      std::uint64_t* pair = round_words_.data();
      std::uint64_t* w_accept = pair + span;
      std::uint64_t* w_theta = w_accept + span;
      std::uint64_t* w_phi = w_theta + span;
      const Rounds lists{pair, w_accept, w_theta, w_phi, cell, round_start_.data(), round_len_.data(), rounds};
      lay_out_rounds_avx512(store, c0, c1, ncand_.data(), w01, w23, order_, lists, [&](std::size_t c) {
        if (c + kAhead < ncell) prefetch_cell(c + kAhead);
      });
      stats.candidates += blocks / 2;
      stats.collisions += collide_rounds_avx512(lists, vr_max_.data() + c0, vx, vy, vz);
      continue;
    }
#endif
    for (std::size_t c = c0; c < c1; ++c) {
      if (c + kAhead < ncell) prefetch_cell(c + kAhead);
      const std::uint32_t ncand = ncand_[c - c0];
      if (ncand == 0) continue;
      const std::uint32_t n = store.cell_count(c);
      if (order_.size() < n) order_.resize(2 * n);
      store.cell_id_order(c, order_.data());
      double vr_max = vr_max_[c];
      for (std::uint32_t k = 0; k < ncand; ++k, w01 += 2, w23 += 2) {
        // Candidate k: block 2k picks i and j (words 0, 1) and the acceptance
        // uniform (words 2-3); block 2k + 1 the direction (words 0-1, 2-3).
        std::uint32_t ii, jj;
        pick_pair(w01[0], n, ii, jj);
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
  for (std::size_t k = 0; k < num_splits; ++k) collide_split(store, splits[k], ctx, coeff, stats);
  return stats;
}

void NtcHardSphere::collide_split(ParticleStore& store, const CutCells::Split& split, const CollisionContext& ctx,
                                  double coeff, CollisionStats& stats) {
  // Each side of the plane is a cell of its own (volume V_c / scale): its
  // particles in id order, N_s (N_s − 1) coeff v_r,max scale candidates
  // rounded at random (uniform (kCollision, cell, step, stage 3, side)),
  // candidate k from blocks 2k, 2k + 1 of stage 1 + side, as in a whole cell.
  const std::size_t c = split.cell;
  const std::uint32_t n = store.cell_count(c);
  if (n < 2) return;
  if (order_.size() < 2 * n) order_.resize(2 * n);
  store.cell_id_order(c, order_.data());
  std::uint32_t* side_lo = order_.data() + n;
  std::uint32_t n_lo = 0, n_hi = 0;
  const double* px = store.x(0);
  // Stable partition in id order: the low side to the front of the second
  // half, the high side to the front of the first (its entries already read).
  for (std::uint32_t k = 0; k < n; ++k) {
    const std::uint32_t i = order_[k];
    if (px[i] < split.plane_x) {
      side_lo[n_lo++] = i;
    } else {
      order_[n_hi++] = i;
    }
  }
  double* vx = store.v(0);
  double* vy = store.v(1);
  double* vz = store.v(2);
  const std::uint64_t cell_id = ctx.global_cell_id(c);
  double vr_max = vr_max_[c];
  for (int side = 0; side < 2; ++side) {
    const std::uint32_t ns = side == 0 ? n_lo : n_hi;
    const std::uint32_t* list = side == 0 ? side_lo : order_.data();
    if (ns < 2) continue;
    const double sc = side == 0 ? split.scale_lo : split.scale_hi;
    const double select = static_cast<double>(ns) * (ns - 1.0) * coeff * vr_max * sc;
    const double u = ctx.rng.uniform(core::RngPurpose::kCollision, cell_id, ctx.step, 3, static_cast<std::uint32_t>(side));
    const auto ncand = static_cast<std::uint32_t>(select) + static_cast<std::uint32_t>(u < select - std::floor(select));
    for (std::uint32_t k = 0; k < ncand; ++k) {
      const auto b0 = ctx.rng.block(core::RngPurpose::kCollision, cell_id, ctx.step, 1 + static_cast<std::uint32_t>(side), 2 * k);
      const auto b1 = ctx.rng.block(core::RngPurpose::kCollision, cell_id, ctx.step, 1 + static_cast<std::uint32_t>(side), 2 * k + 1);
      const std::uint64_t w0 = b0[0] | std::uint64_t{b0[1]} << 32, w2 = b0[2] | std::uint64_t{b0[3]} << 32;
      const std::uint64_t w1 = b1[0] | std::uint64_t{b1[1]} << 32, w3 = b1[2] | std::uint64_t{b1[3]} << 32;
      std::uint32_t ii, jj;
      pick_pair(w0, ns, ii, jj);
      const std::uint32_t i = list[ii], j = list[jj];
      const double gx = vx[i] - vx[j], gy = vy[i] - vy[j], gz = vz[i] - vz[j];
      const double vr2 = gx * gx + gy * gy + gz * gz;
      if (vr2 > vr_max * vr_max) vr_max = std::fmax(vr_max, std::sqrt(vr2));
      const double limit = open_uniform(w2) * vr_max;
      ++stats.candidates;
      if (vr2 < limit * limit) continue;
      double v1[3] = {vx[i], vy[i], vz[i]};
      double v2[3] = {vx[j], vy[j], vz[j]};
      scatter_isotropic(v1, v2, 2.0 * open_uniform(w1) - 1.0, unit_circle_of_word(w3));
      vx[i] = v1[0];
      vy[i] = v1[1];
      vz[i] = v1[2];
      vx[j] = v2[0];
      vy[j] = v2[1];
      vz[j] = v2[2];
      ++stats.collisions;
    }
  }
  vr_max_[c] = vr_max;
}

}  // namespace fluctus::particles
