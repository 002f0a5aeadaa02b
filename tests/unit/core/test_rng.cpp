// Unit tests of core::Rng: the batched Philox against Random123, the block
// interface against the scalar calls (bitwise, on every instruction set the
// machine has), the ziggurat tables and slow path against the specification,
// and the statistics of the draws (moments, distribution, tails, correlations)
// with tolerances of 5 standard errors, each derived in a comment.
#include <gtest/gtest.h>

#include <Random123/philox.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

#include "fluctus/core/detail/rng_kernels.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"

namespace fluctus::core {
namespace {

using detail::SimdIsa;

constexpr std::uint64_t kTwo32 = std::uint64_t{1} << 32;

// Test inputs (not the generator under test): SplitMix64.
struct SplitMix64 {
  std::uint64_t s;
  std::uint64_t operator()() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
  }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::vector<SimdIsa> available_isas() {
  std::vector<SimdIsa> out;
  for (SimdIsa isa : {SimdIsa::kPortable, SimdIsa::kAvx2, SimdIsa::kAvx512})
    if (detail::simd_isa_available(isa)) out.push_back(isa);
  return out;
}

// Restores the instruction set Rng::fill_* use when a test ends.
class IsaScope {
 public:
  IsaScope() : saved_(detail::simd_isa()) {}
  ~IsaScope() { detail::set_simd_isa(saved_); }
  IsaScope(const IsaScope&) = delete;
  IsaScope& operator=(const IsaScope&) = delete;

