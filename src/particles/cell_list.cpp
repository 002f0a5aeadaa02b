/// \file cell_list.cpp
/// \brief The search cells of the cell list, their alignment with the rank
/// blocks, the binning (counting sort by search cell, then by id) and the
/// ghost-layer exchange with the neighbour ranks.
#include "fluctus/particles/cell_list.hpp"

#include <algorithm>
#include <cstring>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/particle_domain.hpp"

#if FLUCTUS_HAVE_MPI
#include <mpi.h>
#endif

namespace fluctus::particles {

namespace {

// Tags of the ghost messages (+ the link's offset index 1..7, the same on both sides).
constexpr int kTagCounts = 7300, kTagRecords = 7310, kTagRefresh = 7320, kTagReturn = 7330;
// A ghost record: x, y, z, vx, vy, vz and the id's bits.
constexpr std::size_t kRecord = 7;

const char* const kAxis = "xyz";

template <class T>
void grow(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(std::max(n, 2 * v.size()));
}

}  // namespace

CellList::CellList(const core::Grid& box, double cutoff, std::array<bool, 3> periodic) : indexer_(box) {
  init(box, {0, 0, 0}, box.cells(), {1, 1, 1}, cutoff, periodic);
}

CellList::CellList(const ParticleDomain& domain, double cutoff, std::array<bool, 3> periodic)
    : domain_(&domain), indexer_(domain.region_cells()) {
  // On the region's cells (the whole grid by default), blocks in its indices.
  const core::Grid& g = domain.region_cells();
  const core::Box& b = domain.block();
  if (domain.empty())
    throw Error(ErrorKind::kConfig, "particles.region", "a pair search on a rank that holds no particle cell");
  std::array<int, 3> ranks{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    // ParticleDomain::owner assumes equal blocks; so does the ghost layout.
    if (g.cells(d) % b.n[u] != 0)
      throw Error(ErrorKind::kConfig, "grid.ranks",
                  std::string("the grid-free collision models need equal rank blocks along ") + kAxis[d]);
    ranks[u] = g.cells(d) / b.n[u];
  }
  init(g, b.lo, b.n, ranks, cutoff, periodic);
  setup_links();
}

void CellList::init(const core::Grid& global, std::array<int, 3> lo, std::array<int, 3> nloc_particles,
                    std::array<int, 3> ranks, double cutoff, std::array<bool, 3> periodic) {
  periodic_ = periodic;
  cutoff_ = cutoff;
  if (!(cutoff > 0.0)) throw Error(ErrorKind::kConfig, "particles.diameter", "the collision diameter must be positive");
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    lo_[u] = global.origin(d);
    len_[u] = global.length(d);
    inv_dx_[u] = 1.0 / global.dx(d);  // as CellIndexer: the same particle cell for every position
    if (periodic[u] && len_[u] < 2.0 * cutoff)
      throw Error(ErrorKind::kConfig, "particles.diameter",
                  std::string("the periodic length along ") + kAxis[d] +
                      " must be at least twice the collision diameter (one image within reach)");
    const int N = global.cells(d);
    const double dx = global.dx(d);
    if (dx >= cutoff) {
      // Nest s search cells in each particle cell: any rank block is a union of them.
      int s = std::max(1, static_cast<int>(std::floor(dx / cutoff)));
      while (s > 1 && dx / s < cutoff) --s;
      nest_[u] = s;
      group_[u] = 1;
      n_[u] = N * s;
      h_[u] = dx / s;
    } else {
      // Group g particle cells into one search cell; the last group takes the remainder.
      int g = static_cast<int>(std::ceil(cutoff / dx));
      while (g * dx < cutoff) ++g;
      while (g > 1 && (g - 1) * dx >= cutoff) --g;
      nest_[u] = 1;
      if (g >= N) {
        group_[u] = N;
        n_[u] = 1;
      } else {
        group_[u] = g;
        n_[u] = N / g;
      }
      h_[u] = dx * group_[u];
      // Every interior rank boundary must start a group (all ranks check all of them: the same verdict).
      for (int k = 1; k < ranks[u]; ++k) {
        const int bnd = k * nloc_particles[u];
        if (bnd % group_[u] != 0 || bnd / group_[u] >= n_[u])
          throw Error(ErrorKind::kConfig, "grid.ranks",
                      std::string("the grid-free pair search groups ") + std::to_string(group_[u]) +
                          " particle cells (>= the collision diameter) into a search cell along " + kAxis[d] +
                          ", but the rank blocks there are " + std::to_string(nloc_particles[u]) +
                          " particle cells wide: choose grid.ranks so that the blocks along " + kAxis[d] +
                          " are a multiple of " + std::to_string(group_[u]) +
                          " cells (or fewer ranks), or coarser cells");
      }
    }
    if (group_[u] > 1) {
      slo_[u] = lo[u] / group_[u];
      const int hi = lo[u] + nloc_particles[u];
      nloc_[u] = (hi == N ? n_[u] : hi / group_[u]) - slo_[u];
    } else {
      slo_[u] = lo[u] * nest_[u];
      nloc_[u] = nloc_particles[u] * nest_[u];
    }
    wrap_[u] = periodic[u] && n_[u] >= 3;
    local_wrap_[u] = wrap_[u] && ranks[u] == 1;
    ghost_[u] = slo_[u] + nloc_[u] < n_[u] || (wrap_[u] && ranks[u] > 1);
    down_link_[u] = slo_[u] > 0 || (wrap_[u] && ranks[u] > 1);
    ext_[u] = nloc_[u] + (ghost_[u] ? 1 : 0);
    // Parity colours; an odd periodic count gives its last corner (whose block
    // wraps onto cell 0) a colour of its own.
    ncol_[u] = n_[u] == 1 ? 1 : (wrap_[u] && n_[u] % 2 == 1 ? 3 : 2);
  }
  num_colours_ = ncol_[0] * ncol_[1] * ncol_[2];
  setup_blocks();
}

