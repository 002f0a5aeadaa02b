/// \file particle_store.cpp
/// \brief ParticleStore: capacity management and the out-of-place counting sort.
#include "fluctus/particles/particle_store.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

CellIndexer::CellIndexer(const core::Grid& cells) {
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    lo_[u] = cells.origin(d);
    inv_dx_[u] = 1.0 / cells.dx(d);
    n_[u] = cells.cells(d);
  }
  num_cells_ = static_cast<std::size_t>(cells.num_cells());
  if (cells.num_cells() > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorKind::kConfig, "particles", "more than 2^32 particle cells on one rank");
}

ParticleStore::ParticleStore(std::size_t num_cells)
    : offsets_(num_cells + 1, 0), cursor_(num_cells, 0), num_cells_(num_cells) {}

void ParticleStore::grow(std::size_t n) {
  // 32-bit sort keys and cell offsets: one rank holds fewer than 2^32 particles.
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorKind::kRuntime, "particles",
                "ParticleStore: " + std::to_string(n) + " particles exceed 2^32 - 1 on one rank");
  for (auto& a : x_) a.resize(n);
  for (auto& a : v_) a.resize(n);
  id_.resize(n);
  species_.resize(n);
  key_.resize(n);
  scratch_.resize(n);
}

void ParticleStore::reserve(std::size_t n) {
  if (n > capacity()) grow(n);
}

void ParticleStore::resize(std::size_t n) {
  if (n > capacity()) grow(n);
  if (n > size_) {
    for (int d = 0; d < 3; ++d) {
      std::fill(x(d) + size_, x(d) + n, 0.0);
      std::fill(v(d) + size_, v(d) + n, 0.0);
    }
    std::fill(id_.begin() + static_cast<std::ptrdiff_t>(size_), id_.begin() + static_cast<std::ptrdiff_t>(n), 0);
    std::fill(species_.begin() + static_cast<std::ptrdiff_t>(size_),
              species_.begin() + static_cast<std::ptrdiff_t>(n), 0);
  }
  size_ = n;
  sorted_ = false;
}

std::size_t ParticleStore::add(const std::array<double, 3>& position,
                               const std::array<double, 3>& velocity, std::uint64_t id,
                               std::uint8_t species) {
  if (size_ == capacity()) grow(std::max<std::size_t>(64, capacity() + capacity() / 2));
  const std::size_t i = size_++;
  for (int d = 0; d < 3; ++d) {
    x(d)[i] = position[static_cast<std::size_t>(d)];
    v(d)[i] = velocity[static_cast<std::size_t>(d)];
  }
  id_[i] = id;
  species_[i] = species;
  sorted_ = false;
  return i;
}

void ParticleStore::remove(std::size_t i) {
  if (i >= size_) throw Error("ParticleStore::remove: index out of range");
  const std::size_t last = size_ - 1;
  for (int d = 0; d < 3; ++d) {
    x(d)[i] = x(d)[last];
    v(d)[i] = v(d)[last];
  }
  id_[i] = id_[last];
  species_[i] = species_[last];
  --size_;
  sorted_ = false;
}

namespace {

// The scratch array holds doubles between sorts and raw 32/64-bit words during
// one; memcpy is the aliasing-safe way to store other types' bits in it (it
// compiles to a plain load/store).
inline void put_u32(double* base, std::size_t i, std::uint32_t v) {
  std::memcpy(reinterpret_cast<unsigned char*>(base) + 4 * i, &v, 4);
}
inline std::uint32_t get_u32(const double* base, std::size_t i) {
  std::uint32_t v;
  std::memcpy(&v, reinterpret_cast<const unsigned char*>(base) + 4 * i, 4);
  return v;
}

// dst[p] = src[from[p]] for p < n: sequential writes, reads from the few
// streams a cell-sorted permutation draws on (the particle's own cell, its
// neighbours one row and one plane away).
template <class T>
void gather(T* __restrict dst, const T* __restrict src, const std::uint32_t* __restrict from,
            std::size_t n) {
  for (std::size_t p = 0; p < n; ++p) dst[p] = src[from[p]];
}

}  // namespace

