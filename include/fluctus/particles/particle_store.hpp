/// \file particle_store.hpp
/// \brief Structure-of-arrays particle storage with a counting sort by cell.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/huge_pages.hpp"

namespace fluctus::particles {

/// \brief Maps a position to the linear id of its particle cell (x fastest,
/// the same numbering as core::Grid::cell_id). Positions on or outside the box
/// are clamped to the nearest cell, so a particle lying exactly on the top
/// face after a specular reflection still has a cell.
class CellIndexer {
 public:
  explicit CellIndexer(const core::Grid& cells);

  [[nodiscard]] std::uint32_t cell_of(double x, double y, double z) const {
    return static_cast<std::uint32_t>((clamp(z, 2) * n_[1] + clamp(y, 1)) * n_[0] + clamp(x, 0));
  }
  [[nodiscard]] std::size_t num_cells() const { return num_cells_; }
  /// \brief Cell index along d of coordinate x, clamped to [0, n_d): the
  /// per-direction part of cell_of (the same floating-point operations, so a
  /// rank that splits the grid assigns exactly the cells one rank would).
  [[nodiscard]] std::int64_t index(double x, int d) const { return clamp(x, d); }
  /// \brief The cell of (x, y, z) in `block` (a block of this grid's cells,
  /// numbered x fastest within it): true and its linear id in `local` if the
  /// block holds it; `g` gets its cell indices along each direction in any case.
  /// How a rank of several finds its own cells (the stream, the Migrator).
  [[nodiscard]] bool block_cell(double x, double y, double z, const core::Box& block, std::array<std::int64_t, 3>& g,
                                std::uint32_t& local) const {
    g = {clamp(x, 0), clamp(y, 1), clamp(z, 2)};
    const std::int64_t i = g[0] - block.lo[0], j = g[1] - block.lo[1], k = g[2] - block.lo[2];
    // Unsigned compares fold the < 0 tests in.
    if (static_cast<std::uint64_t>(i) >= static_cast<std::uint64_t>(block.n[0]) ||
        static_cast<std::uint64_t>(j) >= static_cast<std::uint64_t>(block.n[1]) ||
        static_cast<std::uint64_t>(k) >= static_cast<std::uint64_t>(block.n[2]))
      return false;
    local = static_cast<std::uint32_t>((k * block.n[1] + j) * block.n[0] + i);
    return true;
  }

 private:
  [[nodiscard]] std::int64_t clamp(double x, int d) const {
    // floor by truncation is exact for x >= lo; below lo the clamp takes over.
    const double s = (x - lo_[d]) * inv_dx_[d];
    if (!(s > 0.0)) return 0;
    const auto i = static_cast<std::int64_t>(s);
    return i < n_[d] ? i : n_[d] - 1;
  }
  std::array<double, 3> lo_{};
  std::array<double, 3> inv_dx_{};
  std::array<std::int64_t, 3> n_{};
  std::size_t num_cells_ = 0;
};

namespace detail {
/// \brief The ranks behind ParticleStore::cell_id_order, for n <= 32 unique
/// ids: order[rank of id[k] among id[0, n)] = b + k. `low_words`: every id is
/// below 2^32 (their low words are ranked); `avx512`: the AVX-512 version may
/// be taken (where the CPU has it). Every choice gives the same order; exposed
/// so that the tests check each one on any machine.
void rank_ids(const std::uint64_t* id, std::uint32_t n, std::uint32_t b, std::uint32_t* order, bool low_words,
              bool avx512);
/// \brief Whether rank_ids can take its AVX-512 version on this CPU.
[[nodiscard]] bool rank_ids_have_avx512();
}  // namespace detail

/// \brief Particles as structure of arrays: position x, y, z and velocity
/// vx, vy, vz (doubles, reduced units), a 64-bit global id (what every random
/// number of a particle is keyed by, and the order in which a cell's
/// particles are taken, cell_id_order()) and a species index.
///
/// Capacity grows geometrically and never shrinks, so a run whose particle
/// count is steady allocates nothing per step. sort_by_cell() is a stable
/// counting sort that reorders the arrays in place so that the particles of
/// cell c are contiguous, [cell_begin(c), cell_end(c)). Within a cell they
/// keep their previous relative order, which depends on the run's history
/// (and on the rank count); whatever must not, such as pair selection and
/// cell sums, goes through cell_id_order().
class ParticleStore {
 public:
  /// \brief Bytes held per particle slot: 6 doubles + id (8) + species (1) +
  /// the sort's 32-bit cell/destination word (4) = 61 B. The sort's window
  /// (sized by the permutation, a few per cent of the particles) is counted
  /// by bytes_per_particle().
  static constexpr std::size_t kBytesPerSlot =
      6 * sizeof(double) + sizeof(std::uint64_t) + sizeof(std::uint8_t) + sizeof(std::uint32_t);

