/// \file units.hpp
/// \brief The unit system of a run: reduced units (m = 1, k_B T_0 = 1, d = 1),
/// optionally tied to SI by a particle mass, diameter and reference temperature.
#pragma once

#include <array>
#include <string>

namespace fluctus::core {

/// \brief Boltzmann's constant, J/K (exact, SI 2019).
inline constexpr double kBoltzmannSI = 1.380649e-23;

/// \brief Reduced units and their SI scale. With no SI scale given (the
/// default), `has_si()` is false and every SI factor is 1: the output then says
/// `unitSystem = "reduced"` and readers must not convert.
struct UnitSystem {
  double mass_SI = 0.0;         ///< particle mass m in kg (0: unspecified)
  double length_SI = 0.0;       ///< hard-sphere diameter d in m
  double temperature_SI = 0.0;  ///< reference temperature T_0 in K

  [[nodiscard]] bool has_si() const { return mass_SI > 0 && length_SI > 0 && temperature_SI > 0; }
  /// \brief Energy unit k_B T_0 in J.
  [[nodiscard]] double energy_SI() const { return has_si() ? kBoltzmannSI * temperature_SI : 1.0; }
  /// \brief Time unit d sqrt(m / (k_B T_0)) in s.
  [[nodiscard]] double time_SI() const;
  [[nodiscard]] double length_unit_SI() const { return has_si() ? length_SI : 1.0; }
  [[nodiscard]] double mass_unit_SI() const { return has_si() ? mass_SI : 1.0; }
  [[nodiscard]] double temperature_unit_SI() const { return has_si() ? temperature_SI : 1.0; }
  /// \brief "reduced" or "reduced+SI".
  [[nodiscard]] std::string name() const { return has_si() ? "reduced+SI" : "reduced"; }

  /// \brief SI factor of a quantity with openPMD unitDimension
  /// (L, M, T, I, theta, N, J) exponents.
  [[nodiscard]] double unit_SI(const std::array<double, 7>& dimension) const;
};

/// \brief openPMD unitDimension exponents (L, M, T, I, theta, N, J) of common quantities.
namespace dimension {
inline constexpr std::array<double, 7> kNone{0, 0, 0, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kLength{1, 0, 0, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kTime{0, 0, 1, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kMassDensity{-3, 1, 0, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kMomentumDensity{-2, 1, -1, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kEnergyDensity{-1, 1, -2, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kVelocity{1, 0, -1, 0, 0, 0, 0};
inline constexpr std::array<double, 7> kTemperature{0, 0, 0, 0, 1, 0, 0};
}  // namespace dimension

}  // namespace fluctus::core
