/// \file poisson.cpp
/// \brief Poisson counts by inversion.
#include "fluctus/core/poisson.hpp"

#include <algorithm>
#include <cmath>

namespace fluctus::core {

std::uint64_t poisson(const Rng& rng, RngPurpose purpose, std::uint64_t id, std::uint32_t step, std::uint32_t stage,
                      double mean) {
  std::uint64_t count = 0;
  double remaining = mean;
  std::uint32_t index = 0;
  while (remaining > 0.0) {
    const double mu = std::min(remaining, 500.0);
    remaining -= mu;
    const double u = rng.uniform(purpose, id, step, stage, index++);
    double p = std::exp(-mu), cdf = p;
    std::uint64_t k = 0;
    const double k_max = mu + 40.0 * std::sqrt(mu) + 40.0;  // round-off guard far in the tail
    while (u > cdf && static_cast<double>(k) < k_max) {
      ++k;
      p *= mu / static_cast<double>(k);
      cdf += p;
    }
    count += k;
  }
  return count;
}

}  // namespace fluctus::core