  ParticleStore() = default;
  /// \param num_cells number of sorting cells (offsets are kept for each)
  explicit ParticleStore(std::size_t num_cells);

  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] std::size_t capacity() const { return x_[0].size(); }
  [[nodiscard]] std::size_t num_cells() const { return num_cells_; }
  /// \brief Sets the number of sorting cells (a moved particle region): the
  /// particles stay, the sort and any recorded cells are forgotten.
  /// \throws Error if particles are marked for removal (drop_at_sort) since the last sort
  void set_num_cells(std::size_t num_cells);
  /// \brief Makes room for `n` particles without changing size().
  void reserve(std::size_t n);
  /// \brief Sets size() to n (new slots zero, id 0): for filling arrays directly.
  void resize(std::size_t n);
  void clear() {
    size_ = 0;
    drops_ = 0;
    sorted_ = false;
    cells_recorded_ = false;
  }
  /// \brief Appends one particle; returns its index. Invalidates the sort.
  std::size_t add(const std::array<double, 3>& position, const std::array<double, 3>& velocity,
                  std::uint64_t id, std::uint8_t species = 0);
  /// \brief Removes particle i by moving the last one into its slot. Invalidates the sort.
  void remove(std::size_t i);

  /// \brief Position component d (0..2) of every particle (length units).
  /// Non-const access forgets cells recorded by record_cells() (the positions may change).
  [[nodiscard]] double* x(int d) {
    cells_recorded_ = false;
    return x_[static_cast<std::size_t>(d)].data();
  }
  [[nodiscard]] const double* x(int d) const { return x_[static_cast<std::size_t>(d)].data(); }
  /// \brief Velocity component d (0..2) of every particle (length/time units).
  [[nodiscard]] double* v(int d) { return v_[static_cast<std::size_t>(d)].data(); }
  [[nodiscard]] const double* v(int d) const { return v_[static_cast<std::size_t>(d)].data(); }
  /// \brief Global ids. Non-const access makes the next sort check again
  /// whether all are below 2^32 (then cell_id_order ranks 32-bit words).
  [[nodiscard]] std::uint64_t* id() {
    ids_checked_ = false;
    return id_.data();
  }
  [[nodiscard]] const std::uint64_t* id() const { return id_.data(); }
  /// \brief Sets the id of particle i and keeps what the store knows of the
  /// ids' range (no new check by the next sort, unlike a write through id()).
  void set_id(std::size_t i, std::uint64_t id) {
    id_[i] = id;
    ids_below_2_32_ = ids_below_2_32_ && (id >> 32) == 0;
  }
  /// \brief Whether every id is below 2^32 (as the last sort found, and kept
  /// by add and set_id; false once id() was taken for writing since).
  [[nodiscard]] bool ids_below_2_32() const { return ids_below_2_32_ && ids_checked_; }
  [[nodiscard]] std::uint8_t* species() { return species_.data(); }
  [[nodiscard]] const std::uint8_t* species() const { return species_.data(); }

