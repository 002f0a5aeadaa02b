/// \file migration.hpp
/// \brief Moving particles to the rank that owns their cell, after streaming.
#pragma once

#include <cstdint>
#include <vector>

#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief What one migration did on this rank.
struct MigrationStats {
  std::uint64_t sent = 0;      ///< particles that left for other ranks
  std::uint64_t received = 0;  ///< particles that arrived
};

/// \brief Sends every particle whose cell another rank owns to that rank, and
/// records every particle's LOCAL cell in the store's cell buffer, so that the
/// next ParticleStore::sort_by_cell uses exactly the cells a one-rank run
/// would (cells are found on the region's grid, ParticleDomain::region_cells(),
/// the whole grid by default; a rank with an empty block sends all it holds).
///
/// A particle may go to any rank (a fast particle, a periodic wrap across a
/// thin block): destinations come from the owner map, counts travel by one
/// MPI_Alltoall and the particles (64-byte records: x, v, id, species) by one
/// MPI_Alltoallv. An arrival takes a leaver's slot near its own place in the
/// cell order (both lie mostly in the block's boundary layers); the others
/// are appended, and the leavers left over stay, marked
/// ParticleStore::drop_cell(), until the sort drops them. No other particle
/// moves. So migrate() must be followed by sort_by_cell()
/// before the store is used (Dsmc::sort does both). Pairs
/// and cell sums take a cell's particles by id (ParticleStore::cell_id_order),
/// which makes the storage order irrelevant and runs bitwise independent of
/// the rank count.
/// Buffers are kept between calls (no allocation in a steady state).
class Migrator {
 public:
  explicit Migrator(const ParticleDomain& domain);

  /// \brief Collective over the domain's communicator. Positions must lie in
  /// the region's box (streaming keeps them there).
  MigrationStats migrate(ParticleStore& store);
  /// \brief As migrate(store), when the stream recorded every particle's local
  /// cell and listed those outside the block (OwnedCells): only the listed
  /// particles are looked at (Error if the cells are not recorded or a listed
  /// particle lies inside the block).
  MigrationStats migrate(ParticleStore& store, const std::vector<std::uint32_t>& leavers);

 private:
  // Step 1, the leavers (all particles looked at, or the listed ones), then exchange().
  MigrationStats collect(ParticleStore& store, const std::vector<std::uint32_t>* leavers);
  // Steps 2-5, after leaving_ and dest_ are set: exchange, place the arrivals.
  MigrationStats exchange(ParticleStore& store);
  struct Record {
    double x[3];
    double v[3];
    std::uint64_t id;
    std::uint64_t species;
  };
  const ParticleDomain* domain_;
  CellIndexer global_;
  std::vector<int> send_count_, recv_count_, send_offset_, recv_offset_;
  std::vector<std::uint32_t> leaving_;  // indices of the particles that leave
  std::vector<int> dest_;               // their destination ranks
  std::vector<Record> send_, recv_;
  std::vector<std::uint32_t> arrival_cell_;  // local cell of each arrival
  std::vector<std::uint32_t> arrival_order_;  // arrivals by (cell, index)
  std::vector<std::uint32_t> arrival_slot_;   // the leaver's slot each takes (or none)
  std::vector<std::uint32_t> spare_;          // the leavers' slots no arrival took
};

}  // namespace fluctus::particles
