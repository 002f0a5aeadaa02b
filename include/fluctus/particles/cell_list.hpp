/// \file cell_list.hpp
/// \brief Cell lists for the grid-free pair searches of the idsmc and shsd
/// collision models: search cells aligned with the rank blocks, a colouring of
/// 2×2×2 blocks of them, and a ghost layer from the neighbour ranks.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "fluctus/core/grid.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

class ParticleDomain;

/// \brief Finds every pair of particles closer than a cutoff, independently of
/// the simulation grid (docs/theory.md §P3.2; Allen & Tildesley, Computer Simulation
/// of Liquids, §5.3), in an order that is the same on any number of ranks.
///
/// Search cells (docs/theory.md "Pair order, colouring and ghost layer"): per
/// direction either each particle cell is cut into s ≥ 1 equal search cells
/// (particle cells ≥ cutoff: s = ⌊Δx/cutoff⌋), or g ≥ 2 particle cells are
/// grouped into one (particle cells < cutoff: g = ⌈cutoff/Δx⌉, the last group
/// takes the remainder). A particle's search cell is a pure function of its
/// position through its particle cell (CellIndexer), so a rank block — a union
/// of particle cells — is a union of search cells whenever its faces fall on
/// group boundaries (checked: CellList(ParticleDomain, ...) throws otherwise).
///
/// Pair order: a pair of particles in search cells a and b (equal or adjacent,
/// |Δ| ≤ 1 per direction, across periodic faces too) belongs to the 2×2×2
/// block of cells whose low corner is the componentwise minimum of a and b.
/// Blocks are processed in colour classes (corner index parity per
/// direction, plus a third colour for the last corner of an odd periodic
/// direction: blocks of one colour share no cell, so their order does not
/// matter); colours in a fixed order; in a block, the 14 cell pairs in a fixed
/// order (the corner with itself, then 13 pairs of its cells), each cell by
/// increasing id. Each pair is reported with i the particle of smaller id and
/// r = x_i − x_j (the minimum image along periodic directions). A sweep that
/// updates velocities pair by pair in this order gives a state that depends on
/// the particles only — not on their storage order nor on the rank count.
///
/// Periodic directions need a length ≥ 2 · cutoff (one image within reach).
/// A direction with one search cell makes all its particles neighbours along
/// it; two cells on a periodic direction are neighbours once (not across the
/// wrap again). Along walls no pair crosses the face.
///
/// On a ParticleDomain the rank holds its own search cells plus one ghost
/// layer above its block (the blocks with a corner it owns reach one cell up
/// along each direction): build() fetches the positions, velocities and ids
/// of the upper neighbours' particles in those cells (faces, edges, corner,
/// across periodic wraps; a rank that owns a whole periodic direction wraps
/// locally, no ghosts). Before each colour the owners refresh the ghost
/// velocities that colour uses; after it the modified ghost velocities go
/// back (each particle is in at most one block of a colour: one writer).
/// Buffers are kept between steps: no allocation once capacity is reached.
class CellList {
 public:
  /// \brief One process: `box` is the whole particle domain (its cells, origin and lengths).
  /// \param cutoff pair distance (length units), > 0
  /// \param periodic directions whose faces are periodic
  /// \throws Error (kConfig) for cutoff ≤ 0 or a periodic length < 2 cutoff
  CellList(const core::Grid& box, double cutoff, std::array<bool, 3> periodic);
  /// \brief This rank's block of `domain` (kept by pointer: it must outlive the list).
  /// \throws Error (kConfig) as above, or if the rank blocks are not unions of search cells
  CellList(const ParticleDomain& domain, double cutoff, std::array<bool, 3> periodic);
  ~CellList();
  CellList(const CellList&) = delete;
  CellList& operator=(const CellList&) = delete;

  [[nodiscard]] double cutoff() const { return cutoff_; }
  /// \brief Search cells per direction (global).
  [[nodiscard]] const std::array<int, 3>& cells() const { return n_; }
  /// \brief This rank's search cells per direction.
  [[nodiscard]] const std::array<int, 3>& local_cells() const { return nloc_; }
  /// \brief Nominal search cell size along d (length units), ≥ cutoff unless the
  /// direction has one cell (a remainder group may be larger).
  [[nodiscard]] double cell_size(int d) const { return h_[static_cast<std::size_t>(d)]; }
  /// \brief Colour classes of the blocks (8 in 3D with even periodic counts, up to 27).
  [[nodiscard]] int colours() const { return num_colours_; }
  /// \brief Neighbour ranks this rank exchanges ghosts with (upper + lower links).
  [[nodiscard]] int links() const { return static_cast<int>(up_.size() + down_.size()); }
  /// \brief Ghost particles held since the last build().
  [[nodiscard]] std::size_t ghosts() const { return slots_ - local_; }
  /// \brief This rank's particles binned at the last build().
  [[nodiscard]] std::size_t local_particles() const { return local_; }
  /// \brief The search cell of a position along d (global index): a pure function of x.
  [[nodiscard]] int search_index(double x, int d) const;

