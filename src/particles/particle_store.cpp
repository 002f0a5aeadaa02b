/// \file particle_store.cpp
/// \brief ParticleStore: capacity management and the out-of-place counting sort.
#include "fluctus/particles/particle_store.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "fluctus/core/detail/rng_kernels.hpp"
#include "fluctus/core/error.hpp"
#include "rank16_avx512.hpp"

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

ParticleStore::ParticleStore(std::size_t num_cells) : offsets_(num_cells + 2, 0), num_cells_(num_cells) {}

void ParticleStore::set_num_cells(std::size_t num_cells) {
  if (drops_ > 0) throw Error("ParticleStore::set_num_cells: particles are marked for removal at the next sort");
  offsets_.assign(num_cells + 2, 0);
  num_cells_ = num_cells;
  sorted_ = false;
  cells_recorded_ = false;
}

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
  ids_below_2_32_ = ids_below_2_32_ && (id >> 32) == 0;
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

// The reach of the sort's window is measured on every kAheadStride-th particle.
constexpr std::size_t kAheadStride = 8;

// Raw views of the eight arrays, for the sort's inner loops.
struct Columns {
  double* x[3];
  double* v[3];
  std::uint64_t* id;
  std::uint8_t* sp;
};

}  // namespace

void ParticleStore::sort_by_cell(const CellIndexer& indexer) {
  if (indexer.num_cells() != num_cells_)
    throw Error("ParticleStore::sort_by_cell: the indexer has " +
                std::to_string(indexer.num_cells()) + " cells, the store " +
                std::to_string(num_cells_));
  const std::size_t n = size_;
  std::uint32_t* __restrict key = key_.data();  // the cell of particle i, then its destination
  std::uint32_t* __restrict off = offsets_.data();

  // The particles of the lower and upper half of the slots are counted and
  // placed with two sets of counters, interleaved (off, and `upper` over the
  // window's storage, which the permutation only needs later): consecutive
  // particles mostly share a cell, and one set would chain every increment
  // through a store and a reload.
  fit_scratch(num_cells_ + 2);
  std::uint32_t* __restrict upper = scratch_.data();
  const std::size_t half = n / 2, lo_end = n - half;  // lower half [0, lo_end), upper [lo_end, n)
  // 1. Cell of every particle (unless the streaming loop recorded them) and
  // the histograms (off[c + 1] and upper[c + 1] count cell c). Recorded cells
  // may hold drop_cell() = num_cells: those particles are counted in one more
  // bucket past the last cell, sorted behind every kept particle and cut off.
  if (!cells_recorded_ && drops_ > 0)
    throw Error("ParticleStore::sort_by_cell: " + std::to_string(drops_) +
                " particles are marked for removal, but the recorded cells were forgotten "
                "(positions taken for writing after the marks)");
  drops_ = 0;
  if (!cells_recorded_) {
    const double* px = x_[0].data();
    const double* py = x_[1].data();
    const double* pz = x_[2].data();
    for (std::size_t i = 0; i < n; ++i) key[i] = indexer.cell_of(px[i], py[i], pz[i]);
  }
  cells_recorded_ = false;  // key_ becomes the destinations
  if (!ids_checked_) {
    // Whether every id is below 2^32 (cell_id_order then ranks their low
    // words), after the ids were handed out for writing (id()).
    std::uint64_t bits = 0;
    const std::uint64_t* ids = id_.data();
    for (std::size_t i = 0; i < n; ++i) bits |= ids[i];
    ids_below_2_32_ = (bits >> 32) == 0;
    ids_checked_ = true;
  }
  std::fill(offsets_.begin(), offsets_.end(), 0u);
  std::fill_n(upper, num_cells_ + 2, 0u);
  for (std::size_t p = 0; p < half; ++p) {
    ++off[key[p] + 1];
    ++upper[key[lo_end + p] + 1];
  }
  if (lo_end > half) ++off[key[half] + 1];
  // 2. Prefix sums: cell c's particles from the lower half go from its
  // start, off[c], those from the upper half from upper[c] = off[c] + (its
  // lower count). So the sort is stable: the upper half's particles of a cell
  // come after the lower half's.
  std::uint32_t run = 0;
  for (std::size_t c = 0; c <= num_cells_; ++c) {  // the cells and the drop bucket
    const std::uint32_t lower = off[c + 1], rest = upper[c + 1];
    off[c] = run;
    upper[c] = run + lower;
    run += lower + rest;
  }
  off[num_cells_ + 1] = run;
  const std::size_t kept = off[num_cells_];  // the drop bucket starts after every kept particle
  // 3. Stable destinations, in place over the cells; upper[c] then ends cell
  // c, which restores the starts.
  // Then a log2 histogram of how far ahead particles move, for the window's
  // reach, from every kAheadStride-th particle (counting all of them was a
  // third of this step: a store-to-load chain on the bins; a reach a little
  // short only sends more to the heap).
  for (std::size_t p = 0; p < half; ++p) {
    key[p] = off[key[p]]++;
    key[lo_end + p] = upper[key[lo_end + p]]++;
  }
  if (lo_end > half) key[half] = off[key[half]]++;
  for (std::size_t c = num_cells_ + 1; c > 0; --c) off[c] = upper[c - 1];
  if (num_cells_ > 0) off[0] = 0;
  std::array<std::uint64_t, 34> ahead{};
  for (std::size_t i = 0; i < n; i += kAheadStride) {
    const std::uint32_t u = key[i];
    ++ahead[u > i && u < kept ? std::bit_width(u - i) : 0];  // (the dropped are not moved: below)
  }

  // 4. Apply the permutation in place in one sequential pass (the arrays
  // have no spare copy: 61 B per particle in all). At step t the particle
  // in slot t is read, the particle destined for slot t (waiting, if it came
  // from a lower slot) is written there, and the one read goes to its slot:
  // directly if that slot was already read (u <= t), else it waits. Reads
  // and writes stay near t (a move to a neighbour cell is at most a plane of
  // the cell order away), so the arrays are streamed once. The window reaches
  // far enough for all but 1/1000 of the particles that move ahead (those
  // wait in a heap: periodic wraps, migrations). Hand-written because no
  // library permutes several arrays in place with a bounded buffer.
  std::uint64_t movers = 0;
  for (std::size_t k = 1; k < ahead.size(); ++k) movers += ahead[k];
  std::size_t bits = 0;
  for (std::uint64_t beyond = movers; bits + 1 < ahead.size() && beyond * 1000 > movers; ++bits)
    beyond -= ahead[bits + 1];
  const std::size_t reach = std::size_t{1} << std::min<std::size_t>(std::max<std::size_t>(bits, 6), 24);
  const Columns col{{x_[0].data(), x_[1].data(), x_[2].data()},
                    {v_[0].data(), v_[1].data(), v_[2].data()},
                    id_.data(),
                    species_.data()};
  const auto get = [&col](std::size_t i) {
    return Slot{{col.x[0][i], col.x[1][i], col.x[2][i]}, {col.v[0][i], col.v[1][i], col.v[2][i]}, col.id[i], col.sp[i]};
  };
  const auto put = [&col](std::size_t i, const Slot& s) {
    col.x[0][i] = s.x[0];
    col.x[1][i] = s.x[1];
    col.x[2][i] = s.x[2];
    col.v[0][i] = s.v[0];
    col.v[1][i] = s.v[1];
    col.v[2][i] = s.v[2];
    col.id[i] = s.id;
    col.sp[i] = s.species;
  };
  if (2 * reach > n && n < (std::size_t{1} << 31)) {
    // Far from the last order (the first sort of a fresh store): follow the
    // permutation's cycles instead, marking placed slots in the top bit of
    // their destination. Random access, but no memory beyond the arrays.
    constexpr std::uint32_t kPlaced = std::uint32_t{1} << 31;
    for (std::size_t i = 0; i < n; ++i) {
      if ((key[i] & kPlaced) != 0) continue;
      std::uint32_t j = key[i];
      key[i] |= kPlaced;
      if (j == i) continue;
      Slot carry = get(i);
      while (j != i) {
        const std::uint32_t next = key[j];
        const Slot held = get(j);
        put(j, carry);
        carry = held;
        key[j] |= kPlaced;
        j = next;
      }
      put(i, carry);
    }
    size_ = kept;
    sorted_ = true;
    return;
  }
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  // The window: 1 + the pool entry of the particle waiting for slot u at
  // wat[u mod reach], 0 if none. An entry is cleared when taken, and waiting
  // slots lie in [t, t + reach), so a nonzero wat[t mod reach] is slot t's.
  // (The counters above are no longer needed: the scratch may be refitted.)
  fit_scratch(std::max(num_cells_ + 2, reach));
  std::uint32_t* __restrict wat = scratch_.data();
  std::fill_n(wat, reach, 0u);
  const std::size_t mask = reach - 1;
  // The pool by raw pointers (entries [0, used) handed out, the free ones
  // stacked in fre[0, free_top)), grown only on the rare step that needs more.
  if (pool_.size() < 64) {
    pool_.resize(64);
    free_.resize(64);
  }
  Slot* __restrict pool = pool_.data();
  std::uint32_t* __restrict fre = free_.data();
  std::size_t pool_size = pool_.size(), used = 0;
  far_.clear();
  const auto later = [](const FarMover& a, const FarMover& b) { return a.to > b.to; };
  std::size_t next_far = kNone;  // the slot the heap's first particle is bound for
  std::size_t free_top = 0;  // fre[0, free_top) are unused pool entries
  for (std::size_t t = 0; t < n; ++t) {
    // The particle of slot t, in registers.
    const double ex = col.x[0][t], ey = col.x[1][t], ez = col.x[2][t];
    const double eu = col.v[0][t], ev = col.v[1][t], ew = col.v[2][t];
    const std::uint64_t eid = col.id[t];
    const std::uint8_t esp = col.sp[t];
    const std::uint32_t u = key[t];
    const std::size_t w = t & mask;
    if (wat[w] != 0) {
      const std::uint32_t p = wat[w] - 1;
      wat[w] = 0;
      put(t, pool[p]);
      fre[free_top++] = p;
    } else if (next_far == t) [[unlikely]] {
      put(t, far_.front().slot);
      std::pop_heap(far_.begin(), far_.end(), later);
      far_.pop_back();
      next_far = far_.empty() ? kNone : far_.front().to;
    }
    std::size_t to = u;
    if (u > t) {
      if (u - t > mask) [[unlikely]] {
        if (u >= kept) continue;  // dropped: its slot is past the end, nothing waits for it
        far_.push_back({u, Slot{{ex, ey, ez}, {eu, ev, ew}, eid, esp}});
        std::push_heap(far_.begin(), far_.end(), later);
        next_far = far_.front().to;
        continue;
      }
      std::uint32_t p;
      if (free_top > 0) {
        p = fre[--free_top];
      } else {
        if (used == pool_size) [[unlikely]] {
          pool_size += pool_size / 2;
          pool_.reserve(pool_size);  // exactly: resize alone would double the capacity
          free_.reserve(pool_size);
          pool_.resize(pool_size);
          free_.resize(pool_size);
          pool = pool_.data();
          fre = free_.data();
        }
        p = static_cast<std::uint32_t>(used++);
      }
      wat[u & mask] = p + 1;
      Slot& q = pool[p];
      q.x[0] = ex;
      q.x[1] = ey;
      q.x[2] = ez;
      q.v[0] = eu;
      q.v[1] = ev;
      q.v[2] = ew;
      q.id = eid;
      q.species = esp;
      continue;
    }
    col.x[0][to] = ex;
    col.x[1][to] = ey;
    col.x[2][to] = ez;
    col.v[0][to] = eu;
    col.v[1][to] = ev;
    col.v[2][to] = ew;
    col.id[to] = eid;
    col.sp[to] = esp;
  }

  if (!far_.empty()) throw Error("ParticleStore::sort_by_cell: internal error, a particle found no slot");
  // The pool, like the scratch, is given back when a quarter of it would have done.
  const std::size_t want = std::max<std::size_t>(64, used);
  if (pool_.capacity() > 4 * want) {
    std::vector<Slot>(want).swap(pool_);
    std::vector<std::uint32_t>(want).swap(free_);
  }
  size_ = kept;  // the dropped particles went to the slots past the last cell
  sorted_ = true;
}

