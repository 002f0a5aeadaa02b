/// \file rng.hpp
/// \brief Counter-based random numbers (Philox4x32-10): every draw is a pure
/// function of (seed, purpose, global id, step, stage, index).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace fluctus::core {

/// \brief Independent streams. Add new purposes at the end; never renumber
/// (the numbers are part of what makes a run reproducible).
enum class RngPurpose : std::uint16_t {
  kTest = 0,
  kNoiseProbe = 1,      ///< the built-in white-noise field component
  kContinuumNoise = 2,  ///< LLNS stochastic fluxes
  kParticleInit = 3,
  kCollision = 4,
  kBoundary = 5,
  kReservoir = 6,
  kStructure = 7,
  kContinuumInit = 8,   ///< initial fluctuations of the continuum state
  kStaggeredNoise = 9,  ///< stochastic fluxes of the staggered LLNS scheme (stage = noise kind)
};

/// \brief Philox4x32-10 keyed by a 32-bit seed. A stream is named by (purpose,
/// id, step, stage): id is a global cell, face or particle id (< 2^64), step a
/// time-step number (< 2^32), stage a sub-step (< 256); `index` counts the draws
/// of one stream (< 2^31). The same arguments give the same number on any rank
/// count, any machine and after a restart.
///
/// Uniforms are in the open interval (0, 1) with 52 random bits; normals come
/// from a 128-layer ziggurat on 64 random bits, with rare rejections redrawn
/// from a separate counter range, so normal(.., index) is still a pure function.
/// A uniform and a normal with the same arguments share bits: use one kind per stream.
class Rng {
 public:
  explicit Rng(std::uint32_t seed) : seed_(seed) {}
  [[nodiscard]] std::uint32_t seed() const { return seed_; }

  /// \brief The raw Philox block (4 words) of a stream.
  [[nodiscard]] std::array<std::uint32_t, 4> block(RngPurpose purpose, std::uint64_t id,
                                                   std::uint32_t step, std::uint32_t stage,
                                                   std::uint32_t block_index) const;
  /// \brief Many raw blocks at once: block l is block(purpose, id[l], step,
  /// stage, block_index[l]) as two 64-bit words, w01[l] = word 0 | word 1 << 32
  /// and w23[l] = word 2 | word 3 << 32. Vectorised; bitwise equal to block().
  void blocks(RngPurpose purpose, std::uint32_t step, std::uint32_t stage, const std::uint64_t* id,
              const std::uint32_t* block_index, std::size_t n, std::uint64_t* w01, std::uint64_t* w23) const;
  /// \brief Uniform in (0, 1).
  [[nodiscard]] double uniform(RngPurpose purpose, std::uint64_t id, std::uint32_t step,
                               std::uint32_t stage, std::uint32_t index) const;
  /// \brief Standard normal N(0, 1).
  [[nodiscard]] double normal(RngPurpose purpose, std::uint64_t id, std::uint32_t step,
                              std::uint32_t stage, std::uint32_t index) const;

  /// \brief Block interface for fields: out[m * stride + i] = uniform(purpose,
  /// id0 + i, step, stage, m) for i < n_ids, m < per_id. Vectorised; bitwise
  /// equal to the scalar calls.
  void fill_uniform(RngPurpose purpose, std::uint64_t id0, std::size_t n_ids, std::uint32_t per_id,
                    std::uint32_t step, std::uint32_t stage, double* out, std::size_t stride) const;
  /// \brief As fill_uniform, for standard normals.
  void fill_normal(RngPurpose purpose, std::uint64_t id0, std::size_t n_ids, std::uint32_t per_id,
                   std::uint32_t step, std::uint32_t stage, double* out, std::size_t stride) const;

 private:
  std::uint32_t seed_;
};

}  // namespace fluctus::core