  /// \brief Bins the particles of `store` and copies their positions,
  /// velocities and ids into the list's slots (sorted by search cell, then id);
  /// on a domain with neighbours, fetches the ghost layer (collective).
  /// The store must not be changed until store_velocities().
  void build(const ParticleStore& store);

  /// \brief The collision sweep: calls f(a, b, rx, ry, rz, r2) for every pair
  /// of slots closer than the cutoff in the order described above, a the
  /// smaller id, r = x_a − x_b. f may change the slot velocities v(d)[a],
  /// v(d)[b] (never positions). Collective on a domain with neighbours.
  template <class F>
  void sweep(F&& f);

  /// \brief Writes the slot velocities of this rank's particles back to `store`.
  void store_velocities(ParticleStore& store) const;

  /// \brief One process (no ghosts; throws Error otherwise): calls
  /// f(i, j, rx, ry, rz, r2) with STORE indices, in the sweep order, i the smaller
  /// id. f may change the store's velocities, not positions; the list's slot
  /// copies are not updated.
  template <class F>
  void for_each_pair(F&& f) const;

  /// \brief Slot arrays (valid from build() until the next build()).
  [[nodiscard]] double* v(int d) { return v_[static_cast<std::size_t>(d)].data(); }
  [[nodiscard]] const double* v(int d) const { return v_[static_cast<std::size_t>(d)].data(); }
  [[nodiscard]] const double* x(int d) const { return x_[static_cast<std::size_t>(d)].data(); }
  [[nodiscard]] const std::uint64_t* id() const { return id_.data(); }

  /// \brief Bytes held by the per-cell and per-slot arrays and the exchange buffers.
  [[nodiscard]] std::size_t bytes() const;

 private:
  // One neighbour rank and the cells exchanged with it, in a fixed order (z, y, x).
  struct Link {
    int rank = 0;
    int tag = 0;                       // offset index 1..7 (the same on both sides)
    std::vector<std::uint32_t> cells;  // extended-grid cells (own cells: down links; ghost cells: up links)
    std::vector<std::uint32_t> colour_mask;  // per cell: colours whose blocks use it on the ghost side
    std::vector<double> send, recv;
  };

  void init(const core::Grid& global, std::array<int, 3> lo, std::array<int, 3> nloc_particles,
            std::array<int, 3> ranks, double cutoff, std::array<bool, 3> periodic);
  void setup_links();
  void setup_blocks();
  [[nodiscard]] std::uint32_t ghost_colours(int e, const std::array<int, 3>& c, const std::array<int, 3>& corner_e) const;
  [[nodiscard]] int colour_of(int g, int d) const;
  void exchange_ghosts();
  // Sets the occupancy bits of extended cell c holding `count` particles.
  void mark(std::size_t c, std::uint32_t count);
  // Before colour k: owners send the velocities that colour uses on the ghost
  // side (post: non-blocking; finish: wait and unpack into the ghost slots).
  void post_refresh(int k);
  void finish_refresh(int k);
  struct Requests;  // the MPI requests of posted velocity messages
  // Velocities of the cells of colour bit: receives on `in`, packs and sends on `out`.
  void post_velocities(std::uint32_t bit, std::vector<Link>& in, std::vector<Link>& out, int tag, Requests& r);
  // Waits for them and unpacks what `in` received into the slots.
  void land_velocities(std::uint32_t bit, const std::vector<Link>& in, Requests& r);
  // After colour k: the ghost velocities go back to their owners.
  void give_back(int k);

  // The pairs of the blocks of x-colour kx in the row of corners (·, cy, cz),
  // each in block order: every corner (xsel −1), all but the last before the
  // x ghost layer (−2), or only that one (−3).
  template <class G>
  void visit_row(int cy, int cz, int kx, G& g, int xsel = -1) const;
  // Every block of colour k (part 0), those without a ghost cell (1) or with one (2).
  template <class G>
  void visit_colour(int k, G& g, int part = 0) const;
  // Every block, in an order equivalent to colour by colour (one process).
  template <class G>
  void visit_all(G& g) const;
  [[noreturn]] static void throw_if_ghosts();