int CellList::colour_of(int g, int d) const {
  const auto u = static_cast<std::size_t>(d);
  if (ncol_[u] == 1) return 0;
  if (ncol_[u] == 3 && g == n_[u] - 1) return 2;
  return g % 2;
}

void CellList::setup_blocks() {
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    for (auto& c : corners_[u]) c.clear();
    up_index_[u].assign(static_cast<std::size_t>(nloc_[u]), -1);
    for (int c = 0; c < nloc_[u]; ++c) {
      corners_[u][static_cast<std::size_t>(colour_of(slo_[u] + c, d))].push_back(c);
      int up = -1;
      if (c + 1 < nloc_[u])
        up = c + 1;
      else if (ghost_[u])
        up = nloc_[u];  // the ghost layer
      else if (local_wrap_[u])
        up = 0;
      up_index_[u][static_cast<std::size_t>(c)] = up;
    }
  }
  const std::size_t cells = static_cast<std::size_t>(ext_[0]) * ext_[1] * ext_[2];
  begin_.assign(cells, 0);
  end_.assign(cells, 0);
  words_ = (static_cast<std::size_t>(ext_[0]) + 63) / 64;
  const std::size_t rows = static_cast<std::size_t>(ext_[1]) * ext_[2];
  occ_.assign(rows * words_, 0);
  two_.assign(rows * words_, 0);
  zero_.assign(words_, 0);
  for (int k = 0; k < 3; ++k) {
    auto& m = xmask_[static_cast<std::size_t>(k)];
    m.assign(words_, 0);
    if (k >= ncol_[0]) continue;
    for (const int c : corners_[0][static_cast<std::size_t>(k)]) {
      if (local_wrap_[0] && c == nloc_[0] - 1) continue;  // its up cell is 0: visited apart
      m[static_cast<std::size_t>(c) / 64] |= std::uint64_t{1} << (c % 64);
    }
  }
}

void CellList::mark(std::size_t c, std::uint32_t count) {
  const std::size_t ex = static_cast<std::size_t>(ext_[0]);
  const std::size_t r = c / ex, i = c % ex;
  const std::uint64_t bit = std::uint64_t{1} << (i % 64);
  std::uint64_t& o = occ_[r * words_ + i / 64];
  std::uint64_t& t = two_[r * words_ + i / 64];
  o = count >= 1 ? (o | bit) : (o & ~bit);
  t = count >= 2 ? (t | bit) : (t & ~bit);
}

