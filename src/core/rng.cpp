/// \file rng.cpp
/// \brief Counter-based random numbers: Philox4x32-10 streams, open uniforms,
/// and a 128-layer ziggurat for normals, scalar and batched.
///
/// Why a hand-written batched Philox: Random123's r123::Philox4x32 works on one
/// counter at a time, so a field of draws is a chain of scalar 32x32->64
/// multiplies (~2 ns per word here). Laid out as structure of arrays, the
/// counters of a row of cells are independent lanes, and one vector multiply
/// (pmuludq) does 4 (AVX2) or 8 (AVX-512) of them. GCC 12 does not find that
/// on its own: written as plain uint64 loops it emulates full 64x64-bit
/// multiplies with shift/add chains and is slower than the scalar code, so
/// the vector kernels below use intrinsics, next to a portable kernel that is
/// Random123's scalar generator. All of them are integer-exact, and the floating-point steps after
/// them are exactly rounded IEEE operations (no libm, no FMA contraction: see
/// src/CMakeLists.txt), so every kernel and every machine gives bitwise the
/// same numbers; the unit tests check each kernel against the scalar path and
/// against r123::Philox4x32.
#include "fluctus/core/rng.hpp"

#include <Random123/philox.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <string>

#include "fluctus/core/detail/rng_kernels.hpp"
#include "fluctus/core/error.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#define FLUCTUS_RNG_X86 1
#include <immintrin.h>
#else
#define FLUCTUS_RNG_X86 0
#endif

