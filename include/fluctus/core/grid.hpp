/// \file grid.hpp
/// \brief The global Cartesian cell box shared by the continuum and particle solvers.
#pragma once

#include <array>
#include <cstdint>

namespace fluctus::core {

/// \brief Index box [lo, lo + n) in global cell indices.
struct Box {
  std::array<int, 3> lo{0, 0, 0};
  std::array<int, 3> n{1, 1, 1};

  [[nodiscard]] std::int64_t count() const {
    return static_cast<std::int64_t>(n[0]) * n[1] * n[2];
  }
  [[nodiscard]] bool contains(int i, int j, int k) const {
    return i >= lo[0] && i < lo[0] + n[0] && j >= lo[1] && j < lo[1] + n[1] && k >= lo[2] &&
           k < lo[2] + n[2];
  }
  friend bool operator==(const Box&, const Box&) = default;
};

/// \brief The global grid: cell counts, physical lengths and origin per
/// direction (x, y, z). A direction with one cell is inactive: it carries no
/// fluxes and no ghost cells, and its length is the thickness of the slab
/// (so cell volumes stay three-dimensional).
class Grid {
 public:
  /// \param cells  cells per direction, each >= 1
  /// \param length box length per direction (reduced units), each > 0
  /// \param origin coordinate of the low corner
  Grid(std::array<int, 3> cells, std::array<double, 3> length,
       std::array<double, 3> origin = {0.0, 0.0, 0.0});

  [[nodiscard]] int cells(int d) const { return cells_[d]; }
  [[nodiscard]] const std::array<int, 3>& cells() const { return cells_; }
  [[nodiscard]] double length(int d) const { return length_[d]; }
  [[nodiscard]] double origin(int d) const { return origin_[d]; }
  /// \brief Cell size along d (length units).
  [[nodiscard]] double dx(int d) const { return length_[d] / cells_[d]; }
  [[nodiscard]] bool active(int d) const { return cells_[d] > 1; }
  /// \brief Number of active directions (0-3).
  [[nodiscard]] int dimension() const { return int(active(0)) + int(active(1)) + int(active(2)); }
  /// \brief Volume of one cell, ΔV = Δx Δy Δz (volume units).
  [[nodiscard]] double cell_volume() const { return dx(0) * dx(1) * dx(2); }
  [[nodiscard]] double volume() const { return length_[0] * length_[1] * length_[2]; }
  [[nodiscard]] std::int64_t num_cells() const {
    return static_cast<std::int64_t>(cells_[0]) * cells_[1] * cells_[2];
  }
  /// \brief Centre of global cell i along d.
  [[nodiscard]] double cell_center(int d, int i) const { return origin_[d] + (i + 0.5) * dx(d); }
  /// \brief Global linear cell id, x fastest: the id every random number of a cell is keyed by.
  [[nodiscard]] std::int64_t cell_id(int i, int j, int k) const {
    return (static_cast<std::int64_t>(k) * cells_[1] + j) * cells_[0] + i;
  }
  [[nodiscard]] Box box() const { return Box{{0, 0, 0}, cells_}; }

 private:
  std::array<int, 3> cells_;
  std::array<double, 3> length_;
  std::array<double, 3> origin_;
};

}  // namespace fluctus::core