std::uint32_t CellList::ghost_colours(int e, const std::array<int, 3>& c, const std::array<int, 3>& corner_e) const {
  // The blocks that hold the ghost-side cell X (X_d = the ghost layer along the
  // link's directions, c_d elsewhere) have corners X − f, f ⊇ e; their colours.
  std::uint32_t mask = 0;
  for (int f = 0; f < 8; ++f) {
    if ((f & e) != e) continue;
    int colour[3] = {0, 0, 0};
    bool ok = true;
    for (int d = 0; d < 3 && ok; ++d) {
      const auto u = static_cast<std::size_t>(d);
      int g = 0;
      if (e & (1 << d)) {
        g = corner_e[u];
      } else {
        int local = c[u] - ((f >> d) & 1);
        if (local < 0) {
          if (!local_wrap_[u]) {
            ok = false;
            break;
          }
          local = nloc_[u] - 1;
        }
        if (((f >> d) & 1) && up_index_[u][static_cast<std::size_t>(local)] < 0) ok = false;
        g = slo_[u] + local;
      }
      colour[d] = colour_of(g, d);
    }
    if (ok) mask |= 1u << (colour[0] + ncol_[0] * (colour[1] + ncol_[1] * colour[2]));
  }
  return mask;
}

void CellList::setup_links() {
  if (!domain_ || domain_->size() == 1) return;
  const core::Grid& g = domain_->region_cells();
  const core::Box& b = domain_->block();
  for (int e = 1; e < 8; ++e) {
    bool up = true, down = true;
    for (int d = 0; d < 3; ++d)
      if (e & (1 << d)) {
        up = up && ghost_[static_cast<std::size_t>(d)];
        down = down && down_link_[static_cast<std::size_t>(d)];
      }
    std::array<std::int64_t, 3> pu{}, pd{};
    std::array<int, 3> cu{}, cd{};
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      const bool on = e & (1 << d);
      const std::int64_t N = g.cells(d);
      pu[u] = on ? (b.lo[u] + b.n[u]) % N : b.lo[u];
      pd[u] = on ? (b.lo[u] - 1 + N) % N : b.lo[u];
      cu[u] = slo_[u] + nloc_[u] - 1;               // the corner of the ghost holder (me)
      cd[u] = (slo_[u] - 1 + n_[u]) % n_[u];       // the corner of the ghost holder (the rank below)
    }
    auto add_link = [&](std::vector<Link>& links, const std::array<std::int64_t, 3>& p, bool ghost_side,
                        const std::array<int, 3>& corner) {
      Link l;
      l.rank = domain_->region_owner(p[0], p[1], p[2]);
      l.tag = e;
      std::array<int, 3> lo3{}, hi3{};
      for (int d = 0; d < 3; ++d) {
        const auto u = static_cast<std::size_t>(d);
        const bool on = e & (1 << d);
        lo3[u] = on ? (ghost_side ? nloc_[u] : 0) : 0;
        hi3[u] = on ? lo3[u] + 1 : nloc_[u];
      }
      for (int k = lo3[2]; k < hi3[2]; ++k)
        for (int j = lo3[1]; j < hi3[1]; ++j)
          for (int i = lo3[0]; i < hi3[0]; ++i) {
            l.cells.push_back(static_cast<std::uint32_t>((static_cast<std::size_t>(k) * ext_[1] + j) * ext_[0] + i));
            l.colour_mask.push_back(ghost_colours(e, {i, j, k}, corner));
          }
      links.push_back(std::move(l));
    };
    if (up) add_link(up_, pu, true, cu);
    if (down) add_link(down_, pd, false, cd);
  }
}

int CellList::search_index(double x, int d) const {
  const auto u = static_cast<std::size_t>(d);
  const std::int64_t i = indexer_.index(x, d);
  if (group_[u] > 1) return static_cast<int>(std::min<std::int64_t>(i / group_[u], n_[u] - 1));
  if (nest_[u] == 1) return static_cast<int>(i);
  // The position within its particle cell (exact: t and i are close), cut into nest_ parts.
  const double frac = (x - lo_[u]) * inv_dx_[u] - static_cast<double>(i);
  int sub = frac > 0.0 ? static_cast<int>(frac * nest_[u]) : 0;
  if (sub >= nest_[u]) sub = nest_[u] - 1;
  return static_cast<int>(i) * nest_[u] + sub;
}

