/// \file particle_store.cpp
/// \brief ParticleStore: capacity management and the in-place counting sort.
#include "fluctus/particles/particle_store.hpp"

#include <algorithm>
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

// One particle's values, carried along a permutation cycle.
struct Record {
  double x0, x1, x2, v0, v1, v2;
  std::uint64_t id;
  std::uint8_t species;
};

}  // namespace

void ParticleStore::sort_by_cell(const CellIndexer& indexer) {
  if (indexer.num_cells() != num_cells_)
    throw Error("ParticleStore::sort_by_cell: the indexer has " +
                std::to_string(indexer.num_cells()) + " cells, the store " +
                std::to_string(num_cells_));
  const std::size_t n = size_;
  double* __restrict px = x(0);
  double* __restrict py = x(1);
  double* __restrict pz = x(2);
  double* __restrict qx = v(0);
  double* __restrict qy = v(1);
  double* __restrict qz = v(2);
  std::uint64_t* __restrict pid = id_.data();
  std::uint8_t* __restrict psp = species_.data();
  std::uint32_t* __restrict key = key_.data();
  std::uint32_t* __restrict off = offsets_.data();
  std::uint32_t* __restrict cur = cursor_.data();

  // 1. Cell of every particle and the histogram (off[c + 1] counts cell c).
  std::fill(offsets_.begin(), offsets_.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = indexer.cell_of(px[i], py[i], pz[i]);
    key[i] = c;
    ++off[c + 1];
  }
  // 2. Exclusive prefix sum: cell c starts at off[c].
  for (std::size_t c = 0; c < num_cells_; ++c) {
    off[c + 1] += off[c];
    cur[c] = off[c];
  }
  // 3. Stable scatter positions: the key becomes the destination of particle i.
  for (std::size_t i = 0; i < n; ++i) key[i] = cur[key[i]]++;
  // 4. Apply the permutation in place, one cycle at a time: each particle is
  // read and written once; a slot is marked done by key[i] == i.
  for (std::size_t s = 0; s < n; ++s) {
    std::uint32_t dest = key[s];
    if (dest == s) continue;
    Record carry{px[s], py[s], pz[s], qx[s], qy[s], qz[s], pid[s], psp[s]};
    key[s] = static_cast<std::uint32_t>(s);
    while (dest != s) {
      const Record next{px[dest], py[dest], pz[dest], qx[dest], qy[dest], qz[dest], pid[dest], psp[dest]};
      const std::uint32_t next_dest = key[dest];
      px[dest] = carry.x0;
      py[dest] = carry.x1;
      pz[dest] = carry.x2;
      qx[dest] = carry.v0;
      qy[dest] = carry.v1;
      qz[dest] = carry.v2;
      pid[dest] = carry.id;
      psp[dest] = carry.species;
      key[dest] = dest;
      carry = next;
      dest = next_dest;
    }
    px[s] = carry.x0;
    py[s] = carry.x1;
    pz[s] = carry.x2;
    qx[s] = carry.v0;
    qy[s] = carry.v1;
    qz[s] = carry.v2;
    pid[s] = carry.id;
    psp[s] = carry.species;
  }
  // 5. Order by id within each cell. The previous sort left every cell ordered
  // by id, so a cell now holds a few sorted runs (the particles that stayed
  // and those that arrived from each neighbour): insertion sort is linear in
  // the particles plus the arrivals' displacements. The id order makes pair
  // selection independent of how particles were stored (and of the rank count).
  for (std::size_t c = 0; c < num_cells_; ++c) {
    const std::uint32_t b = off[c], e = off[c + 1];
    for (std::uint32_t k = b + 1; k < e; ++k) {
      if (pid[k] >= pid[k - 1]) continue;
      const Record hold{px[k], py[k], pz[k], qx[k], qy[k], qz[k], pid[k], psp[k]};
      std::uint32_t m = k;
      while (m > b && pid[m - 1] > hold.id) {
        px[m] = px[m - 1];
        py[m] = py[m - 1];
        pz[m] = pz[m - 1];
        qx[m] = qx[m - 1];
        qy[m] = qy[m - 1];
        qz[m] = qz[m - 1];
        pid[m] = pid[m - 1];
        psp[m] = psp[m - 1];
        --m;
      }
      px[m] = hold.x0;
      py[m] = hold.x1;
      pz[m] = hold.x2;
      qx[m] = hold.v0;
      qy[m] = hold.v1;
      qz[m] = hold.v2;
      pid[m] = hold.id;
      psp[m] = hold.species;
    }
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
