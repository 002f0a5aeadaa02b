/// \file rank16_avx512.hpp
/// \brief Internal (not installed): the ranks of up to 16 ids below 2^32 in
/// one AVX-512 vector, shared by ParticleStore::cell_id_order and the NTC
/// sweep's vectorised pairs.
#pragma once

#if defined(__x86_64__)
#include <immintrin.h>

#include <cstdint>

namespace fluctus::particles::detail {

/// \brief Lane k (k < n <= 16) holds the rank of id[k] among id[0, n) by their
/// low 32-bit words (unique); lanes n..15 hold 0. A masked load reads nothing
/// past id[n - 1] and puts the ids straight into one vector (a pad written by
/// scalar stores and reloaded as a vector waits for the stores).
[[gnu::target("avx512f")]] inline __m512i rank16_low_words(const std::uint64_t* id, std::uint32_t n) {
  const auto valid = static_cast<__mmask16>((1u << n) - 1u);
  const __m512i lo = _mm512_maskz_loadu_epi64(static_cast<__mmask8>(valid & 0xFFu), id);
  const __m512i hi = _mm512_maskz_loadu_epi64(static_cast<__mmask8>(valid >> 8), id + 8);
  // The low 32-bit word of each of the 16 ids (little-endian: the even words).
  const __m512i keys = _mm512_permutex2var_epi32(
      lo, _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30), hi);
  const __m512i one = _mm512_set1_epi32(1);
  __m512i rank = _mm512_setzero_si512();
  for (std::uint32_t j = 0; j < n; ++j) {
    const __m512i bj = _mm512_set1_epi32(static_cast<int>(static_cast<std::uint32_t>(id[j])));
    rank = _mm512_mask_add_epi32(rank, _mm512_cmplt_epu32_mask(bj, keys), rank, one);  // +1 where id[j] is below
  }
  return _mm512_maskz_mov_epi32(valid, rank);
}

/// \brief The lane whose rank is r, of rank16_low_words' vector (r < n): the
/// lowest lane holding r (the lanes past n hold 0 too, but lie above rank 0's).
[[gnu::target("avx512f")]] inline std::uint32_t lane_of_rank(__m512i rank, std::uint32_t r) {
  return static_cast<std::uint32_t>(
      __builtin_ctz(_mm512_cmpeq_epi32_mask(rank, _mm512_set1_epi32(static_cast<int>(r)))));
}

}  // namespace fluctus::particles::detail
#endif