  // Minimum-image component along d (a no-op on walled directions); |r| ≤ L
  // (both positions in the box), so one shift suffices, branch-free.
  [[nodiscard]] double image(double r, int d) const {
    const auto u = static_cast<std::size_t>(d);
    if (!periodic_[u]) return r;
    const double L = len_[u], half = 0.5 * len_[u];
    return r > half ? r - L : (r < -half ? r + L : r);
  }

  const ParticleDomain* domain_ = nullptr;
  CellIndexer indexer_;
  std::array<double, 3> lo_{}, len_{}, h_{}, inv_dx_{};
  std::array<int, 3> n_{1, 1, 1};        // global search cells
  std::array<int, 3> nest_{1, 1, 1};     // search cells per particle cell (1 when grouping)
  std::array<int, 3> group_{1, 1, 1};    // particle cells per search cell (1 when nesting)
  std::array<int, 3> slo_{0, 0, 0};      // this rank's first search cell (global)
  std::array<int, 3> nloc_{1, 1, 1};     // this rank's search cells
  std::array<int, 3> ext_{1, 1, 1};      // nloc_ + ghost layer
  std::array<bool, 3> ghost_{};          // a ghost layer above the block along d
  std::array<bool, 3> wrap_{};           // periodic with ≥ 3 cells: cell n−1 neighbours cell 0
  std::array<bool, 3> local_wrap_{};     // wrap_ and this rank owns the whole direction
  std::array<bool, 3> down_link_{};      // the rank below along d holds a ghost layer of ours
  std::array<int, 3> ncol_{1, 1, 1};     // colours per direction
  std::array<bool, 3> periodic_{};
  double cutoff_ = 0.0;
  int num_colours_ = 1;

  // Block corners per colour: per direction the local corners of each colour value.
  std::array<std::array<std::vector<int>, 3>, 3> corners_;
  // Up-neighbour index along d of local cell c (ext index, or −1: none).
  std::array<std::vector<int>, 3> up_index_;

  std::vector<Link> up_, down_;   // ghost suppliers above, ghost holders below
  std::unique_ptr<Requests> requests_;

  std::vector<std::uint32_t> begin_, end_;  // slot range of every extended cell
  // Per row of extended cells (y, z), words_ 64-bit words along x: cells with
  // ≥ 1 (occ_) and ≥ 2 (two_) particles; zero_ stands for an absent row;
  // xmask_[k]: the corners of x-colour k (the bit trick's, see visit_row).
  std::size_t words_ = 1;
  std::vector<std::uint64_t> occ_, two_, zero_;
  std::array<std::vector<std::uint64_t>, 3> xmask_;
  std::vector<std::uint32_t> cell_;         // build scratch: cell of every store index
  std::vector<std::uint32_t> index_;        // store index of every local slot
  std::vector<std::uint64_t> id_;
  std::array<std::vector<double>, 3> x_, v_;
  std::size_t local_ = 0, slots_ = 0;
};

namespace detail {

/// \brief The 14 cell pairs of a 2×2×2 block as (offset a, offset b), offsets
/// as bit masks (1: +x, 2: +y, 4: +z): the corner with itself, then every
/// unordered pair of distinct cells that share the corner's coordinate along
/// each direction in at least one of them (a & b == 0).
inline constexpr std::array<std::array<std::uint8_t, 2>, 14> kBlockPairs{{{0, 0},
                                                                           {0, 1},
                                                                           {0, 2},
                                                                           {0, 3},
                                                                           {0, 4},
                                                                           {0, 5},
                                                                           {0, 6},
                                                                           {0, 7},
                                                                           {1, 2},
                                                                           {1, 4},
                                                                           {1, 6},
                                                                           {2, 4},
                                                                           {2, 5},
                                                                           {3, 4}}};

/// \brief For each occupancy mask of a block's 8 cells, the kBlockPairs
/// entries whose two cells are both occupied (in kBlockPairs order).
struct BlockPairList {
  std::uint8_t n = 0;
  std::array<std::uint8_t, 14> entry{};
};
inline constexpr std::array<BlockPairList, 256> kBlockPairsByMask = [] {
  std::array<BlockPairList, 256> t{};
  for (unsigned m = 0; m < 256; ++m)
    for (std::uint8_t k = 0; k < 14; ++k)
      if ((m >> kBlockPairs[k][0] & 1u) && (m >> kBlockPairs[k][1] & 1u)) t[m].entry[t[m].n++] = k;
  return t;
}();

}  // namespace detail

