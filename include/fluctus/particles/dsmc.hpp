/// \file dsmc.hpp
/// \brief The particle-fluid engine: stream, boundaries, sort, collide (PHYSICS.md §3.1).
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief Particle cells that refine a hydro grid by an integer factor per
/// active direction (1: the hydro cells themselves). Inactive directions stay one cell.
[[nodiscard]] core::Grid refine(const core::Grid& hydro, std::array<int, 3> factor);

/// \brief Conserved totals of the particles (this rank), each particle of mass m.
struct ParticleTotals {
  std::array<double, 3> momentum{0, 0, 0};  ///< Σ m v (momentum units)
  double kinetic_energy = 0;                ///< Σ m v²/2 (energy units)
  std::size_t count = 0;
};

/// \brief Σ m v and Σ m v²/2 over the store.
[[nodiscard]] ParticleTotals totals(const ParticleStore& store, double mass);

/// \brief A DSMC gas on a box of cells: owns the particles and the collision
/// model; one step() is stream (with boundaries), sort by cell, collide.
/// The step number keys every random number of the step.
class Dsmc {
 public:
  /// \param model the collision model (nullptr: no collisions, free molecular flow)
  Dsmc(const core::Grid& cells, const DomainBoundaries& bc, const DsmcParams& params,
       std::unique_ptr<CollisionModel> model, const core::Rng& rng);

  [[nodiscard]] ParticleStore& store() { return store_; }
  [[nodiscard]] const ParticleStore& store() const { return store_; }
  [[nodiscard]] const core::Grid& cells() const { return cells_; }
  [[nodiscard]] const DsmcParams& params() const { return params_; }
  [[nodiscard]] const CollisionModel* model() const { return model_.get(); }
  /// \brief Steps taken so far (the number keying the next step's random numbers).
  [[nodiscard]] std::uint64_t step_count() const { return step_; }

  /// \brief The phases of one step, for timing; step() calls them in order.
  StreamStats stream(double dt);
  void sort();
  CollisionStats collide(double dt);
  /// \brief One full step of length dt (time units): stream, sort, collide; then step_count() + 1.
  CollisionStats step(double dt);

  /// \brief Collisions and candidates since construction.
  [[nodiscard]] const CollisionStats& collision_totals() const { return total_; }
  /// \brief Memory per particle in bytes: the store's (ParticleStore::bytes_per_particle)
  /// plus the model's per-cell state divided by the particles.
  [[nodiscard]] double bytes_per_particle() const;

 private:
  core::Grid cells_;
  DomainBoundaries bc_;
  DsmcParams params_;
  std::unique_ptr<CollisionModel> model_;
  core::Rng rng_;
  CellIndexer indexer_;
  ParticleStore store_;
  std::uint64_t step_ = 0;
  CollisionStats total_;
};

}  // namespace fluctus::particles