namespace fluctus::core {

namespace detail {

namespace {

using u32 = std::uint32_t;
using u64 = std::uint64_t;

// Philox4x32 multipliers and Weyl key increments (Salmon et al. 2011), taken
// from Random123 so the vector kernels cannot drift from r123::Philox4x32.
constexpr u32 kM0 = PHILOX_M4x32_0;
constexpr u32 kM1 = PHILOX_M4x32_1;
constexpr u32 kW0 = PHILOX_W32_0;
constexpr u32 kW1 = PHILOX_W32_1;
constexpr int kRounds = 10;
constexpr u64 kLow32 = 0xFFFFFFFFu;

// Bit patterns of doubles used to build values from random bits.
constexpr u64 kOneBits = 0x3FF0000000000000u;   // 1.0
constexpr u64 kMantissa = 0x000FFFFFFFFFFFFFu;  // the 52 fraction bits

// ---------------------------------------------------------------------------
// Portable kernels (plain C++).

// Random123's own scalar generator, one counter at a time.
void philox_portable(u32 k0, u32 k1, const u32* c0, const u32* c1, const u32* c2, const u32* c3,
                     u64* w01, u64* w23, std::size_t n) {
  const r123::Philox4x32 philox;
  const r123::Philox4x32::key_type key = {{k0, k1}};
  for (std::size_t l = 0; l < n; ++l) {
    const r123::Philox4x32::ctr_type x = philox({{c0[l], c1[l], c2[l], c3[l]}}, key);
    w01[l] = u64{x[0]} | (u64{x[1]} << 32);
    w23[l] = u64{x[2]} | (u64{x[3]} << 32);
  }
}

// u = 2 U - 1 with U = (w >> 11) 2^-53, the ziggurat's signed uniform. Every
// step is exact (U has 53 bits; 2U - 1 is a multiple of 2^-52 in [-1, 1)).
inline double ziggurat_u(u64 w) { return 2.0 * (static_cast<double>(w >> 11) * 0x1p-53) - 1.0; }

// The uniform in (0, 1) of a 64-bit word: Random123's u01fixedpt_open_open_64_double,
// {1, 3, ..., 2^53 - 1} / 2^53, exact and symmetric about 1/2. (The 53-bit form
// ((w >> 11) + 0.5) 2^-53 cannot be rounded into an open interval: its top value
// rounds to 1.0.)
inline double open_uniform(u64 w) { return (static_cast<double>(w >> 12) + 0.5) * 0x1p-52; }

inline bool ziggurat_fast_scalar(const ZigguratTables& t, u64 w, double& out) {
  const unsigned layer = static_cast<unsigned>(w & 127u);
  const double u = ziggurat_u(w);
  out = u * t.x[layer];
  return std::fabs(u) < t.r[layer];
}

u64 ziggurat_portable(const ZigguratTables& t, const u64* w, std::size_t n, double* dst) {
  u64 rejected = 0;
  for (std::size_t l = 0; l < n; ++l)
    if (!ziggurat_fast_scalar(t, w[l], dst[l])) rejected |= u64{1} << l;
  return rejected;
}

// The same value as open_uniform, built from bits so it vectorises:
// 1 + (w >> 12) 2^-52 in [1, 2), minus (1 - 2^-53); exact.
[[gnu::always_inline]] inline void uniform_body(const u64* __restrict w, std::size_t n,
                                                double* __restrict dst) {
  for (std::size_t l = 0; l < n; ++l)
    dst[l] = std::bit_cast<double>((w[l] >> 12) | kOneBits) - (1.0 - 0x1p-53);
}

void uniform_portable(const u64* w, std::size_t n, double* dst) { uniform_body(w, n, dst); }

#if FLUCTUS_RNG_X86
// ---------------------------------------------------------------------------
// AVX2 kernels. Each 64-bit lane holds one 32-bit Philox word in its low half;
// the high halves carry junk that pmuludq ignores and the final packing drops,
// which saves masking in the rounds.

[[gnu::target("avx2"), gnu::always_inline]] inline __m256i load_avx2(const u32* p) {
  return _mm256_cvtepu32_epi64(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
}
// The two 32-bit words in the low halves of lo and hi as one 64-bit word, lo | hi << 32.
[[gnu::target("avx2"), gnu::always_inline]] inline __m256i pack_avx2(__m256i lo, __m256i hi) {
  return _mm256_or_si256(_mm256_and_si256(lo, _mm256_set1_epi64x(static_cast<long long>(kLow32))),
                         _mm256_slli_epi64(hi, 32));
}

[[gnu::target("avx2")]] void philox_avx2(u32 k0, u32 k1, const u32* c0, const u32* c1,
                                         const u32* c2, const u32* c3, u64* w01, u64* w23,
                                         std::size_t n) {
  __m256i ka[kRounds], kb[kRounds];
  for (int r = 0; r < kRounds; ++r) {
    ka[r] = _mm256_set1_epi64x(static_cast<long long>(static_cast<u32>(k0 + u32(r) * kW0)));
    kb[r] = _mm256_set1_epi64x(static_cast<long long>(static_cast<u32>(k1 + u32(r) * kW1)));
  }
  const __m256i m0 = _mm256_set1_epi64x(kM0), m1 = _mm256_set1_epi64x(kM1);
  // Two independent groups of 4 lanes per iteration hide the multiply latency.
  for (std::size_t l = 0; l + 8 <= n; l += 8) {
    __m256i a0 = load_avx2(c0 + l), a1 = load_avx2(c1 + l);
    __m256i a2 = load_avx2(c2 + l), a3 = load_avx2(c3 + l);
    __m256i b0 = load_avx2(c0 + l + 4), b1 = load_avx2(c1 + l + 4);
    __m256i b2 = load_avx2(c2 + l + 4), b3 = load_avx2(c3 + l + 4);
    // One Philox round (Salmon et al. 2011, as r123's _philox4x32round):
    // (x0, x1, x2, x3) <- (hi(M1 x2) ^ x1 ^ k0, lo(M1 x2), hi(M0 x0) ^ x3 ^ k1, lo(M0 x0)),
    // with the key bumped by (W0, W1) each round. x1 ^ k is off the multiply's path.
#pragma GCC unroll 10
    for (int r = 0; r < kRounds; ++r) {
      const __m256i pa0 = _mm256_mul_epu32(a0, m0), pa1 = _mm256_mul_epu32(a2, m1);
      const __m256i pb0 = _mm256_mul_epu32(b0, m0), pb1 = _mm256_mul_epu32(b2, m1);
      a0 = _mm256_xor_si256(_mm256_srli_epi64(pa1, 32), _mm256_xor_si256(a1, ka[r]));
      a2 = _mm256_xor_si256(_mm256_srli_epi64(pa0, 32), _mm256_xor_si256(a3, kb[r]));
      a1 = pa1;
      a3 = pa0;
      b0 = _mm256_xor_si256(_mm256_srli_epi64(pb1, 32), _mm256_xor_si256(b1, ka[r]));
      b2 = _mm256_xor_si256(_mm256_srli_epi64(pb0, 32), _mm256_xor_si256(b3, kb[r]));
      b1 = pb1;
      b3 = pb0;
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(w01 + l), pack_avx2(a0, a1));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(w23 + l), pack_avx2(a2, a3));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(w01 + l + 4), pack_avx2(b0, b1));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(w23 + l + 4), pack_avx2(b2, b3));
  }
}

[[gnu::target("avx2")]] u64 ziggurat_avx2(const ZigguratTables& t, const u64* w, std::size_t n,
                                          double* dst) {
  const __m256i layer_mask = _mm256_set1_epi64x(127);
  const __m256i mantissa = _mm256_set1_epi64x(static_cast<long long>(kMantissa));
  const __m256i one_bits = _mm256_set1_epi64x(static_cast<long long>(kOneBits));
  const __m256d one = _mm256_set1_pd(1.0), two = _mm256_set1_pd(2.0);
  const __m256d abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7FFFFFFFFFFFFFFF));
  u64 rejected = 0;
  std::size_t l = 0;
  for (; l + 4 <= n; l += 4) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + l));
    const __m256i layer = _mm256_and_si256(v, layer_mask);
    const __m256d x = _mm256_i64gather_pd(t.x, layer, 8);
    const __m256d r = _mm256_i64gather_pd(t.r, layer, 8);
    // u = 2 (w >> 11) 2^-53 - 1, exactly: bits 11..62 of w as the fraction of a
    // double in [1, 2), minus 1 if bit 63 is set, else minus 2.
    const __m256d f = _mm256_castsi256_pd(
        _mm256_or_si256(_mm256_and_si256(_mm256_srli_epi64(v, 11), mantissa), one_bits));
    const __m256d u = _mm256_sub_pd(f, _mm256_blendv_pd(two, one, _mm256_castsi256_pd(v)));
    _mm256_storeu_pd(dst + l, _mm256_mul_pd(u, x));
    const int accept = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_and_pd(u, abs_mask), r, _CMP_LT_OQ));
    rejected |= u64(~accept & 0xF) << l;
  }
  for (; l < n; ++l)
    if (!ziggurat_fast_scalar(t, w[l], dst[l])) rejected |= u64{1} << l;
  return rejected;
}

[[gnu::target("avx2")]] void uniform_avx2(const u64* w, std::size_t n, double* dst) {
  uniform_body(w, n, dst);
}

