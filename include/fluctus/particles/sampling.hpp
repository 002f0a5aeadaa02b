/// \file sampling.hpp
/// \brief Hydrodynamic fields of the particle fluid on its cells: instantaneous and averaged.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief Component names of a sampled field: mass density ρ, momentum
/// density j = ρv (three components) and total energy density E = Σ m v²/2 / V.
[[nodiscard]] const std::vector<std::string>& hydro_component_names();

/// \brief A zero field with the components of hydro_component_names() on every
/// cell of `cells` (one rank, no ghosts).
[[nodiscard]] core::Field make_hydro_field(const core::Grid& cells);

/// \brief The instantaneous (ρ, jx, jy, jz, E) of every cell, each particle
/// standing for N_ef molecules of mass m: ρ = N_c N_ef m / V_c,
/// j = N_ef m Σ v / V_c, E = N_ef m Σ v²/2 / V_c (mass, momentum, energy per
/// volume). Requires store.sorted() on `cells`.
void sample_hydro(const ParticleStore& store, const core::Grid& cells, double mass, double n_eff,
                  core::Field& out);

/// \brief Component names of sample_onto_hydro: ρ, jx, jy, jz, E as in
/// hydro_component_names(), then ρ₁, the mass density of species 1.
[[nodiscard]] const std::vector<std::string>& hydro_species_component_names();

/// \brief The instantaneous (ρ, jx, jy, jz, E, ρ₁) of every HYDRO cell of
/// `out` (a field on this rank's hydro block, ghosts untouched), from the
/// particles of the particle cells `cells` that refine it by `refinement`
/// (particle cell (i, j, k) lies in hydro cell (i / f_x, j / f_y, k / f_z)).
/// Each particle stands for N_ef molecules of mass m; the volume is the
/// hydro cell's (f_x f_y f_z particle cells). Requires store.sorted() on `cells`.
/// With a particle region (ParticleDomain), the particle cells cover part of
/// the block: they start at hydro cell `offset` of `out` (local indices), and
/// the hydro cells outside them get zero.
void sample_onto_hydro(const ParticleStore& store, const core::Grid& cells, const std::array<int, 3>& refinement,
                       double mass, double n_eff, core::Field& out, const std::array<int, 3>& offset = {0, 0, 0});

/// \brief Accumulates sample_hydro over many steps and gives the averages.
class HydroSampler {
 public:
  HydroSampler(const core::Grid& cells, double mass, double n_eff);

  /// \brief Adds one instantaneous sample (store sorted on the sampler's cells).
  void accumulate(const ParticleStore& store);
  [[nodiscard]] std::int64_t samples() const { return samples_; }
  /// \brief The average of the accumulated samples, per cell and component.
  [[nodiscard]] core::Field average() const;
  /// \brief Mean number of simulation particles per cell over the samples.
  [[nodiscard]] double mean_count(std::int64_t cell) const;
  void reset();

 private:
  core::Grid cells_;
  double mass_, n_eff_;
  core::Field sum_;
  core::Field scratch_;
  std::int64_t samples_ = 0;
};

}  // namespace fluctus::particles