template <class G>
void CellList::visit_row(int cy, int cz, int kx, G& g, int xsel) const {
  const double cut2 = cutoff_ * cutoff_;
  const int uy = up_index_[1][static_cast<std::size_t>(cy)], uz = up_index_[2][static_cast<std::size_t>(cz)];
  const auto ex = static_cast<std::ptrdiff_t>(ext_[0]), exy = ex * ext_[1];
  // The four rows of cells the blocks of this row span (bit 1 of the row index: +y, bit 2: +z); −1: absent.
  const std::ptrdiff_t row[4] = {cz * exy + cy * ex, uy < 0 ? -1 : cz * exy + uy * ex,
                                 uz < 0 ? -1 : uz * exy + cy * ex, uy < 0 || uz < 0 ? -1 : uz * exy + uy * ex};
  const double* px = x_[0].data();
  const double* py = x_[1].data();
  const double* pz = x_[2].data();
  const std::uint64_t* pid = id_.data();
  const std::uint32_t* beg = begin_.data();
  const std::uint32_t* end = end_.data();
  const int* upx = up_index_[0].data();
  auto block = [&](int cx) {
    const int ux = upx[cx];
    // The block's 8 cells (absent ones: empty ranges), offset bit 1 = +x, 2 = +y, 4 = +z.
    std::uint32_t b[8], e[8];
    std::uint32_t total = 0;
    for (int o = 0; o < 8; ++o) {
      const std::ptrdiff_t r = row[o >> 1];
      const int i = (o & 1) ? ux : cx;
      if (r < 0 || i < 0) {
        b[o] = e[o] = 0;
        continue;
      }
      b[o] = beg[r + i];
      e[o] = end[r + i];
      total += e[o] - b[o];
    }
    if (total < 2) return;
    unsigned occupied = 0;
    for (unsigned o = 0; o < 8; ++o) occupied |= (e[o] != b[o] ? 1u : 0u) << o;
    const detail::BlockPairList& list = detail::kBlockPairsByMask[occupied];
    for (unsigned k = 0; k < list.n; ++k) {
      const auto& pr = detail::kBlockPairs[list.entry[k]];
      const std::uint32_t b1 = b[pr[0]], e1 = e[pr[0]], b2 = b[pr[1]], e2 = e[pr[1]];
      if (pr[0] == pr[1]) {
        // Within the corner cell: slots in id order, so a < q is the id order.
        for (std::uint32_t a = b1; a < e1; ++a)
          for (std::uint32_t q = a + 1; q < e1; ++q) {
            const double rx = image(px[a] - px[q], 0), ry = image(py[a] - py[q], 1), rz = image(pz[a] - pz[q], 2);
            const double r2 = rx * rx + ry * ry + rz * rz;
            if (r2 < cut2) g(a, q, rx, ry, rz, r2);
          }
        continue;
      }
      for (std::uint32_t a = b1; a < e1; ++a)
        for (std::uint32_t q = b2; q < e2; ++q) {
          const double rx = image(px[a] - px[q], 0), ry = image(py[a] - py[q], 1), rz = image(pz[a] - pz[q], 2);
          const double r2 = rx * rx + ry * ry + rz * rz;
          if (r2 >= cut2) continue;
          // Orient the pair by id so that its random numbers and r_ij are
          // pure functions of the two particles.
          if (pid[a] < pid[q])
            g(a, q, rx, ry, rz, r2);
          else
            g(q, a, -rx, -ry, -rz, r2);
        }
    }
  };
  // Blocks with at least two particles, 64 corners at a time from the
  // occupancy bits of the four rows (cell x and x+1 of each: 8 bit vectors;
  // "at least two set" by a carry chain, or one cell holding two).
  const std::size_t W = words_;
  const std::uint64_t* occ[4];
  const std::uint64_t* two[4];
  for (int r = 0; r < 4; ++r) {
    const std::size_t rr = row[r] < 0 ? 0 : static_cast<std::size_t>(row[r] / ex) * W;
    occ[r] = row[r] < 0 ? zero_.data() : occ_.data() + rr;
    two[r] = row[r] < 0 ? zero_.data() : two_.data() + rr;
  }
  const std::uint64_t* mask = xmask_[static_cast<std::size_t>(kx)].data();
  for (std::size_t w = 0; w < W; ++w) {
    std::uint64_t once = 0, twice = 0;
    for (int r = 0; r < 4; ++r) {
      const std::uint64_t a0 = occ[r][w], a1 = (a0 >> 1) | (w + 1 < W ? occ[r][w + 1] << 63 : 0);
      const std::uint64_t m0 = two[r][w], m1 = (m0 >> 1) | (w + 1 < W ? two[r][w + 1] << 63 : 0);
      twice |= m0 | m1 | (once & a0);
      once |= a0;
      twice |= once & a1;
      once |= a1;
    }
    std::uint64_t todo = twice & mask[w];
    if (xsel != -1) {
      // The corner next to the x ghost layer (ghost_ along x, else none).
      const std::size_t last = static_cast<std::size_t>(nloc_[0] - 1);
      const std::uint64_t bit = ghost_[0] && last / 64 == w ? std::uint64_t{1} << (last % 64) : 0;
      todo = xsel == -2 ? todo & ~bit : todo & bit;
    }
    while (todo) {
      block(static_cast<int>(w * 64 + static_cast<std::size_t>(__builtin_ctzll(todo))));
      todo &= todo - 1;
    }
  }
  // The last corner of a locally wrapped x reaches cell 0, outside the bit trick.
  if (local_wrap_[0] && xsel != -3 && colour_of(slo_[0] + nloc_[0] - 1, 0) == kx) block(nloc_[0] - 1);
}