void CellList::build(const ParticleStore& store) {
  const std::size_t n = store.size();
  grow(cell_, n);
  grow(index_, n);
  grow(id_, n);
  for (int d = 0; d < 3; ++d) {
    grow(x_[static_cast<std::size_t>(d)], n);
    grow(v_[static_cast<std::size_t>(d)], n);
  }
  const double* px = store.x(0);
  const double* py = store.x(1);
  const double* pz = store.x(2);
  const std::uint64_t* pid = store.id();
  auto local = [this](double x, int d) {
    const auto u = static_cast<std::size_t>(d);
    // Clamped defensively: after migration every particle is in this block.
    const int l = search_index(x, d) - slo_[u];
    return static_cast<std::size_t>(l < 0 ? 0 : (l >= nloc_[u] ? nloc_[u] - 1 : l));
  };
  // Counting sort: end_ counts, begin_ the prefix; end_ is then the scatter cursor.
  std::fill(end_.begin(), end_.end(), 0u);
  const auto ex = static_cast<std::size_t>(ext_[0]), exy = ex * static_cast<std::size_t>(ext_[1]);
  for (std::size_t p = 0; p < n; ++p) {
    const auto c = static_cast<std::uint32_t>(local(pz[p], 2) * exy + local(py[p], 1) * ex + local(px[p], 0));
    cell_[p] = c;
    ++end_[c];
  }
  // Prefix sums, and the occupancy bits of every row, word by word (branch-free).
  std::uint32_t run = 0;
  const std::size_t rows = static_cast<std::size_t>(ext_[1]) * ext_[2];
  for (std::size_t r = 0; r < rows; ++r) {
    std::uint32_t* cnt = end_.data() + r * ex;
    std::uint32_t* first = begin_.data() + r * ex;
    for (std::size_t w = 0; w < words_; ++w) {
      std::uint64_t o = 0, t = 0;
      const std::size_t i0 = 64 * w, i1 = std::min(ex, i0 + 64);
      for (std::size_t i = i0; i < i1; ++i) {
        const std::uint32_t k = cnt[i];
        first[i] = run;
        run += k;
        cnt[i] = first[i];
        o |= std::uint64_t{k > 0} << (i - i0);
        t |= std::uint64_t{k > 1} << (i - i0);
      }
      occ_[r * words_ + w] = o;
      two_[r * words_ + w] = t;
    }
  }
  for (std::size_t p = 0; p < n; ++p) index_[end_[cell_[p]]++] = static_cast<std::uint32_t>(p);
  // Order each cell of two or more by id (found from the bits): insertion
  // sort, the cells hold a few particles.
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t w = 0; w < words_; ++w)
      for (std::uint64_t bits = two_[r * words_ + w]; bits; bits &= bits - 1) {
        const std::size_t c = r * ex + 64 * w + static_cast<std::size_t>(__builtin_ctzll(bits));
        const std::uint32_t b = begin_[c], e = end_[c];
        for (std::uint32_t a = b + 1; a < e; ++a) {
          const std::uint32_t v = index_[a];
          const std::uint64_t key = pid[v];
          std::uint32_t q = a;
          while (q > b && pid[index_[q - 1]] > key) {
            index_[q] = index_[q - 1];
            --q;
          }
          index_[q] = v;
        }
      }
  const double* pv[3] = {store.v(0), store.v(1), store.v(2)};
  const double* pxs[3] = {px, py, pz};
  for (std::size_t s = 0; s < n; ++s) id_[s] = pid[index_[s]];
  for (std::size_t d = 0; d < 3; ++d) {
    double* xd = x_[d].data();
    double* vd = v_[d].data();
    for (std::size_t s = 0; s < n; ++s) {
      const std::uint32_t p = index_[s];
      xd[s] = pxs[d][p];
      vd[s] = pv[d][p];
    }
  }
  local_ = slots_ = n;
  if (!up_.empty() || !down_.empty()) exchange_ghosts();
}

