/// \file params.cpp
/// \brief The RK3 noise weights.
#include "fluctus/llns/params.hpp"

#include <cmath>

namespace fluctus::llns {

RK3Weights RK3Weights::donev() {
  const double s2 = std::sqrt(2.0), s3 = std::sqrt(3.0);
  return {(2 * s2 + s3) / 5, (-4 * s2 + 3 * s3) / 5, (s2 - 2 * s3) / 10, true};
}
RK3Weights RK3Weights::balboa() {
  const double s3 = std::sqrt(3.0);
  return {-s3, s3, 0.0, true};
}
RK3Weights RK3Weights::single_noise() { return {0.0, 0.0, 0.0, false}; }

}  // namespace fluctus::llns