  /// \brief Counting sort by cell (stable), applied in place in one pass over
  /// the arrays. Pointers from x(d),
  /// v(d), id() and species() stay valid. O(N + cells), allocation-free once
  /// capacity is reached (the side list of far movers keeps its capacity).
  /// Particles whose recorded cell is drop_cell() are removed (size() shrinks).
  void sort_by_cell(const CellIndexer& indexer);
  /// \brief A buffer of size() 32-bit words for the cell of every particle,
  /// for a pass that computes positions anyway (the streaming loop) to fill
  /// instead of the sort re-reading them; call record_cells() when it is full.
  /// Valid until the next add/remove/resize/reserve or sort.
  [[nodiscard]] std::uint32_t* cell_buffer() { return key_.data(); }
  /// \brief Declares cell_buffer() filled with CellIndexer::cell_of of the current
  /// positions: the next sort_by_cell uses it. Forgotten on any non-const x()
  /// access, add, remove, resize or reserve, so a stale buffer is never used.
  void record_cells() { cells_recorded_ = true; }
  /// \brief The cell_buffer() value of a particle that the next sort removes.
  [[nodiscard]] std::uint32_t drop_cell() const { return static_cast<std::uint32_t>(num_cells_); }
  /// \brief Marks particle i for removal by the next sort (its cell_buffer()
  /// entry becomes drop_cell(); record_cells() must follow): the kept
  /// particles keep their order, and nothing is moved but by the sort itself
  /// (remove() moves the last particle; a compaction would move every particle
  /// after the first gap once more). A sort that finds the recorded cells
  /// forgotten while particles are marked throws.
  void drop_at_sort(std::size_t i) {
    key_[i] = drop_cell();
    ++drops_;
  }
  /// \brief True if cell_buffer() holds every particle's cell (record_cells() and nothing since).
  [[nodiscard]] bool cells_recorded() const { return cells_recorded_; }
  /// \brief True if the cell ranges are valid (no particle added, removed or moved since the sort).
  [[nodiscard]] bool sorted() const { return sorted_; }
  /// \brief Marks the cell ranges stale (call after moving particles).
  void invalidate_sort() { sorted_ = false; }
  /// \brief First particle of cell c (valid while sorted()).
  [[nodiscard]] std::uint32_t cell_begin(std::size_t c) const { return offsets_[c]; }
  /// \brief One past the last particle of cell c (valid while sorted()).
  [[nodiscard]] std::uint32_t cell_end(std::size_t c) const { return offsets_[c + 1]; }
  [[nodiscard]] std::uint32_t cell_count(std::size_t c) const { return offsets_[c + 1] - offsets_[c]; }
  /// \brief The cell whose range held slot i at the last sort: a hint of where
  /// slot i lies in the cell order once particles have moved (exact only while
  /// sorted(); the Migrator places arrivals by it).
  [[nodiscard]] std::uint32_t sorted_cell_of_slot(std::size_t i) const;
  /// \brief The slots of cell c in increasing id order: writes order[0, cell_count(c)).
  /// The (cell, id) order is unique, so whatever takes a cell's particles in
  /// this order gives the same result however they are stored (valid while sorted()).
  void cell_id_order(std::size_t c, std::uint32_t* order) const;

  /// \brief Memory held per particle, in bytes: every per-particle array at its
  /// capacity (kBytesPerSlot each), the per-cell offsets (one 32-bit word per
  /// cell) and the sort's window and side list, divided by size(). Per-cell
  /// state of a collision model is counted by the model (CollisionModel::bytes_per_cell).
  [[nodiscard]] double bytes_per_particle() const;

 private:
  // One particle's values, for the window and the side list of the sort.
  struct Slot {
    double x[3], v[3];
    std::uint64_t id;
    std::uint8_t species;
  };
  struct FarMover {
    std::uint32_t to;
    Slot slot;
  };
  void grow(std::size_t n);
  void fit_scratch(std::size_t need);  // scratch_ of size >= need, capacity <= 4 need

  // The per-particle and per-cell arrays, in huge pages once they are large
  // (every pass of a step streams all of them at once).
  template <class T>
  using Array = std::vector<T, core::HugePageAllocator<T>>;
  std::array<Array<double>, 3> x_;
  std::array<Array<double>, 3> v_;
  Array<std::uint64_t> id_;
  Array<std::uint8_t> species_;
  Array<std::uint32_t> key_;      // sort: the cell of every particle, then its destination slot
  Array<std::uint32_t> offsets_;  // num_cells + 2: the cells' starts, the end, the end of the dropped
  // The sort's scratch: the counters of the upper half's slots (num_cells + 2,
  // with the drop bucket's),
  // then the window: a particle waiting for slot u (at most reach ahead) is
  // pool_[scratch_[u mod reach] - 1] (0: none waits).
  std::vector<std::uint32_t> scratch_;
  std::vector<Slot> pool_;
  std::vector<std::uint32_t> free_;     // unused pool_ entries
  std::vector<FarMover> far_;           // farther ones: a min-heap on `to`
  std::size_t size_ = 0;
  std::size_t num_cells_ = 0;
  std::size_t drops_ = 0;  // particles marked by drop_at_sort since the last sort
  bool sorted_ = false;
  bool cells_recorded_ = false;  // key_ holds every particle's cell (record_cells)
  // Every id is below 2^32: known while ids_checked_ (add keeps it, id() drops it).
  bool ids_below_2_32_ = true;
  bool ids_checked_ = true;
};

}  // namespace fluctus::particles