void CellList::store_velocities(ParticleStore& store) const {
  for (int d = 0; d < 3; ++d) {
    double* out = store.v(d);
    const double* in = v_[static_cast<std::size_t>(d)].data();
    for (std::size_t s = 0; s < local_; ++s) out[index_[s]] = in[s];
  }
}

void CellList::throw_if_ghosts() {
  throw Error("CellList::for_each_pair: the list holds ghost particles of other ranks (use sweep())");
}

#if FLUCTUS_HAVE_MPI

void CellList::exchange_ghosts() {
  MPI_Comm comm = domain_->comm().native();
  MPI_Request req[14];
  int nreq = 0;
  // 1. Particles per cell: the ghost holder sizes its slots.
  for (Link& l : up_) {
    grow(l.recv, l.cells.size());
    MPI_Irecv(l.recv.data(), static_cast<int>(l.cells.size()), MPI_DOUBLE, l.rank, kTagCounts + l.tag, comm,
              &req[nreq++]);
  }
  for (Link& l : down_) {
    grow(l.send, l.cells.size());
    for (std::size_t q = 0; q < l.cells.size(); ++q) l.send[q] = end_[l.cells[q]] - begin_[l.cells[q]];
    MPI_Isend(l.send.data(), static_cast<int>(l.cells.size()), MPI_DOUBLE, l.rank, kTagCounts + l.tag, comm,
              &req[nreq++]);
  }
  MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE);
  std::uint32_t slot = static_cast<std::uint32_t>(local_);
  for (Link& l : up_)
    for (std::size_t q = 0; q < l.cells.size(); ++q) {
      begin_[l.cells[q]] = slot;
      slot += static_cast<std::uint32_t>(l.recv[q]);
      end_[l.cells[q]] = slot;
      mark(l.cells[q], end_[l.cells[q]] - begin_[l.cells[q]]);
    }
  slots_ = slot;
  grow(id_, slots_);
  for (int d = 0; d < 3; ++d) {
    grow(x_[static_cast<std::size_t>(d)], slots_);
    grow(v_[static_cast<std::size_t>(d)], slots_);
  }
  // 2. The records, cell by cell in the link's order, each cell by id.
  nreq = 0;
  for (Link& l : up_) {
    const std::size_t count = l.cells.empty() ? 0 : end_[l.cells.back()] - begin_[l.cells.front()];
    grow(l.recv, kRecord * count);
    MPI_Irecv(l.recv.data(), static_cast<int>(kRecord * count), MPI_DOUBLE, l.rank, kTagRecords + l.tag, comm,
              &req[nreq++]);
  }
  for (Link& l : down_) {
    std::size_t count = 0;
    for (const std::uint32_t c : l.cells) count += end_[c] - begin_[c];
    grow(l.send, kRecord * count);
    double* w = l.send.data();
    for (const std::uint32_t c : l.cells)
      for (std::uint32_t s = begin_[c]; s < end_[c]; ++s) {
        for (std::size_t d = 0; d < 3; ++d) *w++ = x_[d][s];
        for (std::size_t d = 0; d < 3; ++d) *w++ = v_[d][s];
        std::memcpy(w++, &id_[s], sizeof(double));
      }
    MPI_Isend(l.send.data(), static_cast<int>(kRecord * count), MPI_DOUBLE, l.rank, kTagRecords + l.tag, comm,
              &req[nreq++]);
  }
  MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE);
  for (Link& l : up_) {
    if (l.cells.empty()) continue;
    const double* r = l.recv.data();
    for (std::uint32_t s = begin_[l.cells.front()]; s < end_[l.cells.back()]; ++s) {
      for (std::size_t d = 0; d < 3; ++d) x_[d][s] = *r++;
      for (std::size_t d = 0; d < 3; ++d) v_[d][s] = *r++;
      std::memcpy(&id_[s], r++, sizeof(double));
    }
  }
}

