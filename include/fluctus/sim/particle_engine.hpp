/// \file particle_engine.hpp
/// \brief The particle fluid of a deck as one object: the DSMC engine on its
/// domain, its sampling onto the hydro cells, the running averages and their
/// checkpoint, for the `[particles]` component and for a component that steps
/// the same particles several times per step of its own (the hybrid).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/log.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/core/timers.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "fluctus/particles/stress_sampler.hpp"
#include "fluctus/sim/component.hpp"
#include "fluctus/sim/particles_deck.hpp"

namespace fluctus::io {
class H5File;
}

namespace fluctus::sim {

/// \brief particles::Dsmc on a particles::ParticleDomain built from
/// ParticlesParams, with the initial gas, its sampling onto this rank's hydro
/// cells (instantaneous ρ, jx, jy, jz, E, ρ₁ and running sums) and the
/// save/restore of all of it.
///
/// It keeps no clock of its own: advance() takes the number that keys the
/// step's random numbers (particle_step_key), so a caller that runs K
/// substeps per step of its own gives each a key of its own.
class ParticleEngine {
 public:
  /// \param phase_prefix names of the timer phases: prefix + ".stream", ".sort", ".collide"
  /// \param seed the particles' random-number key (ParticlesParams::seed, or the run's)
  /// \throws Error (kConfig) from the collision model (unknown name, bad parameters or geometry)
  ParticleEngine(const core::Decomposition& decomposition, core::Timers& timers, const ParticlesParams& params,
                 const particles::DomainBoundaries& bc, std::uint32_t seed,
                 const std::string& phase_prefix = "particles");

  /// \brief One particle step of length dt (time units): stream, sort (with
  /// migration), collide, each timed; its random numbers keyed by `key`.
  /// Collective.
  void advance(std::uint64_t key, double dt);
  /// \brief Moves the particle region by whole hydro cells (particles::Dsmc::shift_region);
  /// returns the particles removed on this rank. Collective.
  std::size_t shift_region(const std::array<int, 3>& hydro_cells);
  /// \brief advance() with `after_stream` called between the stream and the
  /// sort (once per step, on every rank): where the hybrid counts the crossings
  /// of its patch boundary before the particles are reordered or migrated.
  void advance(std::uint64_t key, double dt, const std::function<void()>& after_stream);
  /// \brief Adds the current state's sample to the running sums (one more sample).
  void accumulate();

  /// \brief The instantaneous sampled fields (ρ, jx, jy, jz, E, ρ₁) of the
  /// current state on this rank's hydro cells (sampled once per state).
  [[nodiscard]] const core::Field& sampled() const;
  /// \brief The running averages (sums / samples; zero before any sample).
  [[nodiscard]] core::Field averages() const;
  [[nodiscard]] std::int64_t samples() const { return samples_; }
  /// \brief The mean flux through the low tally_axis face of each hydro cell of
  /// this rank per unit area and time since the start (physical: mass, momentum
  /// x, y, z, energy), nullptr without ParticlesParams::tally_axis.
  [[nodiscard]] const core::Field* tally_fluxes() const;
  /// \brief The stress, heat flux and pressure sampler (ParticlesParams::sample_stress), nullptr if off.
  [[nodiscard]] const particles::StressSampler* stress() const { return stress_.get(); }

  /// \brief Global totals: particle count, mass, momentum, kinetic energy,
  /// species-1 mass and collisions, appended as ("<prefix>.count", ...) (collective).
  void observables(const std::string& prefix, std::vector<std::pair<std::string, double>>& out) const;
  /// \brief A NaN or inf velocity or position, if any (local).
  [[nodiscard]] std::optional<Fault> check(std::int64_t step) const;
  /// \brief dt_over_tau × the mean collision time of the initial gas at its
  /// densest, hottest end (the collision model's, hard spheres without one).
  [[nodiscard]] double suggested_dt() const;

  /// \brief Writes the particles, the collision totals, the model's per-cell
  /// state, the running sums and `samples` under `group` (collective).
  void save(io::H5File& file, const std::string& group) const;
  /// \brief Restores what save() wrote, on any rank count (collective).
  void restore(const io::H5File& file, const std::string& group);
  /// \brief Writes every particle (x, v, id, species) as gathered datasets under
  /// `group`, in rank order (collective).
  void write_particles(io::H5File& file, const std::string& group) const;

  [[nodiscard]] const particles::Dsmc& dsmc() const { return *dsmc_; }
  [[nodiscard]] particles::Dsmc& dsmc() { return *dsmc_; }
  /// \brief The engine's domain (its region moves with shift_region).
  [[nodiscard]] const particles::ParticleDomain& domain() const { return *dsmc_->domain(); }
  [[nodiscard]] const ParticlesParams& params() const { return params_; }

 private:
  void sample_now() const;

  const core::Decomposition* dec_;
  core::Timers* timers_;
  std::array<std::size_t, 3> phases_;  ///< stream, sort (incl. migration), collide
  ParticlesParams params_;
  particles::ParticleDomain domain_;  ///< at construction (the engine's own: dsmc_->domain())
  core::Rng rng_;
  std::unique_ptr<particles::Dsmc> dsmc_;
  mutable core::Field now_;          ///< instantaneous sample (hydro cells)
  mutable bool now_valid_ = false;   ///< now_ is the current state's
  core::Field sum_;                  ///< Σ samples (hydro cells)
  std::unique_ptr<particles::StressSampler> stress_;  ///< with sample_stress
  bool collisional_ = false;         ///< the model records its collisional transfer per cell
  std::unique_ptr<particles::FaceTally> tally_;  ///< with tally_axis: every face of the axis, global hydro grid
  core::FaceSet tally_faces_;
  std::vector<double> tally_sum_;    ///< Σ over steps of the faces' tallies (summed over ranks), 5 per face
  double tally_time_ = 0.0;          ///< Σ dt of the tallied steps
  mutable core::Field tally_out_;    ///< tally_fluxes()
  std::int64_t samples_ = 0;
};

/// \brief The number that keys the random numbers of particle substep
/// `substep` (0 .. substeps − 1) of step `step`: step × substeps + substep, so
/// every (step, substep) has its own, and substeps = 1 keys by the step itself.
/// \throws Error (kRuntime) past 2^32 − 1 (the random numbers take it as 32 bits)
[[nodiscard]] std::uint64_t particle_step_key(std::int64_t step, int substep, int substeps);

/// \brief Fails the deck at `key` (the key that sets `substeps`) if
/// run.steps × substeps particle steps would exceed 2^32 keys.
void check_particle_step_keys(const core::Config& config, int substeps, const std::string& key);

}  // namespace fluctus::sim
