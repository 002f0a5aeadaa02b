/// \file solver.hpp
/// \brief The per-step interface shared by the continuum LLNS schemes
/// (CollocatedRK3, StaggeredRK3): one virtual call per step or per sweep,
/// never per cell.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "fluctus/core/field.hpp"

namespace fluctus::llns {

struct LlnsParams;
class FluxRegister;

/// \brief A fluctuating compressible Navier–Stokes scheme advancing the
/// conserved state U = (ρ, j, E[, ρc]) stored in one cell-layout field; where
/// each component sits (cell centres or faces) is the scheme's (centering()).
class Solver {
 public:
  virtual ~Solver() = default;

  /// \brief The scheme's deck name ("collocated", "staggered").
  [[nodiscard]] virtual std::string scheme() const = 0;
  /// \brief The run's seed: the key of every stochastic flux.
  virtual void set_seed(std::uint32_t seed) = 0;
  /// \brief A zero state with the solver's layout (5 components, 6 with the concentration).
  [[nodiscard]] virtual core::Field make_state() const = 0;
  /// \brief One step of length dt (time units) from step number `step` (keys the noise). Collective.
  virtual void advance(core::Field& U, double dt, std::int64_t step) = 0;
  /// \brief Largest stable dt estimate times cfl (time units); collective.
  [[nodiscard]] virtual double stable_dt(const core::Field& U, double cfl) const = 0;
  [[nodiscard]] virtual const LlnsParams& params() const = 0;
  /// \brief Conserved components of the state: 5, or 6 with the concentration.
  [[nodiscard]] virtual int num_components() const = 0;
  /// \brief The register of the fluxes through chosen faces over the last step
  /// (empty until faces are set).
  [[nodiscard]] virtual FluxRegister& flux_register() = 0;
  [[nodiscard]] virtual const FluxRegister& flux_register() const = 0;
  /// \brief Cumulative time spent drawing random numbers, in fluxes, in halo exchange (s).
  [[nodiscard]] virtual std::array<double, 3> phase_seconds() const = 0;
  /// \brief Where component `component` of the state sits: the cell centre, or
  /// (staggered momentum) the low face of the cell along its direction.
  [[nodiscard]] virtual core::Centering centering(int component) const = 0;
  /// \brief Fills the ghost layers of U (halo exchange, then the boundary
  /// conditions); collective. advance() does this itself; call it before reading
  /// values next to a rank's top faces (cell_fields of the staggered scheme).
  virtual void fill_ghosts(core::Field& U) const = 0;
  /// \brief Cell-centred derived fields on the owned cells of `out` (components
  /// T, v_x, v_y, v_z[, c]; energy, length/time, 1): the staggered scheme uses
  /// the cell velocity v̄ from the two faces (needs U's ghosts, see fill_ghosts).
  virtual void cell_fields(const core::Field& U, core::Field& out) const = 0;
};

}  // namespace fluctus::llns
