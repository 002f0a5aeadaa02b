/// \file id_order.hpp
/// \brief A cell's particles in id order, for sums that round the same way on any rank count (private).
#pragma once

#include <cstdint>
#include <iterator>
#include <vector>

#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles::detail {

// A cell's slots in id order, so that the sums (rounded in that order) are the
// same however the cell's particles are stored, on any rank count. Cells of
// up to 64 particles use a buffer on the stack, larger ones a vector that
// keeps its capacity between cells.
struct IdOrder {
  std::uint32_t small[64];
  std::vector<std::uint32_t> large;
  const std::uint32_t* of(const ParticleStore& store, std::size_t c) {
    std::uint32_t* out = small;
    if (store.cell_count(c) > std::size(small)) {
      if (large.size() < store.cell_count(c)) large.resize(2 * store.cell_count(c));
      out = large.data();
    }
    store.cell_id_order(c, out);
    return out;
  }
};

}  // namespace fluctus::particles::detail