template <class G>
void CellList::visit_colour(int k, G& g, int part) const {
  const int kx = k % ncol_[0], ky = (k / ncol_[0]) % ncol_[1], kz = k / (ncol_[0] * ncol_[1]);
  for (const int cz : corners_[2][static_cast<std::size_t>(kz)])
    for (const int cy : corners_[1][static_cast<std::size_t>(ky)]) {
      if (part == 0) {
        visit_row(cy, cz, kx, g);
        continue;
      }
      // A block holds a ghost cell iff its corner is last before a ghost layer.
      const bool edge = (ghost_[1] && cy == nloc_[1] - 1) || (ghost_[2] && cz == nloc_[2] - 1);
      if (part == 1 && !edge) visit_row(cy, cz, kx, g, -2);
      if (part == 2 && edge) visit_row(cy, cz, kx, g);
      if (part == 2 && !edge && ghost_[0]) visit_row(cy, cz, kx, g, -3);
    }
}

template <class G>
void CellList::visit_all(G& g) const {
  // The colour-major order (k = kx + ncx (ky + ncy kz)) regrouped for the
  // cache: blocks that share a cell have equal corners along every direction
  // of equal colour, so ordering lexicographically by (kz, cz, ky, cy, kx, cx)
  // keeps every pair of overlapping blocks in colour order — the same result,
  // with each plane and row of cells swept while it is in cache.
  for (int kz = 0; kz < ncol_[2]; ++kz)
    for (const int cz : corners_[2][static_cast<std::size_t>(kz)])
      for (int ky = 0; ky < ncol_[1]; ++ky)
        for (const int cy : corners_[1][static_cast<std::size_t>(ky)])
          for (int kx = 0; kx < ncol_[0]; ++kx) visit_row(cy, cz, kx, g);
}

template <class F>
void CellList::sweep(F&& f) {
  if (up_.empty() && down_.empty()) {
    visit_all(f);
    return;
  }
  // Colour by colour: the ghosts are refreshed before and returned after
  // each; the blocks without ghost cells (all their cells are this rank's, and
  // none is used by a neighbour in this colour) run while the refresh travels.
  for (int k = 0; k < num_colours_; ++k) {
    post_refresh(k);
    visit_colour(k, f, 1);
    finish_refresh(k);
    visit_colour(k, f, 2);
    give_back(k);
  }
}

template <class F>
void CellList::for_each_pair(F&& f) const {
  if (!up_.empty() || !down_.empty()) throw_if_ghosts();  // ghost slots have no store index
  const std::uint32_t* idx = index_.data();
  auto g = [&](std::uint32_t a, std::uint32_t b, double rx, double ry, double rz, double r2) {
    f(idx[a], idx[b], rx, ry, rz, r2);
  };
  visit_all(g);
}

}  // namespace fluctus::particles