// ---------------------------------------------------------------------------
// AVX-512F kernels: the same with 8 lanes per register and a three-way xor.
// The zero-masked forms with a full mask are the plain instructions; they are
// used because GCC 12's unmasked ones trip -Wmaybe-uninitialized (GCC PR 105593).
constexpr __mmask8 kAll = 0xFF;

[[gnu::target("avx512f"), gnu::always_inline]] inline __m512i load_avx512(const u32* p) {
  return _mm512_maskz_cvtepu32_epi64(kAll, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
}
[[gnu::target("avx512f"), gnu::always_inline]] inline __m512i pack_avx512(__m512i lo, __m512i hi) {
  return _mm512_or_si512(_mm512_and_si512(lo, _mm512_set1_epi64(static_cast<long long>(kLow32))),
                         _mm512_maskz_slli_epi64(kAll, hi, 32));
}

[[gnu::target("avx512f")]] void philox_avx512(u32 k0, u32 k1, const u32* c0, const u32* c1,
                                              const u32* c2, const u32* c3, u64* w01, u64* w23,
                                              std::size_t n) {
  __m512i ka[kRounds], kb[kRounds];
  for (int r = 0; r < kRounds; ++r) {
    ka[r] = _mm512_set1_epi64(static_cast<long long>(static_cast<u32>(k0 + u32(r) * kW0)));
    kb[r] = _mm512_set1_epi64(static_cast<long long>(static_cast<u32>(k1 + u32(r) * kW1)));
  }
  const __m512i m0 = _mm512_set1_epi64(kM0), m1 = _mm512_set1_epi64(kM1);
  constexpr int kXor3 = 0x96;  // ternary-logic truth table of a ^ b ^ c
  for (std::size_t l = 0; l + 16 <= n; l += 16) {
    __m512i a0 = load_avx512(c0 + l), a1 = load_avx512(c1 + l);
    __m512i a2 = load_avx512(c2 + l), a3 = load_avx512(c3 + l);
    __m512i b0 = load_avx512(c0 + l + 8), b1 = load_avx512(c1 + l + 8);
    __m512i b2 = load_avx512(c2 + l + 8), b3 = load_avx512(c3 + l + 8);
#pragma GCC unroll 10
    for (int r = 0; r < kRounds; ++r) {
      const __m512i pa0 = _mm512_maskz_mul_epu32(kAll, a0, m0);
      const __m512i pa1 = _mm512_maskz_mul_epu32(kAll, a2, m1);
      const __m512i pb0 = _mm512_maskz_mul_epu32(kAll, b0, m0);
      const __m512i pb1 = _mm512_maskz_mul_epu32(kAll, b2, m1);
      a0 = _mm512_ternarylogic_epi64(_mm512_maskz_srli_epi64(kAll, pa1, 32), a1, ka[r], kXor3);
      a2 = _mm512_ternarylogic_epi64(_mm512_maskz_srli_epi64(kAll, pa0, 32), a3, kb[r], kXor3);
      a1 = pa1;
      a3 = pa0;
      b0 = _mm512_ternarylogic_epi64(_mm512_maskz_srli_epi64(kAll, pb1, 32), b1, ka[r], kXor3);
      b2 = _mm512_ternarylogic_epi64(_mm512_maskz_srli_epi64(kAll, pb0, 32), b3, kb[r], kXor3);
      b1 = pb1;
      b3 = pb0;
    }
    _mm512_storeu_si512(w01 + l, pack_avx512(a0, a1));
    _mm512_storeu_si512(w23 + l, pack_avx512(a2, a3));
    _mm512_storeu_si512(w01 + l + 8, pack_avx512(b0, b1));
    _mm512_storeu_si512(w23 + l + 8, pack_avx512(b2, b3));
  }
}

[[gnu::target("avx512f")]] u64 ziggurat_avx512(const ZigguratTables& t, const u64* w,
                                               std::size_t n, double* dst) {
  const __m512i layer_mask = _mm512_set1_epi64(127);
  const __m512i mantissa = _mm512_set1_epi64(static_cast<long long>(kMantissa));
  const __m512i one_bits = _mm512_set1_epi64(static_cast<long long>(kOneBits));
  const __m512i sign_bit = _mm512_set1_epi64(static_cast<long long>(0x8000000000000000u));
  const __m512d one = _mm512_set1_pd(1.0), two = _mm512_set1_pd(2.0);
  u64 rejected = 0;
  std::size_t l = 0;
  for (; l + 8 <= n; l += 8) {
    const __m512i v = _mm512_loadu_si512(w + l);
    const __m512i layer = _mm512_and_si512(v, layer_mask);
    const __m512d x = _mm512_mask_i64gather_pd(_mm512_setzero_pd(), kAll, layer, t.x, 8);
    const __m512d r = _mm512_mask_i64gather_pd(_mm512_setzero_pd(), kAll, layer, t.r, 8);
    const __m512i fraction = _mm512_and_si512(_mm512_maskz_srli_epi64(kAll, v, 11), mantissa);
    const __m512d f = _mm512_castsi512_pd(_mm512_or_si512(fraction, one_bits));
    const __m512d u =
        _mm512_sub_pd(f, _mm512_mask_blend_pd(_mm512_test_epi64_mask(v, sign_bit), two, one));
    _mm512_storeu_pd(dst + l, _mm512_mul_pd(u, x));
    const __mmask8 accept = _mm512_cmp_pd_mask(_mm512_abs_pd(u), r, _CMP_LT_OQ);
    rejected |= u64(static_cast<u32>(~accept) & 0xFFu) << l;
  }
  for (; l < n; ++l)
    if (!ziggurat_fast_scalar(t, w[l], dst[l])) rejected |= u64{1} << l;
  return rejected;
}

[[gnu::target("avx512f")]] void uniform_avx512(const u64* w, std::size_t n, double* dst) {
  uniform_body(w, n, dst);
}
#endif  // FLUCTUS_RNG_X86

// ---------------------------------------------------------------------------
// Dispatch.

// The vector Philox kernels work on whole groups of this many counters.
constexpr std::size_t kPhiloxGroup = 16;

SimdIsa detect_isa() {
#if FLUCTUS_RNG_X86
  __builtin_cpu_init();
  // __builtin_cpu_supports also checks that the OS saves the wide registers.
  if (__builtin_cpu_supports("avx512f")) return SimdIsa::kAvx512;
  if (__builtin_cpu_supports("avx2")) return SimdIsa::kAvx2;
#endif
  return SimdIsa::kPortable;
}

SimdIsa best_isa() {
  static const SimdIsa best = detect_isa();
  return best;
}

std::atomic<int>& isa_slot() {
  static std::atomic<int> slot{static_cast<int>(best_isa())};
  return slot;
}

// n must be a multiple of kPhiloxGroup.
void philox_groups(SimdIsa isa, u32 k0, u32 k1, const u32* c0, const u32* c1, const u32* c2,
                   const u32* c3, u64* w01, u64* w23, std::size_t n) {
  switch (isa) {
#if FLUCTUS_RNG_X86
    case SimdIsa::kAvx512:
      philox_avx512(k0, k1, c0, c1, c2, c3, w01, w23, n);
      return;
    case SimdIsa::kAvx2:
      philox_avx2(k0, k1, c0, c1, c2, c3, w01, w23, n);
      return;
#endif
    default:
      philox_portable(k0, k1, c0, c1, c2, c3, w01, w23, n);
  }
}

}  // namespace

