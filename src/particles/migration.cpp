/// \file migration.cpp
/// \brief Particle migration: owner of each particle, all-to-all exchange, local cells.
#include "fluctus/particles/migration.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <string>
#include <utility>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

Migrator::Migrator(const ParticleDomain& domain)
    : domain_(&domain),
      global_(domain.region_cells()),
      send_count_(static_cast<std::size_t>(domain.size()), 0),
      recv_count_(static_cast<std::size_t>(domain.size()), 0),
      send_offset_(static_cast<std::size_t>(domain.size()) + 1, 0),
      recv_offset_(static_cast<std::size_t>(domain.size()) + 1, 0) {}

MigrationStats Migrator::migrate(ParticleStore& store) { return collect(store, nullptr); }

MigrationStats Migrator::migrate(ParticleStore& store, const std::vector<std::uint32_t>& leavers) {
  if (!store.cells_recorded())
    throw Error("Migrator::migrate: the leavers' list needs the local cells recorded by the stream");
  return collect(store, &leavers);
}

MigrationStats Migrator::collect(ParticleStore& store, const std::vector<std::uint32_t>* leavers) {
  // 1. The leavers: their destinations, and their gaps' places (the cell that
  // held the slot at the last sort). Without the stream's list, every
  // particle's global cell: a local cell for the stayers (into the cell buffer).
  const core::Box& box = domain_->block();
  const std::size_t n = store.size();
  leaving_.clear();
  dest_.clear();
  const double* px = std::as_const(store).x(0);
  const double* py = std::as_const(store).x(1);
  const double* pz = std::as_const(store).x(2);
  std::uint32_t* cell = store.cell_buffer();
  std::array<std::int64_t, 3> g{};
  const auto leave = [&](std::uint32_t i) {
    cell[i] = store.sorted_cell_of_slot(i);
    leaving_.push_back(i);
    dest_.push_back(domain_->region_owner(g[0], g[1], g[2]));
  };
  if (leavers == nullptr) {
    for (std::size_t i = 0; i < n; ++i)
      if (!global_.block_cell(px[i], py[i], pz[i], box, g, cell[i])) [[unlikely]]
        leave(static_cast<std::uint32_t>(i));
  } else {
    for (const std::uint32_t i : *leavers) {
      std::uint32_t local = 0;
      if (i >= n || global_.block_cell(px[i], py[i], pz[i], box, g, local))
        throw Error("Migrator::migrate: a listed leaver is not a particle outside this rank's block");
      leave(i);
    }
  }
  return exchange(store);
}