namespace {

// Velocities of the slots of the cells of `l` used by colour k, packed or unpacked in the link's order.
std::size_t count_used(const std::vector<std::uint32_t>& cells, const std::vector<std::uint32_t>& mask,
                       const std::vector<std::uint32_t>& begin, const std::vector<std::uint32_t>& end,
                       std::uint32_t bit) {
  std::size_t n = 0;
  for (std::size_t q = 0; q < cells.size(); ++q)
    if (mask[q] & bit) n += end[cells[q]] - begin[cells[q]];
  return n;
}

}  // namespace

struct CellList::Requests {
  MPI_Request req[14];  // up to 7 links each way
  int n = 0;
};

void CellList::post_velocities(std::uint32_t bit, std::vector<Link>& in, std::vector<Link>& out, int tag,
                               Requests& r) {
  MPI_Comm comm = domain_->comm().native();
  r.n = 0;
  for (Link& l : in) {
    const std::size_t n = count_used(l.cells, l.colour_mask, begin_, end_, bit);
    if (n == 0) continue;
    grow(l.recv, 3 * n);
    MPI_Irecv(l.recv.data(), static_cast<int>(3 * n), MPI_DOUBLE, l.rank, tag + l.tag, comm, &r.req[r.n++]);
  }
  for (Link& l : out) {
    const std::size_t n = count_used(l.cells, l.colour_mask, begin_, end_, bit);
    if (n == 0) continue;
    grow(l.send, 3 * n);
    double* w = l.send.data();
    for (std::size_t q = 0; q < l.cells.size(); ++q) {
      if (!(l.colour_mask[q] & bit)) continue;
      for (std::uint32_t s = begin_[l.cells[q]]; s < end_[l.cells[q]]; ++s)
        for (std::size_t d = 0; d < 3; ++d) *w++ = v_[d][s];
    }
    MPI_Isend(l.send.data(), static_cast<int>(3 * n), MPI_DOUBLE, l.rank, tag + l.tag, comm, &r.req[r.n++]);
  }
}

void CellList::land_velocities(std::uint32_t bit, const std::vector<Link>& in, Requests& r) {
  MPI_Waitall(r.n, r.req, MPI_STATUSES_IGNORE);
  r.n = 0;
  for (const Link& l : in) {
    const double* p = l.recv.data();
    for (std::size_t q = 0; q < l.cells.size(); ++q) {
      if (!(l.colour_mask[q] & bit)) continue;
      for (std::uint32_t s = begin_[l.cells[q]]; s < end_[l.cells[q]]; ++s)
        for (std::size_t d = 0; d < 3; ++d) v_[d][s] = *p++;
    }
  }
}

void CellList::post_refresh(int k) {
  if (!requests_) requests_ = std::make_unique<Requests>();
  post_velocities(1u << k, up_, down_, kTagRefresh, *requests_);
}

void CellList::finish_refresh(int k) { land_velocities(1u << k, up_, *requests_); }

void CellList::give_back(int k) {
  if (!requests_) requests_ = std::make_unique<Requests>();
  post_velocities(1u << k, down_, up_, kTagReturn, *requests_);
  land_velocities(1u << k, down_, *requests_);
}

#else

// Without MPI there is one rank and never a link.
struct CellList::Requests {};
void CellList::post_velocities(std::uint32_t, std::vector<Link>&, std::vector<Link>&, int, Requests&) {}
void CellList::land_velocities(std::uint32_t, const std::vector<Link>&, Requests&) {}
void CellList::exchange_ghosts() {}
void CellList::post_refresh(int) {}
void CellList::finish_refresh(int) {}
void CellList::give_back(int) {}

#endif

CellList::~CellList() = default;

std::size_t CellList::bytes() const {
  std::size_t b = (begin_.size() + end_.size()) * sizeof(std::uint32_t) +
                  (cell_.size() + index_.size()) * sizeof(std::uint32_t) + id_.size() * sizeof(std::uint64_t);
  for (std::size_t d = 0; d < 3; ++d) b += (x_[d].size() + v_[d].size()) * sizeof(double);
  for (const auto* links : {&up_, &down_})
    for (const Link& l : *links)
      b += (l.send.size() + l.recv.size()) * sizeof(double) + 2 * l.cells.size() * sizeof(std::uint32_t);
  return b;
}

}  // namespace fluctus::particles
