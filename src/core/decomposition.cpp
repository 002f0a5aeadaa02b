#include "fluctus/core/decomposition.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <sstream>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

namespace {

constexpr const char* kAxis = "xyz";

std::string shape(const std::array<int, 3>& a) {
  return std::to_string(a[0]) + " x " + std::to_string(a[1]) + " x " + std::to_string(a[2]);
}

// A sub-box of a field's local index space (ghosts included), [lo, hi) per direction.
struct Range {
  std::array<int, 3> lo, hi;
  [[nodiscard]] std::size_t count() const {
    return static_cast<std::size_t>(hi[0] - lo[0]) * static_cast<std::size_t>(hi[1] - lo[1]) *
           static_cast<std::size_t>(hi[2] - lo[2]);
  }
};

// The whole local index range of `f` along every direction but d, [a, b) along d.
Range slab(const Field& f, int d, int a, int b) {
  const FieldLayout& L = f.layout();
  Range r;
  for (int e = 0; e < 3; ++e) {
    r.lo[e] = -L.ghost[e];
    r.hi[e] = L.extent(e) - L.ghost[e];
  }
  r.lo[d] = a;
  r.hi[d] = b;
  return r;
}

// Packs (or, with Unpack, unpacks) every component of f over r; the inner loop
// runs along x, contiguous in memory.
template <bool Unpack>
void transfer(Field& f, const Range& r, double* buf) {
  std::size_t m = 0;
  const int nx = r.hi[0] - r.lo[0];
  for (int c = 0; c < f.num_components(); ++c) {
    double* base = f.component(c);
    for (int k = r.lo[2]; k < r.hi[2]; ++k)
      for (int j = r.lo[1]; j < r.hi[1]; ++j) {
        double* row = base + f.index(r.lo[0], j, k);
        if constexpr (Unpack)
          std::copy_n(buf + m, nx, row);
        else
          std::copy_n(row, nx, buf + m);
        m += static_cast<std::size_t>(nx);
      }
  }
}

void copy_region(Field& f, const Range& from, const Range& to) {
  const int nx = from.hi[0] - from.lo[0];
  const int dj = to.lo[1] - from.lo[1], dk = to.lo[2] - from.lo[2], di = to.lo[0] - from.lo[0];
  for (int c = 0; c < f.num_components(); ++c) {
    double* base = f.component(c);
    for (int k = from.lo[2]; k < from.hi[2]; ++k)
      for (int j = from.lo[1]; j < from.hi[1]; ++j)
        std::copy_n(base + f.index(from.lo[0], j, k), nx, base + f.index(from.lo[0] + di, j + dj, k + dk));
  }
}

}  // namespace

