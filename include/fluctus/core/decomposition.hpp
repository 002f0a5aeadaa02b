/// \file decomposition.hpp
/// \brief Cartesian block decomposition of the Grid over MPI ranks, and halo exchange.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/grid.hpp"

namespace fluctus::core {

/// \brief Splits the grid into equal blocks, one per rank, on a Cartesian
/// process grid (inactive directions are never split), and fills ghost layers
/// of fields from neighbouring ranks or, across periodic faces, from the other
/// side. Non-periodic domain faces leave ghosts to the boundary conditions.
class Decomposition {
 public:
  /// \param ranks ranks per direction; 0 lets the decomposition choose
  ///        (the split with the least halo surface whose blocks divide the cells).
  /// \throws Error (kConfig) when the grid cannot be split as asked.
  Decomposition(const Grid& grid, Comm comm, std::array<bool, 3> periodic,
                std::array<int, 3> ranks = {0, 0, 0});
  ~Decomposition();
  Decomposition(const Decomposition&) = delete;
  Decomposition& operator=(const Decomposition&) = delete;

  /// \brief The process grid for `nranks` ranks, or an Error saying why there is
  /// none (not a divisor, an inactive direction asked to split, ...).
  [[nodiscard]] static std::array<int, 3> choose_ranks(const Grid& grid, int nranks,
                                                       std::array<int, 3> requested);

  [[nodiscard]] const Grid& grid() const { return grid_; }
  [[nodiscard]] Comm comm() const { return comm_; }
  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }
  [[nodiscard]] const std::array<int, 3>& ranks() const { return dims_; }
  [[nodiscard]] const std::array<int, 3>& coords() const { return coords_; }
  [[nodiscard]] bool periodic(int d) const { return periodic_[d]; }
  [[nodiscard]] const std::array<bool, 3>& periodic() const { return periodic_; }
  /// \brief This rank's cells in global indices.
  [[nodiscard]] const Box& local_box() const { return box_; }
  /// \brief The cells of any rank (by its rank in comm()).
  [[nodiscard]] Box box_of(int rank) const;
  /// \brief Rank across the low (side 0) or high (side 1) face along d; -1 if
  /// that face is a non-periodic domain face.
  [[nodiscard]] int neighbor(int d, int side) const { return neighbor_[d][side]; }
  /// \brief True if this rank's low/high face along d lies on a non-periodic domain face.
  [[nodiscard]] bool on_domain_boundary(int d, int side) const { return neighbor_[d][side] < 0; }

  /// \brief Layout of a field on this rank; `ghost` is clipped to 0 in inactive directions.
  [[nodiscard]] FieldLayout layout(int ghost, Centering centering = Centering::cell()) const;
  /// \brief A zero-filled field of the given components on this rank.
  [[nodiscard]] Field make_field(std::vector<std::string> names, int ghost,
                                 Centering centering = Centering::cell()) const;
  /// \brief Global number of values of a field with this centering along d
  /// (cells, plus the top face on a non-periodic staggered direction).
  [[nodiscard]] std::array<int, 3> global_extent(Centering centering) const;

  /// \brief Fills every ghost value of `f` (all components, corners included)
  /// from the owning rank. Collective; allocation-free after the first call for
  /// a given field size.
  void exchange_halos(Field& f) const;

 private:
  Grid grid_;
  Comm comm_;
  int rank_ = 0;
  int size_ = 1;
  std::array<bool, 3> periodic_;
  std::array<int, 3> dims_{1, 1, 1};
  std::array<int, 3> coords_{0, 0, 0};
  std::array<std::array<int, 2>, 3> neighbor_{};
  Box box_;
  mutable std::vector<double> send_, recv_;
#if FLUCTUS_HAVE_MPI
  MPI_Comm cart_ = MPI_COMM_NULL;
  MPI_Comm control_ = MPI_COMM_NULL;  // cart_'s duplicate for Comm::agree
#endif
};

}  // namespace fluctus::core
