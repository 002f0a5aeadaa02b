/// \file gas.hpp
/// \brief The monatomic ideal gas of the continuum solver: equation of state and
/// hard-sphere (Chapman–Enskog) or constant transport coefficients.
#pragma once

#include <cmath>
#include <numbers>

namespace fluctus::llns {

/// \brief Monatomic ideal gas with k_B = 1 (reduced units): P = ρT/m,
/// e = c_v T, c_v = 3/(2m), γ = 5/3 (docs/theory.md §P1).
struct IdealGas {
  double mass = 1.0;      ///< particle mass m (mass units)
  double diameter = 1.0;  ///< hard-sphere diameter d (length units)
  bool hard_sphere = true;  ///< η(T), κ(T) from Chapman–Enskog; else the constants below
  double eta0 = 0.0;      ///< constant shear viscosity (if !hard_sphere)
  double kappa0 = 0.0;    ///< constant thermal conductivity (if !hard_sphere)
  double zeta = 0.0;      ///< bulk viscosity (0 for the dilute gas)

  static constexpr double kGamma = 5.0 / 3.0;

  /// \brief Specific heat at constant volume per unit mass, c_v = 3 k_B/(2m).
  [[nodiscard]] double cv() const { return 1.5 / mass; }
  [[nodiscard]] double cp() const { return 2.5 / mass; }
  /// \brief Pressure from density and temperature.
  [[nodiscard]] double pressure(double rho, double T) const { return rho * T / mass; }
  /// \brief Adiabatic sound speed sqrt(γ k_B T/m).
  [[nodiscard]] double sound_speed(double T) const { return std::sqrt(kGamma * T / mass); }
  /// \brief η = 1.016 (5/(16 d²)) sqrt(m k_B T/π) (first Sonine correction), or η₀.
  [[nodiscard]] double eta(double T) const {
    return hard_sphere ? 1.016 * 5.0 / (16.0 * diameter * diameter) * std::sqrt(mass * T / std::numbers::pi)
                       : eta0;
  }
  /// \brief κ = 1.025 (75 k_B/(64 d²)) sqrt(k_B T/(π m)), or κ₀.
  [[nodiscard]] double kappa(double T) const {
    return hard_sphere ? 1.025 * 75.0 / (64.0 * diameter * diameter) * std::sqrt(T / (std::numbers::pi * mass))
                       : kappa0;
  }
};

}  // namespace fluctus::llns
