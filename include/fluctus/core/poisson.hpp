/// \file poisson.hpp
/// \brief Poisson-distributed counts from the counter-based Rng.
#pragma once

#include <cstdint>

#include "fluctus/core/rng.hpp"

namespace fluctus::core {

/// \brief A Poisson(mean) count, a pure function of the stream (purpose, id,
/// step, stage): inversion of the CDF, in chunks of mean <= 500 (a sum of
/// Poissons is Poisson) so that e^{−mean} never underflows; chunk c uses
/// uniform c of the stream. Cost O(mean).
[[nodiscard]] std::uint64_t poisson(const Rng& rng, RngPurpose purpose, std::uint64_t id, std::uint32_t step,
                                    std::uint32_t stage, double mean);

}  // namespace fluctus::core
