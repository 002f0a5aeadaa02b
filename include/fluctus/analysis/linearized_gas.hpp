/// \file linearized_gas.hpp
/// \brief The reference state and transport coefficients of a linearised
/// monatomic ideal gas (docs/theory.md §P1), shared by the continuum and the
/// discrete equilibrium theories.
#pragma once

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

/// \brief A monatomic ideal gas at rest, linearised about (ρ0, v = 0, T0).
/// Any consistent unit system; reduced units are m = k_B = T0 = 1. The
/// transport coefficients are the constant values at T0 (linear theory).
struct LinearizedGas {
  double rho0 = 1.0;   ///< reference mass density ρ0 (mass/length³)
  double T0 = 1.0;     ///< reference temperature (temperature)
  double mass = 1.0;   ///< particle mass m (mass)
  double k_B = 1.0;    ///< Boltzmann constant (energy/temperature)
  double eta = 0.0;    ///< shear viscosity η (mass/(length·time))
  double kappa = 0.0;  ///< thermal conductivity κ (energy/(length·time·temperature))
  double zeta = 0.0;   ///< bulk viscosity ζ (mass/(length·time)); 0 for the dilute gas

  /// \brief Adiabatic index of a monatomic ideal gas, γ = c_p/c_v = 5/3.
  static constexpr double kGamma = 5.0 / 3.0;

  /// \brief γ (dimensionless).
  [[nodiscard]] constexpr double gamma() const noexcept { return kGamma; }
  /// \brief Specific heat at constant volume per unit mass, c_v = 3k_B/(2m).
  [[nodiscard]] constexpr double cv() const noexcept { return 1.5 * k_B / mass; }
  /// \brief Specific heat at constant pressure per unit mass, c_p = γ c_v.
  [[nodiscard]] constexpr double cp() const noexcept { return kGamma * cv(); }
  /// \brief Specific internal energy at T0, e0 = c_v T0 (energy/mass).
  [[nodiscard]] constexpr double e0() const noexcept { return cv() * T0; }
  /// \brief Specific enthalpy at T0, h0 = e0 + k_B T0/m (energy/mass).
  [[nodiscard]] constexpr double h0() const noexcept { return e0() + k_B * T0 / mass; }
  /// \brief Pressure P0 = ρ0 k_B T0/m (energy/length³).
  [[nodiscard]] constexpr double pressure() const noexcept { return rho0 * k_B * T0 / mass; }

  /// \brief Throws fluctus::Error unless ρ0, T0, m, k_B > 0 and η, κ, ζ ≥ 0.
  void validate() const {
    if (!(rho0 > 0.0) || !(T0 > 0.0) || !(mass > 0.0) || !(k_B > 0.0))
      throw Error("LinearizedGas: rho0, T0, mass and k_B must be positive");
    if (!(eta >= 0.0) || !(kappa >= 0.0) || !(zeta >= 0.0))
      throw Error("LinearizedGas: eta, kappa and zeta must be non-negative");
  }
};

}  // namespace fluctus::analysis