bool simd_isa_available(SimdIsa isa) {
  return static_cast<int>(isa) >= 0 && static_cast<int>(isa) <= static_cast<int>(best_isa());
}

SimdIsa simd_isa() { return static_cast<SimdIsa>(isa_slot().load(std::memory_order_relaxed)); }

void set_simd_isa(SimdIsa isa) {
  if (!simd_isa_available(isa))
    throw Error(ErrorKind::kRuntime, "Rng",
                std::string("instruction set ") + simd_isa_name(isa) + " is not available here");
  isa_slot().store(static_cast<int>(isa), std::memory_order_relaxed);
}

const char* simd_isa_name(SimdIsa isa) {
  switch (isa) {
    case SimdIsa::kPortable:
      return "portable";
    case SimdIsa::kAvx2:
      return "avx2";
    case SimdIsa::kAvx512:
      return "avx512";
  }
  return "unknown";
}

void philox4x32_10_batch(SimdIsa isa, std::uint32_t k0, std::uint32_t k1, const std::uint32_t* c0,
                         const std::uint32_t* c1, const std::uint32_t* c2, const std::uint32_t* c3,
                         std::uint64_t* w01, std::uint64_t* w23, std::size_t n) {
  const std::size_t bulk = n - n % kPhiloxGroup;
  philox_groups(isa, k0, k1, c0, c1, c2, c3, w01, w23, bulk);
  if (bulk == n) return;
  // The last partial group, padded with zero counters.
  u32 t[4][kPhiloxGroup] = {};
  u64 o01[kPhiloxGroup], o23[kPhiloxGroup];
  const std::size_t rest = n - bulk;
  std::copy_n(c0 + bulk, rest, t[0]);
  std::copy_n(c1 + bulk, rest, t[1]);
  std::copy_n(c2 + bulk, rest, t[2]);
  std::copy_n(c3 + bulk, rest, t[3]);
  philox_groups(isa, k0, k1, t[0], t[1], t[2], t[3], o01, o23, kPhiloxGroup);
  std::copy_n(o01, rest, w01 + bulk);
  std::copy_n(o23, rest, w23 + bulk);
}

std::uint64_t ziggurat_fast_pass(SimdIsa isa, const std::uint64_t* w, std::size_t n, double* dst) {
  const ZigguratTables& t = ziggurat_tables();
  switch (isa) {
#if FLUCTUS_RNG_X86
    case SimdIsa::kAvx512:
      return ziggurat_avx512(t, w, n, dst);
    case SimdIsa::kAvx2:
      return ziggurat_avx2(t, w, n, dst);
#endif
    default:
      return ziggurat_portable(t, w, n, dst);
  }
}

void uniform_pass(SimdIsa isa, const std::uint64_t* w, std::size_t n, double* dst) {
  switch (isa) {
#if FLUCTUS_RNG_X86
    case SimdIsa::kAvx512:
      uniform_avx512(w, n, dst);
      return;
    case SimdIsa::kAvx2:
      uniform_avx2(w, n, dst);
      return;
#endif
    default:
      uniform_portable(w, n, dst);
  }
}

// ---------------------------------------------------------------------------
// Machine-independent exp and log. The ziggurat tables, its wedge test and its
// tail all need them, and libm's differ between machines (glibc alone picks an
// FMA or a non-FMA code path at run time) in the last bit, which would make
// normals machine-dependent. These use only exactly rounded IEEE operations.

