/// \file particle_domain.hpp
/// \brief Which rank owns which particle cell: the hydro decomposition refined
/// into particle cells, the region of hydro cells the particles live in, and
/// global cell ids for the random numbers.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/particles/boundary.hpp"

namespace fluctus::particles {

/// \brief The particle cells of a run and their owners (one grid: particle cells are hydro cells or a fixed refinement of them).
///
/// The particle cells refine the hydro cells of a core::Decomposition by an
/// integer factor per active direction, and a rank owns the particle cells of
/// its hydro block, so the particles of a hydro cell always live on the rank
/// that owns the cell. Cell indices here are GLOBAL particle-cell indices;
/// local linear cell c of local_cells() has the global id global_cell_id(c)
/// (core::Grid::cell_id of global_cells()), the id its random numbers are keyed by.
///
/// The particles live in a region: a box of whole hydro cells, the whole grid
/// by default (docs/theory.md "The particle region"). A rank's particle block
/// is its hydro block ∩ the region, possibly empty (empty(): it then holds no
/// particle, and still takes part in every collective call). The engine
/// streams, sorts and migrates on region_cells(), whose faces inside the grid
/// are open (region_boundaries()); the cell ids stay those of the whole grid,
/// so a cell keeps its random numbers wherever the region is. shift() moves
/// the region by whole hydro cells; a cell never changes its owner.
///
/// The local and region grids have exactly the global cell size (the same
/// bits: a collision model's N_ef π d² Δt / (2 V_c) must not depend on the
/// split), and their origins at their low corners; cell assignment always
/// goes through region_cells() (CellIndexer), never through a local origin.
class ParticleDomain {
 public:
  /// \param refinement particle cells per hydro cell along each direction
  ///        (inactive directions are never refined)
  /// \param region the region in global hydro-cell indices (none: the whole grid)
  /// \throws Error (kConfig) for a region that is empty or leaves the grid. Collective: no (local).
  explicit ParticleDomain(const core::Decomposition& decomposition, std::array<int, 3> refinement = {1, 1, 1},
                          const std::optional<core::Box>& region = std::nullopt);

  /// \brief The particle cells of the whole grid (their ids key the random numbers).
  [[nodiscard]] const core::Grid& global_cells() const { return global_; }
  /// \brief The region in global hydro-cell indices.
  [[nodiscard]] const core::Box& region() const { return region_; }
  /// \brief Whether the region is the whole grid.
  [[nodiscard]] bool whole_grid() const { return region_box_ == global_.box(); }
  /// \brief The region's particle cells as a grid (== global_cells() for the whole grid).
  [[nodiscard]] const core::Grid& region_cells() const { return region_cells_; }
  /// \brief The region in global particle-cell indices.
  [[nodiscard]] const core::Box& region_box() const { return region_box_; }
  /// \brief This rank's particle cells as a grid of their own (origin at the
  /// block's corner; one cell at the region's corner, holding nothing, when empty()).
  [[nodiscard]] const core::Grid& local_cells() const { return local_; }
  /// \brief This rank's particle cells in global indices (n = 0 along some direction when empty()).
  [[nodiscard]] const core::Box& local_box() const { return box_; }
  /// \brief This rank's particle cells in the indices of region_cells().
  [[nodiscard]] const core::Box& block() const { return block_box_; }
  /// \brief Whether this rank holds no particle cell.
  [[nodiscard]] bool empty() const { return box_.count() == 0; }
  /// \brief Particle cells on this rank (0 when empty()).
  [[nodiscard]] std::size_t num_local_cells() const { return static_cast<std::size_t>(box_.count()); }
  [[nodiscard]] const std::array<int, 3>& refinement() const { return refinement_; }
  [[nodiscard]] core::Comm comm() const { return comm_; }
  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }

  /// \brief The rank that owns global particle cell (i, j, k) (indices in range).
  [[nodiscard]] int owner(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t c0 = i / block_[0], c1 = j / block_[1], c2 = k / block_[2];
    return static_cast<int>(c0 + dims_[0] * (c1 + dims_[1] * c2));
  }
  /// \brief The rank that owns cell (i, j, k) of region_cells().
  [[nodiscard]] int region_owner(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return owner(i + region_box_.lo[0], j + region_box_.lo[1], k + region_box_.lo[2]);
  }
  /// \brief Global linear id of local linear cell c (x fastest).
  [[nodiscard]] std::uint64_t global_cell_id(std::size_t c) const;
  /// \brief The local linear cell of global id `id`, none if this rank does not hold it.
  [[nodiscard]] std::optional<std::size_t> local_cell_of(std::uint64_t id) const;

  /// \brief Whether every rank's block is its whole hydro block or empty:
  /// the region's faces lie on rank-block faces along every split direction
  /// (the same answer on every rank).
  [[nodiscard]] bool region_of_whole_blocks() const;
  /// \brief The faces of the region: those on the grid's faces as in `bc` (a
  /// periodic direction stays periodic only if the region spans it), those
  /// inside the grid open (BoundaryKind::kOpen: a particle crossing one is removed).
  [[nodiscard]] DomainBoundaries region_boundaries(const DomainBoundaries& bc) const;
  /// \brief Moves the region by `hydro_cells` whole hydro cells per direction.
  /// \throws Error (kConfig) if it would leave the grid (the domain is then unchanged)
  void shift(const std::array<int, 3>& hydro_cells);

 private:
  void set_region(const core::Box& region);

  core::Grid global_;
  core::Grid region_cells_;
  core::Grid local_;
  core::Box region_;
  core::Box region_box_;
  core::Box box_;
  core::Box block_box_;
  core::Box hydro_block_;  // this rank's hydro cells (global hydro indices)
  std::array<int, 3> refinement_;
  std::array<std::int64_t, 3> block_{1, 1, 1};  // particle cells per rank's hydro block along d
  std::array<std::int64_t, 3> dims_{1, 1, 1};   // ranks along d
  core::Comm comm_;
  int rank_ = 0;
  int size_ = 1;
};

}  // namespace fluctus::particles
