/// \file structure_set.hpp
/// \brief The structures of a run, moved and collided with the particles within each DSMC step.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fluctus/core/grid.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/particle_store.hpp"
#include "fluctus/particles/stream_hook.hpp"
#include "fluctus/structures/bead.hpp"
#include "fluctus/structures/piston.hpp"

namespace fluctus::structures {

/// \brief Counts of the event handling since construction (this rank; the
/// events are the same on every rank).
struct EventStats {
  std::uint64_t steps = 0;
  std::uint64_t candidates = 0;  ///< particles moved event by event (summed over steps)
  std::uint64_t collisions = 0;  ///< particle-structure collisions
  std::uint64_t events = 0;      ///< events of every kind (collisions, face hits and wraps, structure events)
  std::uint64_t redos = 0;       ///< steps whose events were redone with a larger speed bound
};

/// \brief Beads and pistons in a DSMC box (docs/theory.md "Suspended
/// structures"), as a stream hook of particles::Dsmc (set_stream_hook).
///
/// Within each step of length Δt the structures and the candidates — the
/// particles that can reach a structure, or a diffuse wall, within the step —
/// move ballistically and their events (particle-structure collisions, face
/// hits and wraps, structure-structure and structure-wall collisions) are
/// processed in time order, every velocity changing at its event; everyone
/// else takes the ordinary ballistic pass. A particle is a candidate if
/// |r| − a ≤ (|v| + V_b) Δt for a bead (r the minimum image of x − X) or
/// |x − X| ≤ (|v_x| + V_b) Δt for a piston, V_b a bound on the structures'
/// speeds during the step; after the events the bound is checked, and the
/// step's events are redone from the start with twice the bound if a
/// structure was faster. Particles that are not candidates keep their speed
/// and cannot reach a structure, so the step is exact.
///
/// Many ranks: the structures are replicated; the candidates of all ranks are
/// gathered, ordered by particle id, and every rank processes the same events
/// (so the structures stay identical) and writes back its own particles. The
/// run is bitwise the same on any rank count.
///
/// After each step the cells cut by a bead carry their free volume, and the
/// cells cut by a piston are split at its plane (cut_cells()).
class StructureSet final : public particles::StreamHook {
 public:
  StructureSet(std::vector<Bead> beads, std::vector<Piston> pistons);

  /// \brief Throws Error (kConfig, `where` e.g. "structures[0]") for a bead
  /// larger than the box or overlapping its periodic image or a wall, a
  /// piston outside the box or on a periodic x, overlapping structures,
  /// non-positive radius or mass.
  void validate(const core::Grid& box, const particles::DomainBoundaries& bc) const;

  [[nodiscard]] const std::vector<Bead>& beads() const { return beads_; }
  [[nodiscard]] const std::vector<Piston>& pistons() const { return pistons_; }
  /// \brief For restarts and tests.
  [[nodiscard]] std::vector<Bead>& beads() { return beads_; }
  [[nodiscard]] std::vector<Piston>& pistons() { return pistons_; }
  [[nodiscard]] const EventStats& event_stats() const { return stats_; }
  /// \brief Multiplies every particle-structure impulse (1: the elastic
  /// rule). Anything else is a deliberately broken variant for the tests.
  void set_impulse_scale(double s) { impulse_scale_ = s; }

  /// \brief Removes the particles inside a bead, and moves a particle lying
  /// exactly on a piston's plane just off it (so every particle has a side).
  /// Returns the particles removed. A pure function of each particle.
  std::size_t exclude(particles::ParticleStore& store, const core::Grid& box) const;
  /// \brief Particles of `store` inside a bead (|r| < a) or on a piston's plane.
  [[nodiscard]] std::size_t count_excluded(const particles::ParticleStore& store, const core::Grid& box) const;
  /// \brief The piston sides: per particle −1 (x < X) or +1 (x > X) for piston k.
  [[nodiscard]] static int side_of(double x, const Piston& p) { return x < p.position ? -1 : 1; }

  /// \brief Σ of the structures' momenta and kinetic energies.
  [[nodiscard]] std::array<double, 4> momentum_energy() const;

  void before_stream(particles::ParticleStore& store, const particles::StreamContext& ctx) override;
  void after_stream(particles::ParticleStore& store, const particles::StreamContext& ctx,
                    particles::StreamStats& stats) override;
  [[nodiscard]] const particles::CutCells* cut_cells() const override { return &cuts_; }

  /// \brief The free volume fraction of box [lo, hi] outside a sphere of
  /// radius a at c (c the image nearest the box): exact along x, a 16 × 16
  /// midpoint rule across (deterministic).
  [[nodiscard]] static double free_fraction(const std::array<double, 3>& lo, const std::array<double, 3>& hi,
                                            const std::array<double, 3>& c, double a);

 private:
  // The candidates of a step, gathered over ranks in id order.
  struct Candidates {
    std::array<std::vector<double>, 3> x, v;
    std::vector<std::uint64_t> id;
    std::vector<int> owner;             // rank
    std::vector<std::uint32_t> slot;    // store slot on the owner
    std::vector<std::uint32_t> hits;    // diffuse-wall hits this step
    std::vector<std::int8_t> side;      // per candidate × piston
    void clear();
    [[nodiscard]] std::size_t size() const { return id.size(); }
  };
  // This rank's candidates for speed bound vb (slots, ascending).
  void select(const particles::ParticleStore& store, const particles::StreamContext& ctx, double vb,
              double v_max, std::vector<std::uint32_t>& slots) const;
  // All ranks' candidates in id order from this rank's slots.
  void gather(const particles::ParticleStore& store, const particles::StreamContext& ctx,
              const std::vector<std::uint32_t>& slots, Candidates& c) const;
  // The events of the step on c and the structures (in place); false if a
  // structure exceeded speed vb. Face events of this rank's candidates go to
  // `stats` and `tally`.
  bool process(Candidates& c, const particles::StreamContext& ctx, double vb, int my_rank,
               particles::StreamStats* stats, particles::FaceTally* tally, std::uint64_t& collisions,
               std::uint64_t& events);
  void update_cuts(const particles::StreamContext& ctx);
  // Minimum image along d (a no-op on walled directions).
  [[nodiscard]] double image(double r, int d) const {
    const auto u = static_cast<std::size_t>(d);
    return periodic_[u] ? r - len_[u] * std::nearbyint(r / len_[u]) : r;
  }

  std::vector<Bead> beads_;
  std::vector<Piston> pistons_;
  EventStats stats_;
  double impulse_scale_ = 1.0;
  // Box of the last step (for minimum images).
  std::array<double, 3> lo_{}, len_{};
  std::array<bool, 3> periodic_{};
  // The step's candidates (set in before_stream, written back in after_stream).
  std::vector<std::uint32_t> slots_;
  mutable std::vector<char> cell_mask_;  // select(): the local cells to look at
  Candidates cand_;
  particles::StreamStats pending_stats_;  // this rank's face events of the step
  // Cut cells of the last step.
  std::vector<double> scale_;
  std::vector<std::uint32_t> scaled_cells_;
  std::vector<particles::CutCells::Split> splits_;
  particles::CutCells cuts_;
};

}  // namespace fluctus::structures
