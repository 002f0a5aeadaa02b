/// \file landau_placzek.hpp
/// \brief Continuum hydrodynamic theory curves: sound speed, the Rayleigh,
/// Brillouin and shear widths, the static structure factors and the
/// Landau–Placzek dynamic structure factor (docs/theory.md §P2.5), and the
/// hard-sphere Chapman–Enskog transport coefficients (docs/theory.md §P1).
#pragma once

#include "fluctus/analysis/linearized_gas.hpp"

namespace fluctus::analysis {

/// \brief Adiabatic sound speed c_s = √(γ k_B T0/m) (length/time).
[[nodiscard]] double sound_speed(const LinearizedGas& gas);
/// \brief Isothermal sound speed c_T = √(k_B T0/m) (length/time).
[[nodiscard]] double isothermal_sound_speed(const LinearizedGas& gas);
/// \brief Kinematic viscosity ν = η/ρ0 (length²/time).
[[nodiscard]] double kinematic_viscosity(const LinearizedGas& gas);
/// \brief Thermal diffusivity D_T = κ/(ρ0 c_p) (length²/time).
[[nodiscard]] double thermal_diffusivity(const LinearizedGas& gas);
/// \brief Sound attenuation Γ = ½[(4η/3 + ζ)/ρ0 + (γ − 1) D_T] (length²/time).
[[nodiscard]] double sound_attenuation(const LinearizedGas& gas);

/// \brief Half width of the Rayleigh (entropy) line, D_T k² (1/time); k in 1/length.
[[nodiscard]] double rayleigh_width(const LinearizedGas& gas, double k);
/// \brief Half width of each Brillouin (sound) line, Γ k² (1/time).
[[nodiscard]] double brillouin_width(const LinearizedGas& gas, double k);
/// \brief Decay rate of a shear wave, ν k² (1/time).
[[nodiscard]] double shear_decay_rate(const LinearizedGas& gas, double k);

/// \brief Continuum static structure factors at equilibrium (docs/theory.md §P2.5),
/// δÛ_k = (ΔV/√V) Σ_j δU_j e^{−ik·x_j}; all k-independent.
struct StaticStructureFactors {
  double rho_rho = 0.0;  ///< S_ρρ = ρ0 k_B T0/c_T² = ρ0 m (mass²/length³)
  double v_v = 0.0;      ///< S_vv = k_B T0/ρ0, per component
  double T_T = 0.0;      ///< S_TT = k_B T0²/(ρ0 c_v)
  double j_j = 0.0;      ///< S_jj = ρ0 k_B T0, per component
  double E_E = 0.0;      ///< S_EE = e0² ρ0 m + ρ0 c_v k_B T0²
  double rho_E = 0.0;    ///< S_ρE = e0 ρ0 m
};

/// \brief The continuum static structure factors of `gas`.
[[nodiscard]] StaticStructureFactors continuum_structure_factors(const LinearizedGas& gas);

/// \brief The three lines of the Landau–Placzek S_ρρ(k, ω) at one k.
struct LandauPlaczekLines {
  double rayleigh_intensity = 0.0;    ///< I_R = S_ρρ (γ − 1)/γ (area ∫ dω/2π of the central line)
  double brillouin_intensity = 0.0;   ///< I_B = S_ρρ/(2γ), area of each Brillouin line
  double rayleigh_width = 0.0;        ///< D_T k² (1/time)
  double brillouin_width = 0.0;       ///< Γ k² (1/time)
  double brillouin_shift = 0.0;       ///< c_s k (rad/time)
};

/// \brief The line parameters at wavenumber |k| (1/length); I_R/(2 I_B) = γ − 1.
[[nodiscard]] LandauPlaczekLines landau_placzek_lines(const LinearizedGas& gas, double k);

/// \brief Landau–Placzek density dynamic structure factor (three Lorentzians,
/// the small-k hydrodynamic form without the asymmetric correction term):
/// S(k,ω) = I_R 2D_Tk²/(ω² + (D_Tk²)²) + I_B Σ_± 2Γk²/((ω ∓ c_sk)² + (Γk²)²),
/// normalised so that ∫ S dω/2π = S_ρρ; k in 1/length, ω in rad/time.
[[nodiscard]] double landau_placzek_density(const LinearizedGas& gas, double k, double omega);

/// \brief Hard-sphere shear viscosity, first Sonine correction:
/// η = 1.016 (5/(16 d²)) √(m k_B T/π) (docs/theory.md §P1).
[[nodiscard]] double hard_sphere_viscosity(double T, double mass, double diameter, double k_B = 1.0);
/// \brief Hard-sphere thermal conductivity κ = 1.025 (75 k_B/(64 d²)) √(k_B T/(π m)).
[[nodiscard]] double hard_sphere_conductivity(double T, double mass, double diameter, double k_B = 1.0);
/// \brief Hard-sphere mean free path λ = 1/(√2 π n d²); n in 1/length³.
[[nodiscard]] double hard_sphere_mean_free_path(double number_density, double diameter);
/// \brief A dilute hard-sphere gas at (ρ0, T0): η, κ from the formulas above, ζ = 0.
[[nodiscard]] LinearizedGas hard_sphere_gas(double rho0, double T0, double mass, double diameter,
                                            double k_B = 1.0);

}  // namespace fluctus::analysis
