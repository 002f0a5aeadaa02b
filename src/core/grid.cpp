#include "fluctus/core/grid.hpp"

#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

Grid::Grid(std::array<int, 3> cells, std::array<double, 3> length, std::array<double, 3> origin)
    : cells_(cells), length_(length), origin_(origin) {
  static constexpr const char* kAxis = "xyz";
  for (int d = 0; d < 3; ++d) {
    if (cells_[d] < 1)
      throw Error(ErrorKind::kConfig, "Grid",
                  std::string("cell count along ") + kAxis[d] + " must be >= 1, got " +
                      std::to_string(cells_[d]));
    if (!(length_[d] > 0.0) || !std::isfinite(length_[d]))
      throw Error(ErrorKind::kConfig, "Grid",
                  std::string("length along ") + kAxis[d] + " must be positive and finite");
  }
}

}  // namespace fluctus::core