namespace {
// ln 2 split so that k * kLn2Hi is exact for |k| < 2^20 (Cody & Waite 1980;
// the split of fdlibm's e_exp.c).
constexpr double kLn2Hi = 6.93147180369123816490e-01;
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kInvLn2 = 1.44269504088896338700e+00;
constexpr double kSqrt2 = 1.41421356237309514547;

// Inline so the ziggurat's batched wedge tests can overlap several of them.
[[gnu::always_inline]] inline double exp_kernel(double x) {
  // x = k ln2 + r with k = x / ln2 rounded to nearest (adding and removing
  // 1.5 * 2^52 rounds exactly, without a branch), |r| <= ln2 / 2; exp(x) = 2^k exp(r).
  constexpr double kRound = 0x1.8p52;
  const double k = (x * kInvLn2 + kRound) - kRound;
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;
  // Taylor series of exp(r) to r^13 / 13! (truncation < 5e-18 relative), in
  // Estrin's form: the slow path of the ziggurat waits on this, and Estrin's
  // tree is half as deep as Horner's chain.
  constexpr double c[14] = {1.0,
                            1.0,
                            1.0 / 2.0,
                            1.0 / 6.0,
                            1.0 / 24.0,
                            1.0 / 120.0,
                            1.0 / 720.0,
                            1.0 / 5040.0,
                            1.0 / 40320.0,
                            1.0 / 362880.0,
                            1.0 / 3628800.0,
                            1.0 / 39916800.0,
                            1.0 / 479001600.0,
                            1.0 / 6227020800.0};
  const double r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;
  const double p01 = c[0] + c[1] * r, p23 = c[2] + c[3] * r, p45 = c[4] + c[5] * r,
               p67 = c[6] + c[7] * r, p89 = c[8] + c[9] * r, p1011 = c[10] + c[11] * r,
               p1213 = c[12] + c[13] * r;
  const double q0 = p01 + p23 * r2, q1 = p45 + p67 * r2, q2 = p89 + p1011 * r2;
  const double s0 = q0 + q1 * r4, s1 = q2 + p1213 * r4;
  const double p = s0 + s1 * r8;
  const auto e = static_cast<long long>(k);
  if (e < -1022) [[unlikely]]  // 2^k is subnormal: scale in two steps
    return p * 0x1p-1022 * std::bit_cast<double>(static_cast<u64>(e + 2045) << 52);
  return p * std::bit_cast<double>(static_cast<u64>(e + 1023) << 52);
}
}  // namespace

double portable_exp(double x) { return exp_kernel(x); }

double portable_log(double x) {
  // x = 2^e m with m in [sqrt(1/2), sqrt(2)); log m = 2 atanh(s), s = (m - 1)/(m + 1).
  const u64 bits = std::bit_cast<u64>(x);
  auto e = static_cast<int>((bits >> 52) & 0x7FF) - 1023;
  double m = std::bit_cast<double>((bits & kMantissa) | kOneBits);
  if (m > kSqrt2) {
    m *= 0.5;
    ++e;
  }
  const double s = (m - 1.0) / (m + 1.0);  // m - 1 is exact (Sterbenz)
  const double z = s * s;                   // z <= 0.0295
  // 2 atanh(s) = 2 s (1 + z/3 + z^2/5 + ...), to z^10/21 (truncation < 1e-18 relative).
  double p = 1.0 / 21.0;
  for (int j = 9; j >= 0; --j) p = p * z + 1.0 / (2 * j + 1);
  const double log_m = 2.0 * s * p;
  const double de = e;
  return de * kLn2Hi + (de * kLn2Lo + log_m);
}

const ZigguratTables& ziggurat_tables() {
  // Doornik (2005), zigNorInit: layers of equal area V under f(x) = exp(-x^2/2),
  // from the base (layer 0: the rectangle [0, R] x [0, f(R)] plus the tail
  // beyond R) to the top (layer 127, ending at x = 0).
  static const ZigguratTables tables = [] {
    constexpr double kR = ZigguratTables::kR;
    constexpr double kV = ZigguratTables::kV;
    ZigguratTables z{};
    double f = portable_exp(-0.5 * kR * kR);
    z.x[0] = kV / f;
    z.x[1] = kR;
    for (int i = 2; i < ZigguratTables::kLayers; ++i) {
      // Layer i - 1 spans heights [f(x[i-1]), f(x[i])] over width x[i-1] with area V.
      z.x[i] = std::sqrt(-2.0 * portable_log(kV / z.x[i - 1] + f));
      f = portable_exp(-0.5 * z.x[i] * z.x[i]);
    }
    z.x[ZigguratTables::kLayers] = 0.0;
    for (int i = 0; i < ZigguratTables::kLayers; ++i) z.r[i] = z.x[i + 1] / z.x[i];
    for (int i = 0; i <= ZigguratTables::kLayers; ++i)
      z.f[i] = portable_exp(-0.5 * z.x[i] * z.x[i]);
    return z;
  }();
  return tables;
}

}  // namespace detail

