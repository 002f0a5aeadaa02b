/// \file landau_placzek.cpp
/// \brief Continuum hydrodynamic fluctuation theory (docs/theory.md §P1, §2.5).
#include "fluctus/analysis/landau_placzek.hpp"

#include <cmath>
#include <numbers>

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

double sound_speed(const LinearizedGas& gas) { return std::sqrt(gas.gamma() * gas.k_B * gas.T0 / gas.mass); }

double isothermal_sound_speed(const LinearizedGas& gas) { return std::sqrt(gas.k_B * gas.T0 / gas.mass); }

double kinematic_viscosity(const LinearizedGas& gas) { return gas.eta / gas.rho0; }

double thermal_diffusivity(const LinearizedGas& gas) { return gas.kappa / (gas.rho0 * gas.cp()); }

double sound_attenuation(const LinearizedGas& gas) {
  return 0.5 * ((4.0 * gas.eta / 3.0 + gas.zeta) / gas.rho0 + (gas.gamma() - 1.0) * thermal_diffusivity(gas));
}

double rayleigh_width(const LinearizedGas& gas, double k) { return thermal_diffusivity(gas) * k * k; }

double brillouin_width(const LinearizedGas& gas, double k) { return sound_attenuation(gas) * k * k; }

double shear_decay_rate(const LinearizedGas& gas, double k) { return kinematic_viscosity(gas) * k * k; }

StaticStructureFactors continuum_structure_factors(const LinearizedGas& gas) {
  StaticStructureFactors s;
  const double cT2 = gas.k_B * gas.T0 / gas.mass;
  s.rho_rho = gas.rho0 * gas.k_B * gas.T0 / cT2;
  s.v_v = gas.k_B * gas.T0 / gas.rho0;
  s.T_T = gas.k_B * gas.T0 * gas.T0 / (gas.rho0 * gas.cv());
  s.j_j = gas.rho0 * gas.k_B * gas.T0;
  s.rho_E = gas.e0() * s.rho_rho;  // δE = e0 δρ + ρ0 c_v δT, δρ and δT uncorrelated
  s.E_E = gas.e0() * gas.e0() * s.rho_rho + gas.rho0 * gas.rho0 * gas.cv() * gas.cv() * s.T_T;
  return s;
}

LandauPlaczekLines landau_placzek_lines(const LinearizedGas& gas, double k) {
  const double S = continuum_structure_factors(gas).rho_rho;
  const double g = gas.gamma();
  LandauPlaczekLines lines;
  lines.rayleigh_intensity = S * (g - 1.0) / g;
  lines.brillouin_intensity = S / (2.0 * g);
  lines.rayleigh_width = rayleigh_width(gas, k);
  lines.brillouin_width = brillouin_width(gas, k);
  lines.brillouin_shift = sound_speed(gas) * std::abs(k);
  return lines;
}

double landau_placzek_density(const LinearizedGas& gas, double k, double omega) {
  const LandauPlaczekLines l = landau_placzek_lines(gas, k);
  if (!(l.rayleigh_width > 0.0) || !(l.brillouin_width > 0.0))
    throw Error("landau_placzek_density: needs k ≠ 0 and positive transport coefficients");
  // A Lorentzian 2a/(x² + a²) has ∫ dx/2π = 1, so each term's area is its intensity.
  const auto lorentz = [](double x, double a) { return 2.0 * a / (x * x + a * a); };
  return l.rayleigh_intensity * lorentz(omega, l.rayleigh_width) +
         l.brillouin_intensity * (lorentz(omega - l.brillouin_shift, l.brillouin_width) +
                                  lorentz(omega + l.brillouin_shift, l.brillouin_width));
}

double hard_sphere_viscosity(double T, double mass, double diameter, double k_B) {
  return 1.016 * (5.0 / (16.0 * diameter * diameter)) * std::sqrt(mass * k_B * T / std::numbers::pi);
}

double hard_sphere_conductivity(double T, double mass, double diameter, double k_B) {
  return 1.025 * (75.0 * k_B / (64.0 * diameter * diameter)) * std::sqrt(k_B * T / (std::numbers::pi * mass));
}

double hard_sphere_mean_free_path(double number_density, double diameter) {
  return 1.0 / (std::numbers::sqrt2 * std::numbers::pi * number_density * diameter * diameter);
}

LinearizedGas hard_sphere_gas(double rho0, double T0, double mass, double diameter, double k_B) {
  LinearizedGas gas;
  gas.rho0 = rho0;
  gas.T0 = T0;
  gas.mass = mass;
  gas.k_B = k_B;
  gas.eta = hard_sphere_viscosity(T0, mass, diameter, k_B);
  gas.kappa = hard_sphere_conductivity(T0, mass, diameter, k_B);
  gas.zeta = 0.0;
  gas.validate();
  return gas;
}

}  // namespace fluctus::analysis
