/// \file particle_domain.hpp
/// \brief Which rank owns which particle cell: the hydro decomposition refined
/// into particle cells, with global cell ids for the random numbers.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/grid.hpp"

namespace fluctus::particles {

/// \brief The particle cells of a run and their owners (DESIGN.md: "one grid").
///
/// The particle cells refine the hydro cells of a core::Decomposition by an
/// integer factor per active direction, and a rank owns the particle cells of
/// its hydro block, so the particles of a hydro cell always live on the rank
/// that owns the cell. Cell indices here are GLOBAL particle-cell indices;
/// local linear cell c of local_cells() has the global id global_cell_id(c)
/// (core::Grid::cell_id of global_cells()), the id its random numbers are keyed by.
///
/// The local grid has exactly the global cell size (the same bits: a
/// collision model's N_ef π d² Δt / (2 V_c) must not depend on the split),
/// and its origin at the block's low corner; cell assignment always goes
/// through the global grid (cell_index), never through the local origin.
class ParticleDomain {
 public:
  /// \param refinement particle cells per hydro cell along each direction
  ///        (inactive directions are never refined). Collective: no (local).
  explicit ParticleDomain(const core::Decomposition& decomposition,
                          std::array<int, 3> refinement = {1, 1, 1});

  /// \brief The particle cells of the whole domain.
  [[nodiscard]] const core::Grid& global_cells() const { return global_; }
  /// \brief This rank's particle cells as a grid of their own (origin at the block's corner).
  [[nodiscard]] const core::Grid& local_cells() const { return local_; }
  /// \brief This rank's particle cells in global indices.
  [[nodiscard]] const core::Box& local_box() const { return box_; }
  [[nodiscard]] const std::array<int, 3>& refinement() const { return refinement_; }
  [[nodiscard]] core::Comm comm() const { return comm_; }
  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }

  /// \brief The rank that owns global particle cell (i, j, k) (indices in range).
  [[nodiscard]] int owner(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t c0 = i / block_[0], c1 = j / block_[1], c2 = k / block_[2];
    return static_cast<int>(c0 + dims_[0] * (c1 + dims_[1] * c2));
  }
  /// \brief Global linear id of local linear cell c (x fastest).
  [[nodiscard]] std::uint64_t global_cell_id(std::size_t c) const;
  /// \brief The local linear cell of global id `id`, none if this rank does not hold it.
  [[nodiscard]] std::optional<std::size_t> local_cell_of(std::uint64_t id) const;

 private:
  core::Grid global_;
  core::Grid local_;
  core::Box box_;
  std::array<int, 3> refinement_;
  std::array<std::int64_t, 3> block_{1, 1, 1};  // particle cells per rank along d
  std::array<std::int64_t, 3> dims_{1, 1, 1};   // ranks along d
  core::Comm comm_;
  int rank_ = 0;
  int size_ = 1;
};

}  // namespace fluctus::particles