namespace {

using detail::SimdIsa;
using detail::ZigguratTables;
using u32 = std::uint32_t;
using u64 = std::uint64_t;

constexpr u32 kStageLimit = 256;      // stages fit in 8 key bits
constexpr u32 kIndexLimit = 1u << 31;  // draws per stream
constexpr u32 kRetryLimit = 256;      // ziggurat retry iterations fit in 8 key bits

void check_stage(u32 stage, const char* where) {
  if (stage >= kStageLimit)
    throw Error(ErrorKind::kRuntime, where,
                "stage " + std::to_string(stage) + " is out of range (must be < 256)");
}

void check_index(u64 index, const char* what, const char* where) {
  if (index >= kIndexLimit)
    throw Error(ErrorKind::kRuntime, where,
                std::string(what) + " " + std::to_string(index) +
                    " is out of range (must be < 2^31)");
}

// key[1]: purpose in bits 16..31, ziggurat retry iteration in 8..15 (0 for the
// main draws), stage in 0..7.
constexpr u32 key_high(RngPurpose purpose, u32 retry, u32 stage) {
  return (static_cast<u32>(purpose) << 16) | (retry << 8) | stage;
}

std::array<u32, 4> philox(u32 k0, u32 k1, u32 c0, u64 id, u32 step) {
  const r123::Philox4x32 generator;
  const r123::Philox4x32::ctr_type ctr = {
      {c0, static_cast<u32>(id), static_cast<u32>(id >> 32), step}};
  const r123::Philox4x32::key_type key = {{k0, k1}};
  const r123::Philox4x32::ctr_type out = generator(ctr, key);
  return {out[0], out[1], out[2], out[3]};
}

// The 64-bit word of draw `index`: block index / 2, words 2 (index % 2) and 2 (index % 2) + 1.
u64 draw_word(u32 k0, u32 k1, u64 id, u32 step, u32 index) {
  const std::array<u32, 4> b = philox(k0, k1, index / 2, id, step);
  const unsigned half = 2 * (index % 2);
  return u64{b[half]} | (u64{b[half + 1]} << 32);
}

// Fresh 64-bit words for the ziggurat's slow path of draw m: retry iteration
// t = 1, 2, ... is the block of key {seed, key_high(purpose, t, stage)} at
// counter {m, id_lo, id_hi, step}, two words per block, used in order.
class RetryStream {
 public:
  RetryStream(u32 seed, u32 key_base, u64 id, u32 step, u32 m)
      : seed_(seed), key_base_(key_base), id_(id), step_(step), m_(m) {}
  /// With block t = 1 already computed (by the batched kernel): words w01, w23.
  RetryStream(u32 seed, u32 key_base, u64 id, u32 step, u32 m, u64 w01, u64 w23)
      : seed_(seed), key_base_(key_base), id_(id), step_(step), m_(m), retry_(1), words_{w01, w23},
        used_(0) {}

  u64 next() {
    if (used_ == 2) refill();
    return words_[used_++];
  }

 private:
  [[gnu::noinline]] void refill() {
    ++retry_;
    if (retry_ >= kRetryLimit)
      throw Error(ErrorKind::kNumerical, "Rng::normal",
                  "ziggurat rejected 255 retry blocks in a row (id " + std::to_string(id_) +
                      ", index " + std::to_string(m_) + ")");
    const std::array<u32, 4> b = philox(seed_, key_base_ | (retry_ << 8), m_, id_, step_);
    words_[0] = u64{b[0]} | (u64{b[1]} << 32);
    words_[1] = u64{b[2]} | (u64{b[3]} << 32);
    used_ = 0;
  }

  u32 seed_, key_base_;
  u64 id_;
  u32 step_, m_;
  u32 retry_ = 0;
  u64 words_[2] = {0, 0};
  int used_ = 2;
};

// Where a draw that fails the ziggurat's fast test lives, for its slow path.
struct DrawContext {
  const ZigguratTables* tables;
  u32 seed;
  u32 key_base;  // key_high(purpose, 0, stage)
  u32 step;
};

// Marsaglia (1964) tail beyond R: x = -log(U1) / R, y = -log(U2), accept if 2y > x^2.
double ziggurat_tail(RetryStream& more, bool negative) {
  constexpr double kR = ZigguratTables::kR;
  for (;;) {
    const double x = -detail::portable_log(detail::open_uniform(more.next())) / kR;
    const double y = -detail::portable_log(detail::open_uniform(more.next()));
    if (2.0 * y > x * x) return negative ? -(kR + x) : kR + x;
  }
}

// The ziggurat after the fast test of word w failed (Doornik 2005, DRanNormalZig):
// the tail for layer 0, else the wedge test, and a fresh attempt if that rejects.
double normal_slow(const ZigguratTables& t, RetryStream& more, u64 w) {
  for (;;) {
    const unsigned layer = static_cast<unsigned>(w & 127u);
    const double u = detail::ziggurat_u(w);
    if (std::fabs(u) < t.r[layer]) return u * t.x[layer];
    if (layer == 0) return ziggurat_tail(more, u < 0.0);
    // Wedge of layer i: a point of height uniform in [f(x[i]), f(x[i+1])] lies
    // under the curve. (Doornik's test divided through by f(x).)
    const double x = u * t.x[layer];
    const double y = t.f[layer] + detail::open_uniform(more.next()) * (t.f[layer + 1] - t.f[layer]);
    if (y < detail::exp_kernel(-0.5 * x * x)) return x;
    w = more.next();
  }
}

// Scratch space of one fill pass: kChunk counters, their words and values.
constexpr std::size_t kChunk = 64;  // <= 64: the rejection masks are 64-bit
static_assert(kChunk % 16 == 0 && kChunk <= 64);
constexpr std::size_t round_up16(std::size_t n) { return (n + 15) / 16 * 16; }

struct Workspace {
  alignas(64) u32 c[4][kChunk];
  alignas(64) u64 w[2][kChunk];
  alignas(64) double v[2][kChunk];
};

// Draws rejected by the fast pass, waiting for their slow path. Their first
// retry blocks (all under one key) go through the batched Philox together, so
// the slow path rarely waits on a scalar Philox.
class PendingDraws {
 public:
  PendingDraws(SimdIsa isa, const DrawContext& ctx) : isa_(isa), ctx_(ctx) {}
  PendingDraws(const PendingDraws&) = delete;
  PendingDraws& operator=(const PendingDraws&) = delete;

