#include "fluctus/core/units.hpp"

#include <cmath>

namespace fluctus::core {

double UnitSystem::time_SI() const {
  if (!has_si()) return 1.0;
  return length_SI * std::sqrt(mass_SI / (kBoltzmannSI * temperature_SI));
}

double UnitSystem::unit_SI(const std::array<double, 7>& d) const {
  if (!has_si()) return 1.0;
  return std::pow(length_unit_SI(), d[0]) * std::pow(mass_unit_SI(), d[1]) * std::pow(time_SI(), d[2]) *
         std::pow(temperature_unit_SI(), d[4]);
}

}  // namespace fluctus::core