MigrationStats Migrator::exchange(ParticleStore& store) {
  const ParticleDomain& dom = *domain_;
  const std::size_t nranks = static_cast<std::size_t>(dom.size());
  const std::size_t n = store.size();
  MigrationStats stats;
  if (nranks == 1 && !leaving_.empty())
    throw Error("Migrator: a particle lies outside the one-rank domain (not streamed into the box?)");

  // 2. Pack the leavers by destination.
  std::fill(send_count_.begin(), send_count_.end(), 0);
  for (const int r : dest_) ++send_count_[static_cast<std::size_t>(r)];
  send_offset_[0] = 0;
  for (std::size_t r = 0; r < nranks; ++r) send_offset_[r + 1] = send_offset_[r] + send_count_[r];
  send_.resize(leaving_.size());
  {
    std::vector<int>& cursor = recv_offset_;  // scratch until the counts arrive
    std::copy(send_offset_.begin(), send_offset_.end(), cursor.begin());
    for (std::size_t m = 0; m < leaving_.size(); ++m) {
      const std::size_t i = leaving_[m];
      Record& r = send_[static_cast<std::size_t>(cursor[static_cast<std::size_t>(dest_[m])]++)];
      for (int d = 0; d < 3; ++d) {
        r.x[d] = std::as_const(store).x(d)[i];
        r.v[d] = std::as_const(store).v(d)[i];
      }
      r.id = std::as_const(store).id()[i];
      r.species = std::as_const(store).species()[i];
    }
  }
  stats.sent = leaving_.size();

  // 3. Exchange counts, then records.
#if FLUCTUS_HAVE_MPI
  if (nranks > 1) {
    MPI_Comm comm = dom.comm().native();
    MPI_Alltoall(send_count_.data(), 1, MPI_INT, recv_count_.data(), 1, MPI_INT, comm);
    recv_offset_[0] = 0;
    for (std::size_t r = 0; r < nranks; ++r) recv_offset_[r + 1] = recv_offset_[r] + recv_count_[r];
    recv_.resize(static_cast<std::size_t>(recv_offset_[nranks]));
    // Byte counts: one record is 64 bytes; fine below 2^31 bytes per rank pair.
    std::vector<int>& sc = send_count_;
    std::vector<int>& rc = recv_count_;
    constexpr int kB = static_cast<int>(sizeof(Record));
    for (std::size_t r = 0; r < nranks; ++r) {
      sc[r] *= kB;
      rc[r] *= kB;
      send_offset_[r] *= kB;
      recv_offset_[r] *= kB;
    }
    MPI_Alltoallv(send_.data(), sc.data(), send_offset_.data(), MPI_BYTE, recv_.data(), rc.data(),
                  recv_offset_.data(), MPI_BYTE, comm);
  } else
#endif
  {
    recv_.clear();
  }
  stats.received = recv_.size();

  // 4. The arrivals' local cells, and the arrivals in (cell, index) order.
  const std::size_t na = recv_.size();
  arrival_cell_.resize(na);
  arrival_order_.resize(na);
  for (std::size_t m = 0; m < na; ++m) {
    const Record& r = recv_[m];
    std::array<std::int64_t, 3> g{};
    if (!global_.block_cell(r.x[0], r.x[1], r.x[2], dom.block(), g, arrival_cell_[m]))
      throw Error(ErrorKind::kRuntime, "particle id " + std::to_string(r.id),
                  "Migrator: received a particle this rank does not own");
    arrival_order_[m] = static_cast<std::uint32_t>(m);
  }
  std::sort(arrival_order_.begin(), arrival_order_.end(), [this](std::uint32_t a, std::uint32_t b) {
    return arrival_cell_[a] != arrival_cell_[b] ? arrival_cell_[a] < arrival_cell_[b] : a < b;
  });
  // 5. Arrivals take the leavers' slots where both lie within a row of
  // cells of each other in the cell order (a gap's place is the cell that
  // held its slot at the last sort): they land near their place, within the
  // sort's window.
  // The others are appended (resize keeps the cell buffer's contents), and
  // the leavers left over are dropped by the sort. Closing the gaps instead
  // would copy every particle after the first one once more (a whole pass
  // over the arrays); filling them in any order sends particles past the
  // window, which the sort then widens.
  constexpr std::uint32_t kAppend = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t* cell = store.cell_buffer();
  const auto row = static_cast<std::uint32_t>(dom.block().n[0]);
  arrival_slot_.assign(na, kAppend);
  spare_.clear();  // the leavers' slots no arrival took
  std::size_t appended = 0;
  {
    std::size_t g = 0;
    for (std::size_t k = 0; k < na; ++k) {
      const std::uint32_t ca = arrival_cell_[arrival_order_[k]];
      while (g < leaving_.size() && cell[leaving_[g]] + row < ca) spare_.push_back(leaving_[g++]);
      if (g < leaving_.size() && cell[leaving_[g]] <= ca + row) {
        arrival_slot_[k] = leaving_[g++];
      } else {
        ++appended;
      }
    }
    spare_.insert(spare_.end(), leaving_.begin() + static_cast<std::ptrdiff_t>(g), leaving_.end());
  }
  // Arrivals that would grow the arrays (a first migration of a whole initial
  // state: arrays grown for that moment would stay large for the run) take
  // the spare slots, wherever they are.
  std::size_t s = 0;
  for (std::size_t k = 0; k < na && n + appended > store.capacity() && s < spare_.size(); ++k)
    if (arrival_slot_[k] == kAppend) {
      arrival_slot_[k] = spare_[s++];
      --appended;
    }
  for (; s < spare_.size(); ++s) store.drop_at_sort(spare_[s]);
  store.resize(n + appended);
  {
    cell = store.cell_buffer();
    double* x[3] = {store.x(0), store.x(1), store.x(2)};
    double* v[3] = {store.v(0), store.v(1), store.v(2)};
    std::uint8_t* sp = store.species();
    std::size_t next = n;
    for (std::size_t k = 0; k < na; ++k) {
      const std::size_t m = arrival_order_[k];
      const Record& r = recv_[m];
      const std::size_t i = arrival_slot_[k] != kAppend ? arrival_slot_[k] : next++;
      for (int d = 0; d < 3; ++d) {
        x[d][i] = r.x[d];
        v[d][i] = r.v[d];
      }
      store.set_id(i, r.id);  // (through id() the next sort would check every id again)
      sp[i] = static_cast<std::uint8_t>(r.species);
      cell[i] = arrival_cell_[m];
    }
  }
  store.record_cells();
  return stats;
}

}  // namespace fluctus::particles