  void add(u64 id, u32 m, u64 w, double* dst) {
    if (n_ == kChunk) flush();
    c_[0][n_] = m;
    c_[1][n_] = static_cast<u32>(id);
    c_[2][n_] = static_cast<u32>(id >> 32);
    c_[3][n_] = ctx_.step;
    w_[n_] = w;
    dst_[n_] = dst;
    ++n_;
  }

  /// Writes every pending draw to its destination.
  void flush() {
    if (n_ == 0) return;
    const std::size_t padded = round_up16(n_);
    for (std::size_t j = n_; j < padded; ++j) c_[0][j] = c_[1][j] = c_[2][j] = c_[3][j] = 0;
    detail::philox_groups(isa_, ctx_.seed, ctx_.key_base | (1u << 8), c_[0], c_[1], c_[2], c_[3],
                          r_[0], r_[1], padded);
    // Most pending draws end at the first wedge test, on the first retry word.
    // Do those tests for all of them in a branch-free pass, so that their exps
    // overlap; the values are exactly what normal_slow computes for them.
    const ZigguratTables& t = *ctx_.tables;
    for (std::size_t j = 0; j < n_; ++j) {
      const unsigned layer = static_cast<unsigned>(w_[j] & 127u);
      const double x = detail::ziggurat_u(w_[j]) * t.x[layer];
      const double y =
          t.f[layer] + detail::open_uniform(r_[0][j]) * (t.f[layer + 1] - t.f[layer]);
      value_[j] = x;
      done_[j] = (layer != 0) & (y < detail::exp_kernel(-0.5 * x * x));
    }
    // The rest (tails, and wedge rejections that start over) take the slow path.
    for (std::size_t j = 0; j < n_; ++j) {
      if (done_[j]) {
        *dst_[j] = value_[j];
        continue;
      }
      const u64 id = u64{c_[1][j]} | (u64{c_[2][j]} << 32);
      RetryStream more(ctx_.seed, ctx_.key_base, id, ctx_.step, c_[0][j], r_[0][j], r_[1][j]);
      *dst_[j] = normal_slow(t, more, w_[j]);
    }
    n_ = 0;
  }

 private:
  SimdIsa isa_;
  DrawContext ctx_;
  std::size_t n_ = 0;
  alignas(64) u32 c_[4][kChunk];
  alignas(64) u64 r_[2][kChunk];
  u64 w_[kChunk];
  double* dst_[kChunk];
  double value_[kChunk];
  bool done_[kChunk];
};

// The lanes of one pass: lane l is id + l * id_step, draw m + l * m_step.
struct Lanes {
  u64 id;
  u64 id_step;
  u32 m;
  u32 m_step;
};

// Normals of `n` words into dst (contiguous): the vector fast pass now, the
// slow path of the ~2.8 % it rejects when `pending` is flushed.
void convert_normal(SimdIsa isa, const u64* w, std::size_t n, double* dst, const Lanes& lanes,
                    PendingDraws& pending) {
  for (u64 rejected = detail::ziggurat_fast_pass(isa, w, n, dst); rejected != 0;
       rejected &= rejected - 1) {
    const auto l = static_cast<unsigned>(std::countr_zero(rejected));
    pending.add(lanes.id + l * lanes.id_step, lanes.m + l * lanes.m_step, w[l], dst + l);
  }
}

enum class Kind { kUniform, kNormal };

void fill(Kind kind, u32 seed, RngPurpose purpose, u64 id0, std::size_t n_ids, u32 per_id, u32 step,
          u32 stage, double* out, std::size_t stride, const char* where) {
  check_stage(stage, where);
  if (per_id > kIndexLimit) check_index(per_id - 1, "index", where);
  if (per_id > 1 && stride < n_ids)
    throw Error(ErrorKind::kRuntime, where,
                "stride " + std::to_string(stride) + " is smaller than n_ids " +
                    std::to_string(n_ids));
  if (n_ids == 0 || per_id == 0) return;

  const SimdIsa isa = detail::simd_isa();
  const DrawContext ctx{kind == Kind::kNormal ? &detail::ziggurat_tables() : nullptr, seed,
                        key_high(purpose, 0, stage), step};
  PendingDraws pending(isa, ctx);
  const auto convert = [&](const u64* w, std::size_t n, double* dst, const Lanes& lanes) {
    if (kind == Kind::kNormal)
      convert_normal(isa, w, n, dst, lanes, pending);
    else
      detail::uniform_pass(isa, w, n, dst);
  };
  const u32 n_blocks = per_id / 2 + per_id % 2;
  Workspace ws;

  if (n_ids >= 16 || n_ids >= n_blocks) {
    // Lanes along the ids (a row of cells): block b of ids i0 .. i0 + len - 1,
    // written straight into rows m = 2b and 2b + 1 of out.
    for (u32 b = 0; b < n_blocks; ++b) {
      const u32 m = 2 * b;
      const bool has_odd = m + 1 < per_id;
      double* row = out + static_cast<std::size_t>(m) * stride;
      for (std::size_t i0 = 0; i0 < n_ids; i0 += kChunk) {
        const std::size_t len = std::min(kChunk, n_ids - i0);
        const std::size_t padded = round_up16(len);
        for (std::size_t l = 0; l < padded; ++l) {
          const u64 id = id0 + i0 + l;
          ws.c[0][l] = b;
          ws.c[1][l] = static_cast<u32>(id);
          ws.c[2][l] = static_cast<u32>(id >> 32);
          ws.c[3][l] = step;
        }
        detail::philox_groups(isa, seed, ctx.key_base, ws.c[0], ws.c[1], ws.c[2], ws.c[3], ws.w[0],
                              ws.w[1], padded);
        convert(ws.w[0], len, row + i0, Lanes{id0 + i0, 1, m, 0});
        if (has_odd) convert(ws.w[1], len, row + stride + i0, Lanes{id0 + i0, 1, m + 1, 0});
      }
    }
    pending.flush();
    return;
  }
  // Few ids with many draws each: lanes along the blocks of one id, through
  // ws.v (so pending draws are flushed before the values are scattered).
  for (std::size_t i = 0; i < n_ids; ++i) {
    const u64 id = id0 + i;
    for (u32 b0 = 0; b0 < n_blocks; b0 += kChunk) {
      const std::size_t len = std::min<std::size_t>(kChunk, n_blocks - b0);
      const std::size_t padded = round_up16(len);
      for (std::size_t l = 0; l < padded; ++l) {
        ws.c[0][l] = b0 + static_cast<u32>(l);
        ws.c[1][l] = static_cast<u32>(id);
        ws.c[2][l] = static_cast<u32>(id >> 32);
        ws.c[3][l] = step;
      }
      detail::philox_groups(isa, seed, ctx.key_base, ws.c[0], ws.c[1], ws.c[2], ws.c[3], ws.w[0],
                            ws.w[1], padded);
      // The odd draw of the last block is past the end when per_id is odd.
      const std::size_t len_odd = (2 * (b0 + len) > per_id) ? len - 1 : len;
      convert(ws.w[0], len, ws.v[0], Lanes{id, 0, 2 * b0, 2});
      convert(ws.w[1], len_odd, ws.v[1], Lanes{id, 0, 2 * b0 + 1, 2});
      pending.flush();
      double* col = out + i;
      for (std::size_t l = 0; l < len; ++l) col[(2 * (b0 + l)) * stride] = ws.v[0][l];
      for (std::size_t l = 0; l < len_odd; ++l) col[(2 * (b0 + l) + 1) * stride] = ws.v[1][l];
    }
  }
}

}  // namespace