std::array<int, 3> Decomposition::choose_ranks(const Grid& grid, int nranks,
                                               std::array<int, 3> requested) {
  if (nranks < 1) throw Error(ErrorKind::kConfig, "Decomposition", "rank count must be >= 1");
  for (int d = 0; d < 3; ++d) {
    if (requested[d] < 0)
      throw Error(ErrorKind::kConfig, "Decomposition",
                  std::string("ranks along ") + kAxis[d] + " must be >= 0 (0 = choose)");
    if (requested[d] > 1 && !grid.active(d))
      throw Error(ErrorKind::kConfig, "Decomposition",
                  std::string("cannot split the inactive direction ") + kAxis[d] +
                      " (1 cell) over " + std::to_string(requested[d]) + " ranks");
    if (requested[d] > 0 && grid.cells(d) % requested[d] != 0)
      throw Error(ErrorKind::kConfig, "Decomposition",
                  std::to_string(grid.cells(d)) + " cells along " + kAxis[d] +
                      " cannot be split evenly over " + std::to_string(requested[d]) + " ranks");
  }
  if (requested[0] > 0 && requested[1] > 0 && requested[2] > 0 &&
      requested[0] * requested[1] * requested[2] != nranks)
    throw Error(ErrorKind::kConfig, "Decomposition",
                "a process grid of " + shape(requested) + " needs " +
                    std::to_string(requested[0] * requested[1] * requested[2]) +
                    " ranks, but the run has " + std::to_string(nranks));

  // MPI_Dims_create ignores divisibility of the cell counts, so the split is
  // searched here: every factorisation of nranks over the directions, keeping
  // the one with the least halo surface per rank (ties: split z before y before x,
  // which keeps x-rows contiguous).
  std::array<int, 3> best{0, 0, 0};
  double best_cost = std::numeric_limits<double>::infinity();
  for (int px = 1; px <= nranks; ++px) {
    if (nranks % px) continue;
    for (int py = 1; py <= nranks / px; ++py) {
      if ((nranks / px) % py) continue;
      const std::array<int, 3> p{px, py, nranks / px / py};
      bool ok = true;
      for (int d = 0; d < 3 && ok; ++d) {
        if (requested[d] > 0 && p[d] != requested[d]) ok = false;
        if (grid.cells(d) % p[d] != 0) ok = false;
        if (p[d] > 1 && !grid.active(d)) ok = false;
      }
      if (!ok) continue;
      double cost = 0;
      for (int d = 0; d < 3; ++d)
        if (p[d] > 1) {
          double face = 1;
          for (int e = 0; e < 3; ++e)
            if (e != d) face *= double(grid.cells(e)) / p[e];
          cost += face;
        }
      cost += 1e-9 * (p[0] * 4.0 + p[1] * 2.0);  // tie-break
      if (cost < best_cost) {
        best_cost = cost;
        best = p;
      }
    }
  }
  if (best[0] == 0) {
    std::ostringstream msg;
    msg << "cannot split " << shape(grid.cells()) << " cells into " << nranks
        << " equal blocks: every split direction's cell count must be divisible by its rank "
           "count (choose a rank count that divides the cell counts, or set grid.ranks)";
    throw Error(ErrorKind::kConfig, "Decomposition", msg.str());
  }
  return best;
}

Decomposition::Decomposition(const Grid& grid, Comm comm, std::array<bool, 3> periodic,
                             std::array<int, 3> ranks)
    : grid_(grid), comm_(comm), periodic_(periodic) {
  size_ = comm.size();
  dims_ = choose_ranks(grid, size_, ranks);
#if FLUCTUS_HAVE_MPI
  std::array<int, 3> per{int(periodic[0]), int(periodic[1]), int(periodic[2])};
  // Column-major process grid (x fastest) so that rank = cx + px*(cy + py*cz);
  // MPI's Cartesian ranks are row-major, so the dims are passed reversed.
  std::array<int, 3> rdims{dims_[2], dims_[1], dims_[0]};
  std::array<int, 3> rper{per[2], per[1], per[0]};
  MPI_Cart_create(comm.native(), 3, rdims.data(), rper.data(), 0, &cart_);
  MPI_Comm_dup(cart_, &control_);
  comm_ = Comm(cart_, control_);
  rank_ = comm_.rank();
  std::array<int, 3> rc{};
  MPI_Cart_coords(cart_, rank_, 3, rc.data());
  coords_ = {rc[2], rc[1], rc[0]};
  for (int d = 0; d < 3; ++d) {
    int lo = MPI_PROC_NULL, hi = MPI_PROC_NULL;
    MPI_Cart_shift(cart_, 2 - d, 1, &lo, &hi);
    neighbor_[d] = {lo == MPI_PROC_NULL ? -1 : lo, hi == MPI_PROC_NULL ? -1 : hi};
  }
#else
  rank_ = 0;
  for (int d = 0; d < 3; ++d) neighbor_[d] = {periodic[d] ? 0 : -1, periodic[d] ? 0 : -1};
#endif
  box_ = box_of(rank_);
}

Decomposition::~Decomposition() {
#if FLUCTUS_HAVE_MPI
  int finalised = 0;
  MPI_Finalized(&finalised);
  if (control_ != MPI_COMM_NULL && !finalised) MPI_Comm_free(&control_);
  if (cart_ != MPI_COMM_NULL && !finalised) MPI_Comm_free(&cart_);
#endif
}

