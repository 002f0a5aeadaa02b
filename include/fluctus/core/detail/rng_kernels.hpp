/// \file rng_kernels.hpp
/// \brief Internals of core::Rng, exposed for its unit tests and benchmarks:
/// the batched Philox4x32-10 kernel, the ziggurat tables and fast pass, the
/// uniform conversion, and the machine-independent exp/log they are built on.
/// Not part of the stable API.
#pragma once

#include <cstddef>
#include <cstdint>

namespace fluctus::core::detail {

/// \brief The instruction sets the random-number kernels are written for.
/// Every one gives bitwise the same numbers (integer arithmetic and exactly
/// rounded IEEE operations only); they differ only in speed.
enum class SimdIsa : int {
  kPortable = 0,  ///< plain C++, any CPU
  kAvx2 = 1,      ///< x86-64 AVX2: 4 counters per 256-bit register
  kAvx512 = 2,    ///< x86-64 AVX-512F: 8 counters per 512-bit register
};

/// \brief True if this build and this CPU can run `isa`.
[[nodiscard]] bool simd_isa_available(SimdIsa isa);
/// \brief The instruction set Rng::fill_* use now (by default the widest available).
[[nodiscard]] SimdIsa simd_isa();
/// \brief Makes Rng::fill_* use `isa` (for tests and benchmarks; thread-safe).
/// \throws Error if `isa` is not available.
void set_simd_isa(SimdIsa isa);
/// \brief "portable", "avx2" or "avx512".
[[nodiscard]] const char* simd_isa_name(SimdIsa isa);

/// \brief Philox4x32-10 (Salmon et al., SC'11; the r123::Philox4x32 of
/// Random123) on n counters at once, structure of arrays: counter l is
/// {c0[l], c1[l], c2[l], c3[l]}, all under the key {k0, k1}. Outputs the four
/// result words x0..x3 of counter l as two 64-bit words,
/// w01[l] = x0 | x1 << 32 and w23[l] = x2 | x3 << 32. Any n; no aliasing.
void philox4x32_10_batch(SimdIsa isa, std::uint32_t k0, std::uint32_t k1, const std::uint32_t* c0,
                         const std::uint32_t* c1, const std::uint32_t* c2, const std::uint32_t* c3,
                         std::uint64_t* w01, std::uint64_t* w23, std::size_t n);

/// \brief The 128-layer ziggurat of Marsaglia & Tsang (J. Stat. Softw. 5(8),
/// 2000) with the table construction of Doornik's ZIGNOR (2005). x[i] is the
/// right edge of layer i (x[0] = V / f(R) is the width of the base layer's
/// equal-area rectangle, x[1] = R, x[128] = 0), r[i] = x[i+1] / x[i] the
/// fast-accept ratio, f[i] = exp(-x[i]^2 / 2).
struct ZigguratTables {
  static constexpr int kLayers = 128;
  /// Doornik (2005), C = 128: the start of the tail R and the area V of every layer.
  static constexpr double kR = 3.442619855899;
  static constexpr double kV = 9.91256303526217e-3;
  alignas(64) double x[kLayers + 1];
  alignas(64) double r[kLayers];
  alignas(64) double f[kLayers + 1];
};

/// \brief The tables, computed once (thread-safe) with portable_exp/log.
[[nodiscard]] const ZigguratTables& ziggurat_tables();

/// \brief Ziggurat fast pass on n <= 64 64-bit words: dst[l] = u * x[L] with
/// L = w[l] & 127 and u = 2 (w[l] >> 11) 2^-53 - 1; bit l of the result is set
/// where the candidate is rejected (|u| >= r[L]) and needs the slow path.
[[nodiscard]] std::uint64_t ziggurat_fast_pass(SimdIsa isa, const std::uint64_t* w, std::size_t n,
                                               double* dst);

/// \brief dst[l] = ((w[l] >> 12) + 0.5) 2^-52, in (0, 1): the uniform of a 64-bit word.
void uniform_pass(SimdIsa isa, const std::uint64_t* w, std::size_t n, double* dst);

/// \brief exp(x) from IEEE +, -, *, / only (Cody-Waite reduction and a
/// degree-13 Taylor polynomial), so it is bitwise the same on every machine
/// and libm; within 2.5 ulp of exp. Valid for -708 <= x <= 709.
[[nodiscard]] double portable_exp(double x);
/// \brief log(x) for finite x > 0 (normal numbers), likewise machine-independent
/// (an atanh series on the mantissa); within 2.5 ulp of log.
[[nodiscard]] double portable_log(double x);

}  // namespace fluctus::core::detail