namespace {

// order[rank of id[k] among id[0, n)] = b + k for n <= kRankBlock unique ids.
// The ranks of all k at once: the ids in V vectors of 64 bytes (padded with
// the largest key), and for each j a compare of id[j] against all of them;
// GCC vector extensions, cloned per ISA (64-bit unsigned compares need AVX2
// or AVX-512). Keys are the ids themselves (T = 64 bits, 8 lanes a vector) or,
// when every id of the store is below 2^32, their low words (16 lanes: a
// cell of up to 16 particles in one vector, half the compares).
constexpr std::uint32_t kRankBlock = 32;
template <class T>
struct Vector64;  // 64-byte vectors of keys and of ranks
template <>
struct Vector64<std::uint64_t> {
  using Key = std::uint64_t __attribute__((vector_size(64)));
  using Rank = std::int64_t __attribute__((vector_size(64)));
};
template <>
struct Vector64<std::uint32_t> {
  using Key = std::uint32_t __attribute__((vector_size(64)));
  using Rank = std::int32_t __attribute__((vector_size(64)));
};
template <class T, std::uint32_t V>
[[gnu::always_inline]] inline void rank_vectors(const std::uint64_t* id, std::uint32_t n, std::uint32_t b,
                                                std::uint32_t* order) {
  constexpr std::uint32_t kLanes = 64 / sizeof(T);
  using Key = typename Vector64<T>::Key;
  using Rank = typename Vector64<T>::Rank;
  alignas(64) T pad[kLanes * V];
  for (std::uint32_t j = 0; j < kLanes * V; ++j) pad[j] = j < n ? static_cast<T>(id[j]) : std::numeric_limits<T>::max();
  Key lane[V];
  Rank rank[V];
  for (std::uint32_t q = 0; q < V; ++q) {
    std::memcpy(&lane[q], pad + kLanes * q, sizeof lane[q]);
    rank[q] = Rank{};
  }
  for (std::uint32_t j = 0; j < n; ++j) {
    const Key bj = Key{} + pad[j];
    for (std::uint32_t q = 0; q < V; ++q) rank[q] -= static_cast<Rank>(bj < lane[q]);  // -1 where id[j] is below
  }
  alignas(64) std::make_signed_t<T> r[kLanes * V];
  for (std::uint32_t q = 0; q < V; ++q) std::memcpy(r + kLanes * q, &rank[q], sizeof rank[q]);
  for (std::uint32_t k = 0; k < n; ++k) order[r[k]] = b + k;
}
__attribute__((target_clones("avx512f", "avx2", "default"))) void rank_small(const std::uint64_t* id,
                                                                              std::uint32_t n, std::uint32_t b,
                                                                              std::uint32_t* order) {
  if (n <= 8) {
    rank_vectors<std::uint64_t, 1>(id, n, b, order);
  } else if (n <= 16) {
    rank_vectors<std::uint64_t, 2>(id, n, b, order);
  } else {
    rank_vectors<std::uint64_t, 4>(id, n, b, order);
  }
}
__attribute__((target_clones("avx512f", "avx2", "default"))) void rank_small_low_words(const std::uint64_t* id,
                                                                                        std::uint32_t n,
                                                                                        std::uint32_t b,
                                                                                        std::uint32_t* order) {
  if (n <= 16) {
    rank_vectors<std::uint32_t, 1>(id, n, b, order);
  } else {
    rank_vectors<std::uint32_t, 2>(id, n, b, order);
  }
}

#if defined(__x86_64__)
// rank_small_low_words for n <= 16 with AVX-512 intrinsics (rank16_low_words).
// The ranks leave by one vector store (a masked scatter to order[] measured
// the same).
__attribute__((target("avx512f"))) void rank16_low_words_avx512(const std::uint64_t* id, std::uint32_t n,
                                                               std::uint32_t b, std::uint32_t* order) {
  alignas(64) std::uint32_t r[16];
  _mm512_store_si512(r, detail::rank16_low_words(id, n));
  for (std::uint32_t k = 0; k < n; ++k) order[r[k]] = b + k;
}
const bool kHaveAvx512 = core::detail::simd_isa_available(core::detail::SimdIsa::kAvx512);
#endif

}  // namespace

