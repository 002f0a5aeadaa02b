/// \file face_source.hpp
/// \brief Particles injected through a domain face with the one-sided flux of a
/// Maxwellian or Chapman–Enskog gas (docs/theory.md §P3.3, §3.4).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "fluctus/core/face_set.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/chapman_enskog.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::particles {

/// \brief What a gas outside a face sends in per unit area and time.
struct HalfRangeFlux {
  double number = 0.0;                      ///< molecules (1/(length² time))
  std::array<double, 3> momentum{0, 0, 0};  ///< Σ m v, lab components (momentum/(length² time))
  double energy = 0.0;                      ///< Σ m v²/2 (energy/(length² time))
};

/// \brief The exact one-sided flux into the domain through face `side` (0: the
/// low face, molecules enter moving +axis; 1: the high face, moving −axis) of
/// a Maxwellian gas of number density n, temperature k_B T and velocity u.
/// With β = sqrt(2 k_B T/m), s = u_in/β (u_in the inward component of u) and
/// W_k = ∫_{−s}^∞ (s + C) C^k e^{−C²} dC: number n β W_0/√π, inward momentum
/// m n β² (s W_0 + W_1)/√π, tangential momentum m u_t × number, energy
/// (m/2) n β/√π [β² (s² W_0 + 2 s W_1 + W_2) + (|u_t|² + β²) W_0].
[[nodiscard]] HalfRangeFlux maxwellian_influx(double n, double k_B_T, double mass,
                                              const std::array<double, 3>& u, int axis, int side);

/// \brief The one-sided number flux into the domain of the Chapman–Enskog gas
/// f_M Γ: the Maxwellian's times the mean of Γ over the flux-weighted
/// Maxwellian, 1 + q_in ((2/5) M_3 − (3/5) M_1) − τ_nn M_2 − (tr τ − τ_nn)/2,
/// M_k = W_k/W_0 (q_in the inward component of q, τ_nn the normal-normal one).
[[nodiscard]] double chapman_enskog_influx_number(double n, double mass,
                                                  const ChapmanEnskogState& state, int axis,
                                                  int side);

/// \brief A source on (part of) one domain face.
struct FaceSourceParams {
  /// \brief The faces the gas enters through: one rectangle of faces of the
  /// particle cells (core::FaceSet::plane or rect) on plane 0 of its axis (the
  /// low domain face: molecules enter moving +axis) or plane cells(axis) (the
  /// high one: moving −axis).
  core::FaceSet faces;
  double number_density = 0.0;  ///< n of the gas outside (molecules per volume)
  /// \brief The gas outside: k_B T, u and, for a Chapman–Enskog source, q and τ
  /// (all zero: a Maxwellian).
  ChapmanEnskogState gas;
  /// \brief Keys the source's random numbers (unique per source, e.g. a global
  /// face id; < 2^40).
  std::uint64_t key = 0;
  /// \brief true: v_n from the flux-weighted distribution (correct). false:
  /// from the Maxwellian restricted to v_n > 0 — wrong, for the broken-variant test only.
  bool flux_weighted = true;

  /// \brief The whole face `side` of `axis` of the box of `cells`.
  [[nodiscard]] static FaceSourceParams whole_face(const core::Grid& cells, int axis, int side);
};

/// \brief Injects simulation particles (each standing for N_ef molecules)
/// through a face during a step of length Δt, to be called after stream() and
/// before the sort:
/// - count: Poisson with mean Φ_N A Δt / N_ef (Φ_N the one-sided number flux
///   of maxwellian_influx or chapman_enskog_influx_number, A the rectangle's area);
/// - velocity: v_n from the flux-weighted density ∝ v_n f (an exact
///   rejection sampler in x = v_n/β: Rayleigh proposal for s ≤ 0, the
///   (s + |y|) e^{−y²} envelope for s > 0), tangential components Maxwellian,
///   and for a Chapman–Enskog gas the whole C accepted with probability Γ(C)/A
///   (so the injected velocities are ∝ v_n f_M Γ);
/// - position: uniform on the rectangle, then the particle flies the remainder
///   U Δt of the step (U uniform: it crossed at a uniform time) with
///   stream_partial, walls and open faces included.
/// Random numbers: (RngPurpose::kReservoir, key, step) stage 0 for the count;
/// particle k of the step uses stream id key·2^24 + k, uniforms in stage 1,
/// normals in stage 2, indices counted up as the rejection loops need them.
class FaceSource {
 public:
  /// \param cells the particle cells (the box the face belongs to)
  FaceSource(const core::Grid& cells, const FaceSourceParams& params, const DsmcParams& gas);

  [[nodiscard]] const FaceSourceParams& params() const { return params_; }
  /// \brief The face normal (0..2) and side (0: the low face, 1: the high face).
  [[nodiscard]] int axis() const { return axis_; }
  [[nodiscard]] int side() const { return side_; }
  /// \brief Mean simulation particles injected per step of length dt.
  [[nodiscard]] double mean_count(double dt) const { return rate_ * dt; }
  /// \brief The one-sided flux of the source's gas (per unit area and time, physical).
  [[nodiscard]] const HalfRangeFlux& maxwellian_flux() const { return maxwellian_; }

  /// \brief Injects one step's particles, ids next_id, next_id + 1, ...
  /// (next_id is advanced), counts each entry on `tally` (if not null) and flies
  /// them the rest of the step under `bc`. Returns the number injected (some
  /// may have left again through an open face within the step).
  /// \throws Error (kConfig) if the source's face is periodic under `bc`.
  std::size_t inject(ParticleStore& store, double dt, std::uint32_t step, std::uint64_t& next_id,
                     const core::Rng& rng, const DomainBoundaries& bc, FaceTally* tally) const;

 private:
  core::Grid cells_;
  FaceSourceParams params_;
  int axis_ = 0, side_ = 0;
  /// The rectangle along the two other axes in increasing order (axis 0: y, z;
  /// 1: x, z; 2: x, y), [lo, hi) (length units).
  std::array<double, 2> lo_{0, 0}, hi_{0, 0};
  DsmcParams gas_;
  ChapmanEnskogSampler ce_;
  bool maxwellian_only_;
  HalfRangeFlux maxwellian_;
  double rate_;  // simulation particles per unit time
  mutable std::vector<double> times_;  // inject's flight times: scratch kept between calls
};

}  // namespace fluctus::particles
