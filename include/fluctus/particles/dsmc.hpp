/// \file dsmc.hpp
/// \brief The particle-fluid engine: stream, boundaries, sort, collide (docs/theory.md §P3.1).
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/migration.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/particles/particle_store.hpp"
#include "fluctus/particles/stream_hook.hpp"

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
///
/// Two ways to build one: on a whole grid (one process, the original API), or
/// on a ParticleDomain (MPI): the rank then holds the particles of its block,
/// streams them in the global box (walls and periodic wraps are global),
/// migrates them to the owners of their cells (sort() = migrate + sort), and
/// collides its own cells with random numbers keyed by global cell ids. With
/// particle ids assigned independently of the rank count, the states are
/// bitwise the same on any number of ranks.
class Dsmc {
 public:
  /// \param model the collision model (nullptr: no collisions, free molecular flow)
  Dsmc(const core::Grid& cells, const DomainBoundaries& bc, const DsmcParams& params,
       std::unique_ptr<CollisionModel> model, const core::Rng& rng);
  /// \brief The MPI engine on this rank's block of `domain`; the model must be
  /// built on domain.local_cells(). `bc` holds the faces of the global box.
  Dsmc(const ParticleDomain& domain, const DomainBoundaries& bc, const DsmcParams& params,
       std::unique_ptr<CollisionModel> model, const core::Rng& rng);

  [[nodiscard]] ParticleStore& store() { return store_; }
  [[nodiscard]] const ParticleStore& store() const { return store_; }
  /// \brief The cells this engine sorts and collides (this rank's block on a ParticleDomain).
  [[nodiscard]] const core::Grid& cells() const { return cells_; }
  /// \brief The cells particles stream in: the region's on a ParticleDomain
  /// (ParticleDomain::region_cells(), the whole grid by default), == cells() on one process.
  [[nodiscard]] const core::Grid& global_cells() const { return global_cells_; }
  /// \brief The faces the particles meet: on a ParticleDomain, those of its
  /// region (ParticleDomain::region_boundaries: open inside the grid).
  [[nodiscard]] const DomainBoundaries& boundaries() const { return bc_; }
  /// \brief The domain of an MPI engine, nullptr for one built on a grid.
  [[nodiscard]] const ParticleDomain* domain() const { return domain_.get(); }
  /// \brief Global id of local linear cell c.
  [[nodiscard]] std::uint64_t global_cell_id(std::size_t c) const {
    return domain_ ? domain_->global_cell_id(c) : c;
  }
  [[nodiscard]] const DsmcParams& params() const { return params_; }
  [[nodiscard]] const CollisionModel* model() const { return model_.get(); }
  /// \brief Steps taken so far (the number keying the next step's random numbers).
  [[nodiscard]] std::uint64_t step_count() const { return step_; }

  /// \brief Counts every face crossing of the following stream() calls on
  /// `tally` (nullptr: none; not owned). Its grid must cover global_cells() (the region);
  /// on many ranks each rank tallies its own particles (sum them to get Φ_p).
  void set_face_tally(FaceTally* tally) { tally_ = tally; }
  [[nodiscard]] FaceTally* face_tally() const { return tally_; }

  /// \brief Bodies that move and collide with the particles within each
  /// stream() (the structures module's; nullptr: none; not owned). With a
  /// hook the collision sweep takes its cut cells (only the cell-based
  /// "dsmc" model can), and no face may be open.
  void set_stream_hook(StreamHook* hook);
  [[nodiscard]] StreamHook* stream_hook() const { return hook_; }

  /// \brief The phases of one step, for timing; step() calls them in order.
  StreamStats stream(double dt);
  /// \brief Sort by cell; on a ParticleDomain first migrate the particles to
  /// the owners of their cells (collective).
  void sort();
  CollisionStats collide(double dt);
  /// \brief One full step of length dt (time units): stream, sort, collide; then step_count() + 1.
  CollisionStats step(double dt);

  /// \brief Collisions and candidates since construction.
  [[nodiscard]] const CollisionStats& collision_totals() const { return total_; }
  /// \brief Particles sent and received by migration since construction (this rank).
  [[nodiscard]] const MigrationStats& migration_totals() const { return migrated_; }
  /// \brief Sets the step counter (a restart continues the random-number stream;
  /// a caller running K substeps per step of its own sets each substep's key,
  /// sim::particle_step_key). The random numbers take it as 32 bits: stream()
  /// and collide() throw Error (kRuntime) for a count past 2^32 − 1.
  void set_step_count(std::uint64_t step) { step_ = step; }
  /// \brief Sets the collision totals (restart).
  void set_collision_totals(const CollisionStats& totals) { total_ = totals; }
  /// \brief The collision model, for restoring its state.
  [[nodiscard]] CollisionModel* model() { return model_.get(); }
  /// \brief Moves the region of the ParticleDomain by whole hydro cells
  /// (ParticleDomain::shift): the particles in cells the region leaves are
  /// removed (a caller that needs their sums takes them first), those in the
  /// cells it keeps stay with the cells' owners, and the collision model keeps
  /// the state of every cell still in the region (CollisionModel::remap_cells;
  /// newly covered cells start fresh, and empty: the caller fills them).
  /// Collective (the store is sorted again). Returns the particles removed on this rank.
  /// \throws Error (kConfig) for a region leaving the grid (nothing changes), or without a domain
  std::size_t shift_region(const std::array<int, 3>& hydro_cells);
  /// \brief Memory per particle in bytes: the store's (ParticleStore::bytes_per_particle)
  /// plus the model's per-cell state and scratch divided by the particles.
  [[nodiscard]] double bytes_per_particle() const;

 private:
  // Cells, grids and faces from domain_ (after construction or a shift).
  void adopt_domain();
  // step_ as the 32-bit step of the random numbers (throws past 2^32 − 1).
  [[nodiscard]] std::uint32_t step_key() const;

  core::Grid cells_;
  core::Grid global_cells_;
  std::unique_ptr<ParticleDomain> domain_;
  std::unique_ptr<Migrator> migrator_;
  DomainBoundaries bc_;
  DomainBoundaries grid_bc_;  // the global box's faces (bc_ is the region's)
  DsmcParams params_;
  std::unique_ptr<CollisionModel> model_;
  core::Rng rng_;
  CellIndexer indexer_;
  ParticleStore store_;
  std::uint64_t step_ = 0;
  FaceTally* tally_ = nullptr;
  StreamHook* hook_ = nullptr;
  CollisionStats total_;
  MigrationStats migrated_;
  // On one rank of several: the particles the last stream() moved out of the
  // rank's block (valid until the next sort(), and only while the store's
  // cells stay recorded).
  std::vector<std::uint32_t> leavers_;
  bool leavers_listed_ = false;
};

}  // namespace fluctus::particles