namespace detail {

bool rank_ids_have_avx512() {
#if defined(__x86_64__)
  return kHaveAvx512;
#else
  return false;
#endif
}

void rank_ids(const std::uint64_t* id, std::uint32_t n, std::uint32_t b, std::uint32_t* order, bool low_words,
              bool avx512) {
  if (n > kRankBlock) throw Error("detail::rank_ids: more than 32 ids");
#if defined(__x86_64__)
  if (low_words && n <= 16 && avx512 && kHaveAvx512) {
    rank16_low_words_avx512(id, n, b, order);
    return;
  }
#else
  (void)avx512;
#endif
  if (low_words) {
    rank_small_low_words(id, n, b, order);
  } else {
    rank_small(id, n, b, order);
  }
}

}  // namespace detail

void ParticleStore::cell_id_order(std::size_t c, std::uint32_t* order) const {
  // Not stored in id order: the sort would then move most particles a second
  // time (an insertion sort per cell cost as much as the permutation), while
  // the ranks are a few vector compares on the cell's ids, only where needed.
  // Cells of more than 32 (rare at the usual 10-20 per cell) sort their slots.
  const std::uint32_t b = offsets_[c], n = offsets_[c + 1] - b;
  if (n <= kRankBlock) {
    detail::rank_ids(id_.data() + b, n, b, order, ids_below_2_32(), true);
    return;
  }
  for (std::uint32_t k = 0; k < n; ++k) order[k] = b + k;
  const std::uint64_t* all = id_.data();
  std::sort(order, order + n, [all](std::uint32_t p, std::uint32_t q) { return all[p] < all[q]; });
}