 private:
  SimdIsa saved_;
};

std::array<std::uint32_t, 4> r123_block(std::uint32_t k0, std::uint32_t k1, std::uint32_t c0,
                                        std::uint32_t c1, std::uint32_t c2, std::uint32_t c3) {
  const r123::Philox4x32 philox;
  const r123::Philox4x32::ctr_type out = philox({{c0, c1, c2, c3}}, {{k0, k1}});
  return {out[0], out[1], out[2], out[3]};
}

std::uint32_t key1(RngPurpose p, std::uint32_t retry, std::uint32_t stage) {
  return (static_cast<std::uint32_t>(p) << 16) | (retry << 8) | stage;
}

// ---------------------------------------------------------------------------
// Philox

TEST(Rng, BatchedPhiloxMatchesRandom123OnEveryInstructionSet) {
  SplitMix64 rnd{1};
  for (SimdIsa isa : available_isas()) {
    SCOPED_TRACE(detail::simd_isa_name(isa));
    // Odd sizes exercise the padded last group; extreme words the carries.
    for (std::size_t n : {std::size_t{1}, std::size_t{7}, std::size_t{16}, std::size_t{33},
                          std::size_t{100}}) {
      for (int trial = 0; trial < 20; ++trial) {
        const auto k0 = static_cast<std::uint32_t>(rnd()), k1 = static_cast<std::uint32_t>(rnd());
        std::vector<std::uint32_t> c[4];
        for (auto& v : c) v.resize(n);
        for (std::size_t l = 0; l < n; ++l)
          for (auto& v : c) {
            const std::uint64_t r = rnd();
            v[l] = (r % 8 == 0)   ? 0u
                   : (r % 8 == 1) ? 0xFFFFFFFFu
                                  : static_cast<std::uint32_t>(r >> 16);
          }
        std::vector<std::uint64_t> w01(n), w23(n);
        detail::philox4x32_10_batch(isa, k0, k1, c[0].data(), c[1].data(), c[2].data(), c[3].data(),
                                    w01.data(), w23.data(), n);
        for (std::size_t l = 0; l < n; ++l) {
          const auto ref = r123_block(k0, k1, c[0][l], c[1][l], c[2][l], c[3][l]);
          ASSERT_EQ(w01[l], ref[0] | (std::uint64_t{ref[1]} << 32)) << "n " << n << " lane " << l;
          ASSERT_EQ(w23[l], ref[2] | (std::uint64_t{ref[3]} << 32)) << "n " << n << " lane " << l;
        }
      }
    }
  }
}

TEST(Rng, BlockIsPhiloxWithTheDocumentedKeyAndCounter) {
  const Rng rng(0xC0FFEEu);
  EXPECT_EQ(rng.seed(), 0xC0FFEEu);
  const std::uint64_t id = 0x0123456789ABCDEFu;
  const auto b = rng.block(RngPurpose::kCollision, id, 77, 5, 1234);
  const auto ref = r123_block(0xC0FFEEu, (4u << 16) | 5u, 1234, 0x89ABCDEFu, 0x01234567u, 77);
  EXPECT_EQ(b, ref);
}

// Many blocks at once (the NTC sweep's batch), on every instruction set and
// across the 256-counter groups, equal to block() and nothing written beyond n.
TEST(Rng, BlocksAreBitwiseEqualToBlockOnEveryInstructionSet) {
  const IsaScope restore;
  const Rng rng(4242);
  for (SimdIsa isa : available_isas()) {
    detail::set_simd_isa(isa);
    SCOPED_TRACE(detail::simd_isa_name(isa));
    for (const std::size_t n : {std::size_t{1}, std::size_t{15}, std::size_t{17}, std::size_t{256}, std::size_t{601}}) {
      std::vector<std::uint64_t> id(n);
      std::vector<std::uint32_t> index(n);
      for (std::size_t l = 0; l < n; ++l) {
        id[l] = (l * 0x9E3779B97F4A7C15ull) ^ (l % 3 == 0 ? ~std::uint64_t{0} : 0);
        index[l] = static_cast<std::uint32_t>((l * 7) % 1000);
      }
      std::vector<std::uint64_t> w01(n + 1, 0xABu), w23(n + 1, 0xCDu);
      rng.blocks(RngPurpose::kCollision, 99, 3, id.data(), index.data(), n, w01.data(), w23.data());
      for (std::size_t l = 0; l < n; ++l) {
        const auto b = rng.block(RngPurpose::kCollision, id[l], 99, 3, index[l]);
        ASSERT_EQ(w01[l], b[0] | (std::uint64_t{b[1]} << 32)) << "n " << n << " l " << l;
        ASSERT_EQ(w23[l], b[2] | (std::uint64_t{b[3]} << 32)) << "n " << n << " l " << l;
      }
      EXPECT_EQ(w01[n], 0xABu);
      EXPECT_EQ(w23[n], 0xCDu);
    }
  }
}

// ---------------------------------------------------------------------------
// Uniforms

TEST(Rng, UniformIsTheOpenIntervalMapOfItsBlockWords) {
  const Rng rng(9);
  for (std::uint32_t m = 0; m < 64; ++m) {
    const auto b = rng.block(RngPurpose::kTest, 42, 3, 1, m / 2);
    const unsigned h = 2 * (m % 2);
    const std::uint64_t w = b[h] | (std::uint64_t{b[h + 1]} << 32);
    const double expected = (static_cast<double>(w >> 12) + 0.5) * 0x1p-52;
    EXPECT_TRUE(same_bits(rng.uniform(RngPurpose::kTest, 42, 3, 1, m), expected)) << m;
  }
}

TEST(Rng, UniformPassIsExactAtTheEndsOnEveryInstructionSet) {
  // The extreme words give 2^-53 and 1 - 2^-53: the interval is open.
  SplitMix64 rnd{2};
  std::vector<std::uint64_t> w = {0, ~std::uint64_t{0}, std::uint64_t{1} << 63,
                                  (std::uint64_t{1} << 63) - 1, 0xFFFu, 0x1000u};
  while (w.size() < 61) w.push_back(rnd());
  for (SimdIsa isa : available_isas()) {
    std::vector<double> u(w.size());
    detail::uniform_pass(isa, w.data(), w.size(), u.data());
    for (std::size_t l = 0; l < w.size(); ++l) {
      const double expected = (static_cast<double>(w[l] >> 12) + 0.5) * 0x1p-52;
      ASSERT_TRUE(same_bits(u[l], expected)) << detail::simd_isa_name(isa) << " " << l;
      ASSERT_GT(u[l], 0.0);
      ASSERT_LT(u[l], 1.0);
    }
    EXPECT_EQ(u[0], 0x1p-53);
    EXPECT_EQ(u[1], 1.0 - 0x1p-53);
  }
}

// ---------------------------------------------------------------------------
// Ziggurat

TEST(Rng, ZigguratTablesFollowDoornik) {
  using Z = detail::ZigguratTables;
  const Z& t = detail::ziggurat_tables();
  EXPECT_EQ(t.x[1], Z::kR);
  EXPECT_EQ(t.x[Z::kLayers], 0.0);
  EXPECT_EQ(t.f[Z::kLayers], 1.0);
  for (int i = 0; i < Z::kLayers; ++i) {
    EXPECT_GT(t.x[i], t.x[i + 1]) << i;
    EXPECT_EQ(t.r[i], t.x[i + 1] / t.x[i]) << i;
    EXPECT_NEAR(t.f[i], std::exp(-0.5 * t.x[i] * t.x[i]), 1e-15) << i;
  }
  // Every layer has area V: layers 1..127 are rectangles x[i] (f[i+1] - f[i]);
  // layer 0 is the rectangle R f(R) plus the tail integral sqrt(pi/2) erfc(R/sqrt 2),
  // and x[0] = V / f(R). (R and V are given to 13-15 digits; the top layer
  // closes to ~1e-9.)
  for (int i = 1; i < Z::kLayers; ++i)
    EXPECT_NEAR(t.x[i] * (t.f[i + 1] - t.f[i]) / Z::kV, 1.0, 1e-8) << i;
  const double tail = std::sqrt(std::numbers::pi / 2) * std::erfc(Z::kR / std::numbers::sqrt2);
  EXPECT_NEAR((Z::kR * t.f[1] + tail) / Z::kV, 1.0, 1e-9);
  EXPECT_NEAR(t.x[0] * t.f[1], Z::kV, 1e-15);
  // The fast test accepts a fraction mean(r) of the draws: 97.24 % for 128 layers.
  double accept = 0;
  for (int i = 0; i < Z::kLayers; ++i) accept += t.r[i] / Z::kLayers;
  EXPECT_NEAR(accept, 0.97244, 1e-4);
}

TEST(Rng, PortableExpAndLogAgreeWithLibm) {
  // Within 2 ulp (4.5e-16 relative) wherever the ziggurat uses them, and beyond.
  for (int i = 0; i <= 20000; ++i) {
    const double x = -20.0 + 25.0 * i / 20000.0;
    EXPECT_NEAR(detail::portable_exp(x) / std::exp(x), 1.0, 4.5e-16) << x;
  }
  EXPECT_EQ(detail::portable_exp(0.0), 1.0);
  EXPECT_NEAR(detail::portable_exp(-700.0) / std::exp(-700.0), 1.0, 1e-15);
  for (int i = 1; i <= 20000; ++i) {
    const double u = std::ldexp(static_cast<double>(i) / 20000.0, -(i % 60));
    EXPECT_NEAR(detail::portable_log(u), std::log(u), 4.5e-16 * std::fabs(std::log(u)) + 1e-300)
        << u;
  }
  EXPECT_EQ(detail::portable_log(1.0), 0.0);
  EXPECT_NEAR(detail::portable_log(1.0 + 0x1p-52), 0x1p-52, 1e-31);
  EXPECT_NEAR(detail::portable_log(1.0 - 0x1p-53), -0x1p-53, 1e-32);
}

TEST(Rng, ZigguratFastPassIsExactOnEveryInstructionSet) {
  const detail::ZigguratTables& t = detail::ziggurat_tables();
  SplitMix64 rnd{3};
  std::vector<std::uint64_t> w = {0,
                                  ~std::uint64_t{0},
                                  std::uint64_t{1} << 63,
                                  (std::uint64_t{1} << 63) - 1,
                                  (std::uint64_t{1} << 63) | 127u,
                                  127u,
                                  0x7FFu,
                                  0x800u};
  while (w.size() < 64) w.push_back(rnd());
  for (SimdIsa isa : available_isas()) {
    SCOPED_TRACE(detail::simd_isa_name(isa));
    for (std::size_t n : {std::size_t{64}, std::size_t{61}, std::size_t{3}}) {
      std::vector<double> dst(n);
      const std::uint64_t rejected = detail::ziggurat_fast_pass(isa, w.data(), n, dst.data());
      for (std::size_t l = 0; l < n; ++l) {
        const unsigned layer = static_cast<unsigned>(w[l] & 127u);
        const double u = 2.0 * (static_cast<double>(w[l] >> 11) * 0x1p-53) - 1.0;
        ASSERT_TRUE(same_bits(dst[l], u * t.x[layer])) << l;
        ASSERT_EQ((rejected >> l) & 1u, std::fabs(u) < t.r[layer] ? 0u : 1u) << l;
      }
      if (n < 64) {
        EXPECT_EQ(rejected >> n, 0u);
      }
    }
  }
}

// An independent implementation of normal() from the specification: the fast
// test on the block word, then the slow path on retry blocks t = 1, 2, ... with
// key[1] = purpose << 16 | t << 8 | stage at counter {m, id_lo, id_hi, step},
// using libm's exp and log. `path` is 0 (fast), 1 (wedge or redraw), 2 (tail).
double reference_normal(const Rng& rng, RngPurpose p, std::uint64_t id, std::uint32_t step,
                        std::uint32_t stage, std::uint32_t m, int& path) {
  const detail::ZigguratTables& t = detail::ziggurat_tables();
  const auto b = rng.block(p, id, step, stage, m / 2);
  std::uint64_t w = b[2 * (m % 2)] | (std::uint64_t{b[2 * (m % 2) + 1]} << 32);
  std::uint32_t retry = 0;
  std::vector<std::uint64_t> queue;
  const auto next = [&] {
    if (queue.empty()) {
      ++retry;
      const auto r = r123_block(rng.seed(), key1(p, retry, stage), m,
                                static_cast<std::uint32_t>(id), static_cast<std::uint32_t>(id >> 32),
                                step);
      queue = {r[2] | (std::uint64_t{r[3]} << 32), r[0] | (std::uint64_t{r[1]} << 32)};
    }
    const std::uint64_t v = queue.back();
    queue.pop_back();
    return v;
  };
  const auto open01 = [](std::uint64_t v) {
    return (static_cast<double>(v >> 12) + 0.5) * 0x1p-52;
  };
  path = 0;
  for (;;) {
    const unsigned layer = static_cast<unsigned>(w & 127u);
    const double u = 2.0 * (static_cast<double>(w >> 11) * 0x1p-53) - 1.0;
    if (std::fabs(u) < t.r[layer]) return u * t.x[layer];
    path = std::max(path, 1);
    if (layer == 0) {
      path = 2;
      for (;;) {
        const double x = -std::log(open01(next())) / t.kR;
        const double y = -std::log(open01(next()));
        if (2 * y > x * x) return u < 0 ? -(t.kR + x) : t.kR + x;
      }
    }
    const double x = u * t.x[layer];
    const double y = t.f[layer] + open01(next()) * (t.f[layer + 1] - t.f[layer]);
    if (y < std::exp(-0.5 * x * x)) return x;
    w = next();
  }
}

TEST(Rng, NormalFollowsTheSpecificationIncludingTheSlowPath) {
  const Rng rng(2024);
  int counts[3] = {0, 0, 0};
  for (std::uint64_t id = kTwo32 - 100; id < kTwo32 + 100; ++id)
    for (std::uint32_t m = 0; m < 250; ++m) {
      int path = 0;
      const double ref = reference_normal(rng, RngPurpose::kStructure, id, 11, 7, m, path);
      const double got = rng.normal(RngPurpose::kStructure, id, 11, 7, m);
      ++counts[path];
      if (path == 0)
        ASSERT_TRUE(same_bits(got, ref)) << id << " " << m;
      else  // libm's exp/log may differ from the portable ones in the last bits
        ASSERT_NEAR(got, ref, 1e-14 * std::fabs(ref)) << id << " " << m << " path " << path;
    }
  // 50000 draws: ~2.8 % slow (expect ~1380), ~0.06 % tails (expect ~29).
  EXPECT_GT(counts[1], 1000);
  EXPECT_GT(counts[2], 5);
}

// ---------------------------------------------------------------------------
// Block interface == scalar calls

struct Shape {
  std::size_t n_ids;
  std::uint32_t per_id;
  std::size_t pad;  // stride = n_ids + pad
};

TEST(Rng, FillIsBitwiseEqualToScalarCallsOnEveryInstructionSet) {
  const IsaScope restore;
  const Rng rng(77);
  const Shape shapes[] = {{1, 1, 0},   {157, 26, 0}, {3, 37, 2},  {17, 5, 1}, {64, 2, 0},
                          {65, 3, 5},  {200, 1, 0},  {1, 129, 0}, {15, 40, 3}, {16, 7, 0},
                          {2, 300, 1}, {129, 4, 7}};
  const std::uint64_t id0s[] = {0, kTwo32 - 5, 2 * kTwo32 - 1, ~std::uint64_t{0} - 400};
  int tails = 0;
  for (SimdIsa isa : available_isas()) {
    detail::set_simd_isa(isa);
    SCOPED_TRACE(detail::simd_isa_name(isa));
    int k = 0;
    for (const Shape& s : shapes)
      for (std::uint64_t id0 : id0s) {
        const std::size_t stride = s.n_ids + s.pad;
        const auto purpose = static_cast<RngPurpose>(k % 8);
        const std::uint32_t step = 1000u * static_cast<std::uint32_t>(k), stage = (k * 37) % 256;
        ++k;
        constexpr double kSentinel = -12345.0;
        std::vector<double> out(stride * s.per_id + 3, kSentinel);
        for (int kind = 0; kind < 2; ++kind) {
          std::fill(out.begin(), out.end(), kSentinel);
          if (kind == 0)
            rng.fill_normal(purpose, id0, s.n_ids, s.per_id, step, stage, out.data(), stride);
          else
            rng.fill_uniform(purpose, id0, s.n_ids, s.per_id, step, stage, out.data(), stride);
          for (std::uint32_t m = 0; m < s.per_id; ++m)
            for (std::size_t i = 0; i < stride; ++i) {
              const double v = out[m * stride + i];
              if (i >= s.n_ids) {
                ASSERT_EQ(v, kSentinel) << "wrote outside the rows";
                continue;
              }
              const double ref = kind == 0 ? rng.normal(purpose, id0 + i, step, stage, m)
                                           : rng.uniform(purpose, id0 + i, step, stage, m);
              ASSERT_TRUE(same_bits(v, ref))
                  << (kind == 0 ? "normal" : "uniform") << " n_ids " << s.n_ids << " per_id "
                  << s.per_id << " id0 " << id0 << " i " << i << " m " << m << ": " << v
                  << " != " << ref;
              if (kind == 0 && std::fabs(v) > detail::ZigguratTables::kR) ++tails;
            }
          for (std::size_t j = stride * s.per_id; j < out.size(); ++j) ASSERT_EQ(out[j], kSentinel);
        }
      }
  }
  // The comparison covered draws from the tail (the slow path's hardest case).
  EXPECT_GT(tails, 0);
}

TEST(Rng, FillWithOneDrawPerIdIgnoresTheStride) {
  const Rng rng(5);
  std::vector<double> a(50), b(50);
  rng.fill_normal(RngPurpose::kNoiseProbe, 1000, 50, 1, 3, 0, a.data(), 0);
  rng.fill_normal(RngPurpose::kNoiseProbe, 1000, 50, 1, 3, 0, b.data(), 50);
  EXPECT_EQ(a, b);
  rng.fill_normal(RngPurpose::kNoiseProbe, 1000, 0, 4, 3, 0, nullptr, 0);  // nothing to do
  rng.fill_uniform(RngPurpose::kNoiseProbe, 1000, 7, 0, 3, 0, nullptr, 0);
}

TEST(Rng, DrawsArePureFunctionsOfTheirArguments) {
  const Rng a(31337), b(31337), c(31338);
  int equal_to_other_seed = 0;
  for (std::uint32_t m = 0; m < 100; ++m) {
    const double x = a.normal(RngPurpose::kContinuumNoise, 99, 5, 2, m);
    EXPECT_TRUE(same_bits(x, a.normal(RngPurpose::kContinuumNoise, 99, 5, 2, m)));
    EXPECT_TRUE(same_bits(x, b.normal(RngPurpose::kContinuumNoise, 99, 5, 2, m)));
    EXPECT_TRUE(same_bits(a.uniform(RngPurpose::kParticleInit, 7, 1, 0, m),
                          b.uniform(RngPurpose::kParticleInit, 7, 1, 0, m)));
    if (x == c.normal(RngPurpose::kContinuumNoise, 99, 5, 2, m)) ++equal_to_other_seed;
    // Every argument changes the draw.
    EXPECT_NE(x, a.normal(RngPurpose::kContinuumNoise, 100, 5, 2, m));
    EXPECT_NE(x, a.normal(RngPurpose::kContinuumNoise, 99, 6, 2, m));
    EXPECT_NE(x, a.normal(RngPurpose::kContinuumNoise, 99, 5, 3, m));
    EXPECT_NE(x, a.normal(RngPurpose::kBoundary, 99, 5, 2, m));
    EXPECT_NE(x, a.normal(RngPurpose::kContinuumNoise, 99, 5, 2, m + 100));
  }
  EXPECT_EQ(equal_to_other_seed, 0);
}

TEST(Rng, OutOfRangeArgumentsThrow) {
  const Rng rng(1);
  double out[4];
  EXPECT_THROW((void)rng.block(RngPurpose::kTest, 0, 0, 256, 0), Error);
  EXPECT_THROW((void)rng.block(RngPurpose::kTest, 0, 0, 0, 1u << 31), Error);
  EXPECT_NO_THROW((void)rng.block(RngPurpose::kTest, 0, 0, 255, (1u << 31) - 1));
  EXPECT_THROW((void)rng.uniform(RngPurpose::kTest, 0, 0, 256, 0), Error);
  EXPECT_THROW((void)rng.uniform(RngPurpose::kTest, 0, 0, 0, 1u << 31), Error);
  EXPECT_THROW((void)rng.normal(RngPurpose::kTest, 0, 0, 1000, 0), Error);
  EXPECT_THROW((void)rng.normal(RngPurpose::kTest, 0, 0, 0, 0xFFFFFFFFu), Error);
  EXPECT_NO_THROW((void)rng.normal(RngPurpose::kTest, 0, 0, 255, (1u << 31) - 1));
  EXPECT_THROW(rng.fill_normal(RngPurpose::kTest, 0, 4, 1, 0, 256, out, 4), Error);
  EXPECT_THROW(rng.fill_uniform(RngPurpose::kTest, 0, 4, 1, 0, 256, out, 4), Error);
  EXPECT_THROW(rng.fill_normal(RngPurpose::kTest, 0, 0, (1u << 31) + 1, 0, 0, out, 0), Error);
  EXPECT_THROW(rng.fill_uniform(RngPurpose::kTest, 0, 4, 2, 0, 0, out, 3), Error);  // rows overlap
  EXPECT_THROW(detail::set_simd_isa(static_cast<SimdIsa>(7)), Error);
}

// ---------------------------------------------------------------------------
// Statistics. A check passes if |estimate - exact| < 5 standard errors of the
// estimator: a false alarm has probability ~6e-7 per check, and the seeds are fixed.

struct Check {
  double estimate, exact, se;
  [[nodiscard]] bool passes() const { return std::fabs(estimate - exact) < 5.0 * se; }
};

::testing::AssertionResult within_5se(const Check& c) {
  if (c.passes()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "estimate " << c.estimate << ", exact " << c.exact
                                       << ", 5 s.e. = " << 5 * c.se;
}

std::vector<double> normal_sample(std::uint32_t seed, std::size_t n_ids, std::uint32_t per_id) {
  const Rng rng(seed);
  std::vector<double> x(n_ids * per_id);
  rng.fill_normal(RngPurpose::kTest, 12345, n_ids, per_id, 8, 0, x.data(), n_ids);
  return x;
}

// Raw moments of N(0, 1) with N = 10^6 draws (1000 ids x 1000 draws, so the
// sample mixes ids and indices). The estimator mean(x^k) has standard error
// sqrt(Var(x^k) / N) with Var(x^k) = E x^{2k} - (E x^k)^2 and E x^{2k} = (2k-1)!!:
// k=1: sqrt(1/N) = 1.0e-3; k=2 (the variance): sqrt(2/N) = 1.4e-3;
// k=3 (the skewness): sqrt(15/N) = 3.9e-3; k=4 (the kurtosis, E x^4 = 3): sqrt(96/N) = 9.8e-3.
TEST(RngStatistics, NormalMomentsUpToTheFourth) {
  const std::vector<double> x = normal_sample(101, 1000, 1000);
  const double n = static_cast<double>(x.size());
  double s[5] = {0, 0, 0, 0, 0};
  for (double v : x) {
    const double v2 = v * v;
    s[1] += v;
    s[2] += v2;
    s[3] += v2 * v;
    s[4] += v2 * v2;
  }
  for (double& m : s) m /= n;
  const Check mean{s[1], 0.0, std::sqrt(1 / n)}, variance{s[2], 1.0, std::sqrt(2 / n)},
      skewness{s[3], 0.0, std::sqrt(15 / n)}, kurtosis{s[4], 3.0, std::sqrt(96 / n)};
  EXPECT_TRUE(within_5se(mean));
  EXPECT_TRUE(within_5se(variance));
  EXPECT_TRUE(within_5se(skewness));
  EXPECT_TRUE(within_5se(kurtosis));
  // The test can fail: a 1 % error in the variance (0.01) is 7 standard errors.
  EXPECT_FALSE((Check{1.01 * s[2], 1.0, std::sqrt(2 / n)}.passes()));
  EXPECT_FALSE((Check{0.99 * s[2], 1.0, std::sqrt(2 / n)}.passes()));
  // ... and so would a 2 % error in E x^4 (0.06 = 6 standard errors).
  EXPECT_FALSE((Check{1.02 * s[4], 3.0, std::sqrt(96 / n)}.passes()));
}

// Central moments of U(0, 1) about its exact mean 1/2 with N = 10^6:
// mean(u) has s.e. sqrt(1/12 / N); mean((u-1/2)^k) estimates mu_k = (1/2)^k / (k+1)
// for even k (0 for odd) with variance mu_2k - mu_k^2: k=2 (variance 1/12):
// 1/80 - 1/144 = 1/180; k=3 (skewness): 1/448; k=4 (kurtosis, mu_4 = 1/80): 1/2304 - 1/6400.
TEST(RngStatistics, UniformMomentsUpToTheFourthAndTheOpenInterval) {
  const Rng rng(202);
  std::vector<double> u(1000 * 1000);
  rng.fill_uniform(RngPurpose::kTest, 777, 1000, 1000, 3, 9, u.data(), 1000);
  const double n = static_cast<double>(u.size());
  double s[5] = {0, 0, 0, 0, 0};
  double lo = 1, hi = 0;
  for (double v : u) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    const double d = v - 0.5, d2 = d * d;
    s[1] += v;
    s[2] += d2;
    s[3] += d2 * d;
    s[4] += d2 * d2;
  }
  for (double& m : s) m /= n;
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_TRUE(within_5se({s[1], 0.5, std::sqrt(1.0 / 12 / n)}));
  EXPECT_TRUE(within_5se({s[2], 1.0 / 12, std::sqrt(1.0 / 180 / n)}));
  EXPECT_TRUE(within_5se({s[3], 0.0, std::sqrt(1.0 / 448 / n)}));
  EXPECT_TRUE(within_5se({s[4], 1.0 / 80, std::sqrt((1.0 / 2304 - 1.0 / 6400) / n)}));
  // A 1 % error in the variance (8.3e-4) would be 11 standard errors.
  EXPECT_FALSE((Check{1.01 * s[2], 1.0 / 12, std::sqrt(1.0 / 180 / n)}.passes()));
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

// Chi-square test of N = 10^6 normals on bins of width 0.1 over [-5, 5) plus
// the two tails beyond +-5 merged into their neighbours until every bin expects
// >= 20 counts. The statistic has mean dof and s.d. sqrt(2 dof); the check is
// chi2 < dof + 5 sqrt(2 dof). Then the tails, as binomial counts with s.e.
// sqrt(N p (1-p)): |x| > 3 (p = 2.70e-3, expect 2700 +- 52), |x| > R = 3.44
// (p = 5.76e-4, the ziggurat's tail method: 576 +- 24), |x| > 4 (p = 6.33e-5: 63 +- 8),
// and each side of R alone.
TEST(RngStatistics, NormalDistributionAndTails) {
  const std::vector<double> x = normal_sample(303, 4000, 250);
  const double n = static_cast<double>(x.size());
  constexpr int kBins = 100;
  // counts[0]: x < -5; counts[b], 1 <= b <= kBins: [-5 + 0.1 (b-1), -5 + 0.1 b);
  // counts[kBins + 1]: x >= 5.
  std::vector<double> counts(kBins + 2, 0.0);
  double beyond3 = 0, beyond_r = 0, above_r = 0, below_r = 0, beyond4 = 0;
  const double r = detail::ZigguratTables::kR;
  for (double v : x) {
    int bin = kBins + 1;
    if (v < -5.0)
      bin = 0;
    else if (v < 5.0)
      bin = std::clamp(1 + static_cast<int>(std::floor((v + 5.0) * 10.0)), 1, kBins);
    counts[static_cast<std::size_t>(bin)] += 1;
    beyond3 += std::fabs(v) > 3.0;
    beyond4 += std::fabs(v) > 4.0;
    beyond_r += std::fabs(v) > r;
    above_r += v > r;
    below_r += v < -r;
  }
  std::vector<double> p(kBins + 2, 0.0);
  p[0] = normal_cdf(-5.0);
  for (int b = 1; b <= kBins; ++b)
    p[static_cast<std::size_t>(b)] = normal_cdf(-5.0 + 0.1 * b) - normal_cdf(-5.0 + 0.1 * (b - 1));
  p[kBins + 1] = normal_cdf(-5.0);
  // Merge neighbouring bins from the left until each expects >= 20 counts; the
  // remainder of the upper tail joins the last merged bin.
  std::vector<double> obs, expected;
  double o = 0, e = 0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    o += counts[b];
    e += n * p[b];
    if (e >= 20.0) {
      obs.push_back(o);
      expected.push_back(e);
      o = e = 0;
    }
  }
  obs.back() += o;
  expected.back() += e;
  double chi2 = 0;
  for (std::size_t b = 0; b < obs.size(); ++b)
    chi2 += (obs[b] - expected[b]) * (obs[b] - expected[b]) / expected[b];
  const double dof = static_cast<double>(obs.size()) - 1;
  EXPECT_LT(chi2, dof + 5 * std::sqrt(2 * dof)) << "chi2 " << chi2 << " with " << dof << " dof";
  EXPECT_GT(dof, 70);

  const auto binomial = [&](double count, double prob) {
    return Check{count, n * prob, std::sqrt(n * prob * (1 - prob))};
  };
  EXPECT_TRUE(within_5se(binomial(beyond3, 2 * normal_cdf(-3.0))));
  EXPECT_TRUE(within_5se(binomial(beyond4, 2 * normal_cdf(-4.0))));
  EXPECT_TRUE(within_5se(binomial(beyond_r, 2 * normal_cdf(-r))));
  EXPECT_TRUE(within_5se(binomial(above_r, normal_cdf(-r))));
  EXPECT_TRUE(within_5se(binomial(below_r, normal_cdf(-r))));
  // A tail 20 % too light (say, a broken tail method) would be caught.
  EXPECT_FALSE(binomial(0.8 * beyond_r, 2 * normal_cdf(-r)).passes());
}

// Pearson correlation of N pairs; for independent pairs its s.e. is 1/sqrt(N).
double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sa += a[i];
    sb += b[i];
    saa += a[i] * a[i];
    sbb += b[i] * b[i];
    sab += a[i] * b[i];
  }
  const double cov = sab / n - (sa / n) * (sb / n);
  return cov / std::sqrt((saa / n - (sa / n) * (sa / n)) * (sbb / n - (sb / n) * (sb / n)));
}