std::array<std::uint32_t, 4> Rng::block(RngPurpose purpose, std::uint64_t id, std::uint32_t step,
                                        std::uint32_t stage, std::uint32_t block_index) const {
  check_stage(stage, "Rng::block");
  check_index(block_index, "block index", "Rng::block");
  return philox(seed_, key_high(purpose, 0, stage), block_index, id, step);
}

void Rng::blocks(RngPurpose purpose, std::uint32_t step, std::uint32_t stage, const std::uint64_t* id,
                 const std::uint32_t* block_index, std::size_t n, std::uint64_t* w01, std::uint64_t* w23) const {
  check_stage(stage, "Rng::blocks");
  const u32 k1 = key_high(purpose, 0, stage);
  const detail::SimdIsa isa = detail::simd_isa();
  // Counters {block index, id low, id high, step}, a group at a time.
  constexpr std::size_t kGroup = 256;
  u32 c[4][kGroup];
  for (std::size_t l0 = 0; l0 < n; l0 += kGroup) {
    const std::size_t m = std::min(kGroup, n - l0);
    u32 largest = 0;
    for (std::size_t l = 0; l < m; ++l) {
      c[0][l] = block_index[l0 + l];
      c[1][l] = static_cast<u32>(id[l0 + l]);
      c[2][l] = static_cast<u32>(id[l0 + l] >> 32);
      c[3][l] = step;
      largest = std::max(largest, block_index[l0 + l]);
    }
    check_index(largest, "block index", "Rng::blocks");
    detail::philox4x32_10_batch(isa, seed_, k1, c[0], c[1], c[2], c[3], w01 + l0, w23 + l0, m);
  }
}

double Rng::uniform(RngPurpose purpose, std::uint64_t id, std::uint32_t step, std::uint32_t stage,
                    std::uint32_t index) const {
  check_stage(stage, "Rng::uniform");
  check_index(index, "index", "Rng::uniform");
  return detail::open_uniform(draw_word(seed_, key_high(purpose, 0, stage), id, step, index));
}

double Rng::normal(RngPurpose purpose, std::uint64_t id, std::uint32_t step, std::uint32_t stage,
                   std::uint32_t index) const {
  check_stage(stage, "Rng::normal");
  check_index(index, "index", "Rng::normal");
  const DrawContext ctx{&detail::ziggurat_tables(), seed_, key_high(purpose, 0, stage), step};
  const u64 w = draw_word(seed_, ctx.key_base, id, step, index);
  double value;
  if (detail::ziggurat_fast_scalar(*ctx.tables, w, value)) return value;
  RetryStream more(seed_, ctx.key_base, id, step, index);
  return normal_slow(*ctx.tables, more, w);
}

void Rng::fill_uniform(RngPurpose purpose, std::uint64_t id0, std::size_t n_ids,
                       std::uint32_t per_id, std::uint32_t step, std::uint32_t stage, double* out,
                       std::size_t stride) const {
  fill(Kind::kUniform, seed_, purpose, id0, n_ids, per_id, step, stage, out, stride,
       "Rng::fill_uniform");
}

void Rng::fill_normal(RngPurpose purpose, std::uint64_t id0, std::size_t n_ids,
                      std::uint32_t per_id, std::uint32_t step, std::uint32_t stage, double* out,
                      std::size_t stride) const {
  fill(Kind::kNormal, seed_, purpose, id0, n_ids, per_id, step, stage, out, stride,
       "Rng::fill_normal");
}

}  // namespace fluctus::core