void ParticleStore::fit_scratch(std::size_t need) {
  // Exactly `need` when it grows (a resize alone would double the capacity),
  // and given back when a quarter would do: the first sorts of a fresh store,
  // or a migration of a whole initial state, want a window far wider than a
  // steady run does, and that high-water mark would stay in the memory.
  // Its contents need not survive: both callers overwrite what they use.
  if (scratch_.capacity() < need || scratch_.capacity() > 4 * need) {
    std::vector<std::uint32_t> fresh;
    fresh.reserve(need);
    scratch_.swap(fresh);
  }
  if (scratch_.size() < need) scratch_.resize(need);
}

std::uint32_t ParticleStore::sorted_cell_of_slot(std::size_t i) const {
  if (num_cells_ == 0) return 0;
  const auto* first = offsets_.data();
  const auto* it = std::upper_bound(first, first + num_cells_, static_cast<std::uint32_t>(i));
  return it == first ? 0u : static_cast<std::uint32_t>(it - first - 1);
}

double ParticleStore::bytes_per_particle() const {
  if (size_ == 0) return 0.0;
  const double per_slot = static_cast<double>(kBytesPerSlot) * static_cast<double>(capacity());
  const double per_cell = static_cast<double>(sizeof(std::uint32_t) * offsets_.size());
  const double fixed = static_cast<double>(
      (scratch_.capacity() + free_.capacity()) * sizeof(std::uint32_t) +
      pool_.capacity() * sizeof(Slot) +
      far_.capacity() * sizeof(FarMover));
  return (per_slot + per_cell + fixed) / static_cast<double>(size_);
}

}  // namespace fluctus::particles
