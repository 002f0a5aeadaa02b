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
  cells_recorded_ = false;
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
  cells_recorded_ = false;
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
  cells_recorded_ = false;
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
  cells_recorded_ = false;
}

namespace {

// The scratch array holds doubles between sorts and raw 32/64-bit words during
// one; memcpy is the aliasing-safe way to store other types' bits in it (it
// compiles to a plain load/store).
inline void put_u32(double* base, std::size_t i, std::uint32_t v) {
  std::memcpy(reinterpret_cast<unsigned char*>(base) + 4 * i, &v, 4);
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
  const double* __restrict px = x_[0].data();
  const double* __restrict py = x_[1].data();
  const double* __restrict pz = x_[2].data();
  const std::uint64_t* __restrict pid = id_.data();
  std::uint32_t* __restrict key = key_.data();  // the cell of particle i, then src
  std::uint32_t* const src = key;  // (based on key: the same array, renamed once it holds sources)
  std::uint32_t* __restrict off = offsets_.data();
  std::uint32_t* __restrict cur = cursor_.data();
  double* scr = scratch_.data();

  // 1. Cell of every particle (unless the streaming loop recorded them) and
  // the histogram (off[c + 1] counts cell c).
  std::fill(offsets_.begin(), offsets_.end(), 0u);
  if (cells_recorded_) {
    for (std::size_t i = 0; i < n; ++i) ++off[key[i] + 1];
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t c = indexer.cell_of(px[i], py[i], pz[i]);
      key[i] = c;
      ++off[c + 1];
    }
  }
  cells_recorded_ = false;  // key_ becomes the source indices
  // 2. Exclusive prefix sum: cell c starts at off[c].
  for (std::size_t c = 0; c < num_cells_; ++c) {
    off[c + 1] += off[c];
    cur[c] = off[c];
  }
  // 3. Stable counting sort of the indices: src[p] is the particle that goes
  // to slot p (built in the scratch's words, then copied over the cells).
  for (std::size_t i = 0; i < n; ++i) put_u32(scr, cur[key[i]]++, static_cast<std::uint32_t>(i));
  std::memcpy(src, scr, 4 * n);
  // 4. The ids in that order, in the scratch's 64-bit words.
  auto* sid_bytes = reinterpret_cast<unsigned char*>(scr);
  for (std::size_t p = 0; p < n; ++p) std::memcpy(sid_bytes + 8 * p, pid + src[p], 8);
  // 5. Order by id within each cell, sorting (id, source) pairs. The previous
  // sort left every cell ordered by id, so a cell now holds a few sorted runs
  // (the particles that stayed and those that arrived from each neighbour):
  // insertion sort is linear in the particles plus the arrivals'
  // displacements. The id order makes pair selection independent of how
  // particles were stored (and of the rank count): the (cell, id) order is
  // unique, so any correct sort gives bit-identical states.
  const auto sid_at = [sid_bytes](std::size_t p) {
    std::uint64_t v;
    std::memcpy(&v, sid_bytes + 8 * p, 8);
    return v;
  };
  const auto sid_put = [sid_bytes](std::size_t p, std::uint64_t v) { std::memcpy(sid_bytes + 8 * p, &v, 8); };
  for (std::size_t c = 0; c < num_cells_; ++c) {
    const std::uint32_t b = off[c], e = off[c + 1];
    for (std::uint32_t k = b + 1; k < e; ++k) {
      const std::uint64_t hid = sid_at(k);
      if (hid >= sid_at(k - 1)) continue;
      const std::uint32_t hold = src[k];
      std::uint32_t m = k;
      while (m > b && sid_at(m - 1) > hid) {
        sid_put(m, sid_at(m - 1));
        src[m] = src[m - 1];
        --m;
      }
      sid_put(m, hid);
      src[m] = hold;
    }
  }
  std::memcpy(id_.data(), sid_bytes, 8 * n);
  // 6. Apply the permutation out of place, one array at a time, through the
  // one scratch array: the doubles swap buffers with it, the species is
  // gathered into its bytes and copied back.
  for (auto* arr : {&x_[0], &x_[1], &x_[2], &v_[0], &v_[1], &v_[2]}) {
    gather(scratch_.data(), arr->data(), src, n);
    arr->swap(scratch_);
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