std::vector<double> squares(std::vector<double> v) {
  for (double& x : v) x *= x;
  return v;
}

// Streams that differ in one argument are uncorrelated: the correlation of the
// values and of their squares (a dependence the linear one can miss) is within
// 5 / sqrt(N) of 0, N = 2 x 10^5 pairs (5 / sqrt(N) = 0.011).
TEST(RngStatistics, NeighbouringStreamsAreUncorrelated) {
  const Rng rng(404);
  constexpr std::size_t kIds = 2000;
  constexpr std::uint32_t kPer = 100;  // N = 2e5 draws per stream set
  const auto sample = [&](RngPurpose p, std::uint64_t id0, std::uint32_t step,
                          std::uint32_t stage) {
    std::vector<double> v(kIds * kPer);
    rng.fill_normal(p, id0, kIds, kPer, step, stage, v.data(), kIds);
    return v;
  };
  const std::vector<double> base = sample(RngPurpose::kTest, 5000, 10, 0);
  const double n = static_cast<double>(base.size());
  const double limit = 5 / std::sqrt(n);
  const std::vector<std::pair<const char*, std::vector<double>>> others = {
      {"neighbouring id", sample(RngPurpose::kTest, 5001, 10, 0)},
      {"next step", sample(RngPurpose::kTest, 5000, 11, 0)},
      {"next stage", sample(RngPurpose::kTest, 5000, 10, 1)},
      {"other purpose", sample(RngPurpose::kNoiseProbe, 5000, 10, 0)},
  };
  for (const auto& [what, other] : others) {
    EXPECT_LT(std::fabs(correlation(base, other)), limit) << what;
    EXPECT_LT(std::fabs(correlation(squares(base), squares(other))), limit) << what << " (squares)";
  }
  // Consecutive indices of one stream: the two halves of a Philox block (m, m+1)
  // and neighbouring blocks (m, m+2). Row m of `base` holds index m of every id.
  for (std::uint32_t lag : {1u, 2u}) {
    std::vector<double> a, b;
    for (std::uint32_t m = 0; m + lag < kPer; ++m)
      for (std::size_t i = 0; i < kIds; ++i) {
        a.push_back(base[m * kIds + i]);
        b.push_back(base[(m + lag) * kIds + i]);
      }
    const double lim = 5 / std::sqrt(static_cast<double>(a.size()));
    EXPECT_LT(std::fabs(correlation(a, b)), lim) << "index lag " << lag;
    EXPECT_LT(std::fabs(correlation(squares(a), squares(b))), lim) << "index lag " << lag;
  }
  // The check can fail: a stream mixed 2 % with its neighbour (correlation ~0.02) is caught.
  std::vector<double> mixed = others[0].second;
  for (std::size_t i = 0; i < mixed.size(); ++i) mixed[i] = 0.98 * mixed[i] + 0.02 * base[i];
  EXPECT_GT(std::fabs(correlation(base, mixed)), limit);
}

}  // namespace
}  // namespace fluctus::core