void ParticleStore::sort_by_cell(const CellIndexer& indexer) {
  if (indexer.num_cells() != num_cells_)
    throw Error("ParticleStore::sort_by_cell: the indexer has " +
                std::to_string(indexer.num_cells()) + " cells, the store " +
                std::to_string(num_cells_));
  const std::size_t n = size_;
  const double* __restrict px = x(0);
  const double* __restrict py = x(1);
  const double* __restrict pz = x(2);
  const std::uint64_t* __restrict pid = id_.data();
  std::uint32_t* __restrict src = key_.data();
  std::uint32_t* __restrict off = offsets_.data();
  std::uint32_t* __restrict cur = cursor_.data();
  double* scr = scratch_.data();

  // 1. Cell of every particle (parked in the scratch) and the histogram
  // (off[c + 1] counts cell c).
  std::fill(offsets_.begin(), offsets_.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = indexer.cell_of(px[i], py[i], pz[i]);
    put_u32(scr, i, c);
    ++off[c + 1];
  }
  // 2. Exclusive prefix sum: cell c starts at off[c].
  for (std::size_t c = 0; c < num_cells_; ++c) {
    off[c + 1] += off[c];
    cur[c] = off[c];
  }
  // 3. Stable counting sort of the indices: src[p] is the particle that goes to slot p.
  for (std::size_t i = 0; i < n; ++i) src[cur[get_u32(scr, i)]++] = static_cast<std::uint32_t>(i);
  // 4. Order by id within each cell, on the 4-byte indices only. The previous
  // sort left every cell ordered by id, so a cell now holds a few sorted runs
  // (the particles that stayed and those that arrived from each neighbour):
  // insertion sort is linear in the particles plus the arrivals'
  // displacements. The id order makes pair selection independent of how
  // particles were stored (and of the rank count): the (cell, id) order is
  // unique, so any correct sort gives bit-identical states.
  for (std::size_t c = 0; c < num_cells_; ++c) {
    const std::uint32_t b = off[c], e = off[c + 1];
    for (std::uint32_t k = b + 1; k < e; ++k) {
      const std::uint32_t hold = src[k];
      const std::uint64_t hid = pid[hold];
      if (hid >= pid[src[k - 1]]) continue;
      std::uint32_t m = k;
      while (m > b && pid[src[m - 1]] > hid) {
        src[m] = src[m - 1];
        --m;
      }
      src[m] = hold;
    }
  }
  // 5. Apply the permutation out of place, one array at a time, through the
  // one scratch array: the doubles swap buffers with it, the id and species
  // are gathered into its bytes and copied back.
  for (auto* a : {&x_[0], &x_[1], &x_[2], &v_[0], &v_[1], &v_[2]}) {
    gather(scratch_.data(), a->data(), src, n);
    a->swap(scratch_);
  }
  {
    auto* ids = reinterpret_cast<unsigned char*>(scratch_.data());
    for (std::size_t p = 0; p < n; ++p) std::memcpy(ids + 8 * p, pid + src[p], 8);
    std::memcpy(id_.data(), ids, 8 * n);
  }
  {
    auto* sp = reinterpret_cast<std::uint8_t*>(scratch_.data());
    gather(sp, species_.data(), src, n);
    std::memcpy(species_.data(), sp, n);
  }
  sorted_ = true;
}

double ParticleStore::bytes_per_particle() const {
  if (size_ == 0) return 0.0;
  const double per_slot = static_cast<double>(kBytesPerSlot) * static_cast<double>(capacity());
  const double per_cell = static_cast<double>(sizeof(std::uint32_t)) *
                          static_cast<double>(offsets_.size() + cursor_.size());
  return (per_slot + per_cell) / static_cast<double>(size_);
}

}  // namespace fluctus::particles
