/// \file stream_hook.hpp
/// \brief Bodies that move with the particles during the stream (the structures' seam in Dsmc).
#pragma once

#include <cstdint>
#include <vector>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

class ParticleDomain;

/// \brief What a stream hook sees of one stream() call of Dsmc.
struct StreamContext {
  const core::Grid& global_cells;  ///< the whole particle box (walls and wraps are its faces)
  const core::Grid& local_cells;   ///< this rank's cells (== global_cells on one process)
  core::Box block;                 ///< local_cells as a block of global_cells
  const DomainBoundaries& bc;
  const core::Rng& rng;
  std::uint32_t step;      ///< the step number (keys the random numbers)
  double dt;               ///< time step (time units)
  double mass;             ///< particle mass m (mass units)
  FaceTally* tally;        ///< counts this rank's particles' crossings (nullptr: none)
  const ParticleDomain* domain;  ///< nullptr on one process
  /// \brief On one rank of several: the slots of the particles that left the
  /// block, ascending (the stream's list, which the hook extends); nullptr otherwise.
  std::vector<std::uint32_t>* leavers;
};

/// \brief Something that moves with the particles within each step and
/// collides with them (the structures module's bodies): Dsmc calls
/// before_stream() ahead of its ballistic pass and after_stream() after it,
/// once per step (one virtual call per sweep, never per particle).
///
/// The contract: before_stream() takes the particles it will move itself out
/// of the ballistic pass by setting their velocities to 0 in the store (the
/// pass then leaves them where they are); after_stream() writes their
/// positions and velocities at the end of the step, their cells in the
/// store's cell_buffer() (as the stream records them: CellIndexer::block_cell
/// in `block`, a leaver listed in `leavers` otherwise) and calls record_cells().
class StreamHook {
 public:
  virtual ~StreamHook() = default;
  virtual void before_stream(ParticleStore& store, const StreamContext& ctx) = 0;
  virtual void after_stream(ParticleStore& store, const StreamContext& ctx, StreamStats& stats) = 0;
  /// \brief The cut cells the collision sweep of this step must respect
  /// (valid until the next stream), nullptr if none.
  [[nodiscard]] virtual const CutCells* cut_cells() const { return nullptr; }
};

}  // namespace fluctus::particles