Box Decomposition::box_of(int rank) const {
  const std::array<int, 3> c{rank % dims_[0], (rank / dims_[0]) % dims_[1], rank / (dims_[0] * dims_[1])};
  Box b;
  for (int d = 0; d < 3; ++d) {
    b.n[d] = grid_.cells(d) / dims_[d];
    b.lo[d] = c[d] * b.n[d];
  }
  return b;
}

FieldLayout Decomposition::layout(int ghost, Centering centering) const {
  if (ghost < 0) throw Error("Decomposition::layout: negative ghost width");
  FieldLayout L;
  L.box = box_;
  L.centering = centering;
  for (int d = 0; d < 3; ++d) {
    L.ghost[d] = grid_.active(d) ? ghost : 0;
    // Decided alike on every rank (a walled direction's first rank has no low
    // neighbour, but the others do): ghosts come from another block, or from
    // the block itself across a periodic face.
    if (L.ghost[d] + centering.stagger[d] > box_.n[d] && (dims_[d] > 1 || periodic_[d]))
      throw Error(ErrorKind::kConfig, "Decomposition",
                  std::string("ghost width ") + std::to_string(ghost) + " exceeds the " +
                      std::to_string(box_.n[d]) + " cells per rank along " + kAxis[d] +
                      ": use fewer ranks in that direction");
    const bool top_face_owned = centering.stagger[d] == 1 && neighbor_[d][1] < 0;
    L.owned_extent[d] = box_.n[d] + (top_face_owned ? 1 : 0);
  }
  return L;
}

Field Decomposition::make_field(std::vector<std::string> names, int ghost, Centering centering) const {
  return Field(layout(ghost, centering), std::move(names));
}

std::array<int, 3> Decomposition::global_extent(Centering centering) const {
  std::array<int, 3> e{};
  for (int d = 0; d < 3; ++d)
    e[d] = grid_.cells(d) + ((centering.stagger[d] == 1 && !periodic_[d]) ? 1 : 0);
  return e;
}

void Decomposition::exchange_halos(Field& f) const {
  const FieldLayout& L = f.layout();
  for (int d = 0; d < 3; ++d) {
    const int g = L.ghost[d], s = L.centering.stagger[d], n = L.box.n[d];
    if (g == 0 && s == 0) continue;
    // Upper ghosts [n, n+s+g) come from the high neighbour's [0, s+g);
    // lower ghosts [-g, 0) from the low neighbour's [n-g, n).
    const Range up_recv = slab(f, d, n, n + s + g), up_send = slab(f, d, 0, s + g);
    const Range lo_recv = slab(f, d, -g, 0), lo_send = slab(f, d, n - g, n);
    const int lo_nb = neighbor_[d][0], hi_nb = neighbor_[d][1];
    if (lo_nb == rank_ && hi_nb == rank_) {  // periodic with one rank along d: copy in place
      if (s + g > 0) copy_region(f, up_send, up_recv);
      if (g > 0) copy_region(f, lo_send, lo_recv);
      continue;
    }
#if FLUCTUS_HAVE_MPI
    const int nc = f.num_components();
    auto sendrecv = [&](const Range& send, int dest, const Range& recv, int source, int tag) {
      const std::size_t ns = send.count() * static_cast<std::size_t>(nc);
      const std::size_t nr = recv.count() * static_cast<std::size_t>(nc);
      if (ns == 0 && nr == 0) return;
      if (send_.size() < ns) send_.resize(ns);
      if (recv_.size() < nr) recv_.resize(nr);
      if (dest >= 0) transfer<false>(f, send, send_.data());
      MPI_Sendrecv(send_.data(), static_cast<int>(ns), MPI_DOUBLE, dest < 0 ? MPI_PROC_NULL : dest, tag,
                   recv_.data(), static_cast<int>(nr), MPI_DOUBLE, source < 0 ? MPI_PROC_NULL : source,
                   tag, comm_.native(), MPI_STATUS_IGNORE);
      if (source >= 0) transfer<true>(f, recv, recv_.data());
    };
    sendrecv(up_send, lo_nb, up_recv, hi_nb, 2 * d);
    if (g > 0) sendrecv(lo_send, hi_nb, lo_recv, lo_nb, 2 * d + 1);
#endif
  }
}

}  // namespace fluctus::core
