/// \file collision_model.hpp
/// \brief Collision models of the particle fluid, chosen by name from a small registry.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/particle_store.hpp"

namespace fluctus::io {
class H5File;
}

namespace fluctus::particles {

class ParticleDomain;

/// \brief Gas and method parameters shared by the collision models (reduced units by default).
struct DsmcParams {
  double mass = 1.0;      ///< particle mass m (mass units)
  double diameter = 1.0;  ///< hard-sphere diameter d (length units)
  double n_eff = 1.0;     ///< N_ef: molecules represented by one simulation particle
  /// \brief Initial v_r,max of every cell (length/time units). Bird's choice is a
  /// few times the thermal speed; too small is corrected on the fly (the cell's
  /// v_r,max is raised when a candidate pair exceeds it), too large only costs time.
  double vr_max_init = 5.0;
  /// \brief Multiplies the NTC candidate count (so the collision rate) of every
  /// cell. 1 is DSMC; anything else is a deliberately broken variant for the
  /// tests that must show they fail (e.g. 0.8 raises the viscosity by 1/0.8).
  double collision_rate_scale = 1.0;
  /// \brief χ of the grid-free models ("idsmc", "shsd"; docs/theory.md §P3.2,
  /// docs/theory.md "Grid-free particle fluids"): the pair collision rate in
  /// units of the hard-sphere one. There `diameter` is the collision diameter D:
  /// idsmc collides a pair closer than D at rate (3χ/(4D)) v_r (the dilute
  /// collision frequency is χ n π D² ⟨v_r⟩); shsd an approaching pair closer
  /// than D at rate (3χ/D) v_n (pseudo-potential βU(r) = 3χ (1 − r/D)).
  double chi = 1.0;
};

class CellVirial;

/// \brief The collisional momentum transfer ("collision virial") of pair
/// collisions: W_ab = Σ_collisions Δp_i,a r_ij,b, with Δp_i the momentum
/// particle i gained and r_ij = x_i − x_j (minimum image). Its time average
/// gives the non-ideal pressure tensor P_ab = (Σ m v_a v_b)/V + W_ab/(V Δt)
/// and the scalar pressure P = n k_B T + tr W/(3 V Δt) (docs/theory.md).
struct CollisionVirial {
  std::array<double, 9> w{};  ///< W_ab, row-major (index 3a + b) (momentum × length units)
  double time = 0.0;          ///< Σ Δt of the sweeps added (time units)
  std::uint64_t sweeps = 0;   ///< sweeps added

  [[nodiscard]] double trace() const { return w[0] + w[4] + w[8]; }
  /// \brief The collisional pressure tr W/(3 V Σ Δt) (pressure units); 0 before any sweep.
  [[nodiscard]] double pressure(double volume) const {
    return time > 0.0 ? trace() / (3.0 * volume * time) : 0.0;
  }
  /// \brief Accumulates another sweep (or total).
  void add(const CollisionVirial& o) {
    for (std::size_t a = 0; a < 9; ++a) w[a] += o.w[a];
    time += o.time;
    sweeps += o.sweeps;
  }
};

/// \brief The virial of the whole domain: W summed over the ranks of `comm`
/// (each rank records the pairs of the blocks it owns), time and sweeps as on
/// one rank. Collective. Equal to the one-rank W up to the order of the sum.
[[nodiscard]] CollisionVirial sum_over_ranks(const CollisionVirial& local, const core::Comm& comm);

/// \brief What one collision sweep did (counts on this rank).
struct CollisionStats {
  std::uint64_t candidates = 0;  ///< pairs tested
  std::uint64_t collisions = 0;  ///< pairs accepted (each changes two particles)
};

/// \brief Cells cut by structures (docs/theory.md "Cut cells"): the NTC
/// sweep's candidate count of a cell uses its free volume, and a cell split
/// by a plane pairs the particles of each side only, with that side's volume.
struct CutCells {
  /// \brief Per local cell V_c / V_free (1 in whole cells; 0 in cells with no
  /// free volume, which hold no particles); nullptr: every cell whole.
  const double* volume_scale = nullptr;
  /// \brief A local cell split by the plane x = plane_x: its particles with
  /// x < plane_x collide among themselves in V_c / scale_lo, the others in V_c / scale_hi.
  struct Split {
    std::uint32_t cell = 0;
    double plane_x = 0.0;   ///< (length units)
    double scale_lo = 1.0;  ///< V_c / V_lo
    double scale_hi = 1.0;  ///< V_c / V_hi
  };
  const Split* splits = nullptr;
  std::size_t num_splits = 0;
};

/// \brief Everything a collision sweep reads besides the particles.
struct CollisionContext {
  const core::Grid& cells;  ///< the particle cells (the store is sorted on them)
  const core::Rng& rng;
  std::uint32_t step;       ///< time-step number (keys the random numbers)
  double dt;                ///< time step (time units)
  /// \brief Global index of local cell (0, 0, 0) and the global cell counts,
  /// so that random numbers are keyed by GLOBAL cell ids on any rank count.
  /// Default (global_cells all 0): `cells` is the whole grid.
  std::array<int, 3> global_lo{0, 0, 0};
  std::array<int, 3> global_cells{0, 0, 0};
  /// \brief Directions whose two domain faces are periodic (Dsmc sets them from
  /// its DomainBoundaries): the grid-free models pair particles across them by
  /// the minimum image; the cell-based "dsmc" ignores them.
  std::array<bool, 3> periodic{false, false, false};
  /// \brief The decomposition when `cells` is this rank's block of it (Dsmc on a
  /// ParticleDomain), nullptr on one process: the grid-free models exchange a
  /// ghost layer of particles with the neighbour ranks (the sweep is collective).
  const ParticleDomain* domain = nullptr;
  /// \brief Cells cut by structures (nullptr: none). The grid-free models
  /// do not take them (Dsmc refuses structures with them).
  const CutCells* cuts = nullptr;

  /// \brief The global linear cell id (x fastest) of local linear cell c of `cells`.
  [[nodiscard]] std::uint64_t global_cell_id(std::size_t c) const {
    if (global_cells[0] == 0) return c;
    const auto nx = static_cast<std::size_t>(cells.cells(0)), ny = static_cast<std::size_t>(cells.cells(1));
    const std::size_t i = c % nx, j = (c / nx) % ny, k = c / (nx * ny);
    return (static_cast<std::uint64_t>(k + static_cast<std::size_t>(global_lo[2])) *
                static_cast<std::uint64_t>(global_cells[1]) +
            (j + static_cast<std::size_t>(global_lo[1]))) *
               static_cast<std::uint64_t>(global_cells[0]) +
           (i + static_cast<std::size_t>(global_lo[0]));
  }
};

/// \brief A collision model: one virtual call per sweep over all cells, never per pair.
class CollisionModel {
 public:
  virtual ~CollisionModel() = default;
  /// \brief The registry name ("dsmc", ...).
  [[nodiscard]] virtual std::string name() const = 0;
  /// \brief Collides the particles of every cell for one step of length ctx.dt.
  /// Requires store.sorted() on ctx.cells. Conserves momentum and energy per pair.
  virtual CollisionStats collide(ParticleStore& store, const CollisionContext& ctx) = 0;
  /// \brief Bytes of model state per cell (for the memory budget).
  [[nodiscard]] virtual std::size_t bytes_per_cell() const = 0;
  /// \brief Bytes of scratch the model keeps between sweeps, whatever the cell count.
  [[nodiscard]] virtual std::size_t scratch_bytes() const { return 0; }
  /// \brief The collision virial of the last sweep, nullptr if the model does not record it.
  [[nodiscard]] virtual const CollisionVirial* last_virial() const { return nullptr; }
  /// \brief The collision virial summed over every sweep so far, nullptr if not recorded.
  [[nodiscard]] virtual const CollisionVirial* virial_totals() const { return nullptr; }

  /// \brief dt_over_tau × the mean collision time τ = λ/⟨v⟩ of a uniform gas of
  /// `number_density` molecules per volume at `k_B_T` (energy units) under this
  /// model (time units): the time step a deck asks for with dt_over_tau.
  [[nodiscard]] virtual double suggested_dt(double number_density, double k_B_T, double dt_over_tau) const = 0;
  /// \brief Whether each simulation particle must be one molecule (N_ef = 1):
  /// the models that collide pairs by their real distance.
  [[nodiscard]] virtual bool one_molecule_per_particle() const { return false; }
  /// \brief Whether collide() honours CollisionContext::cuts (cells cut by
  /// structures); a stream hook with structures needs a model that does.
  [[nodiscard]] virtual bool takes_cut_cells() const { return false; }
  /// \brief Checks, before the first sweep, what the sweep needs of this rank's
  /// block of `domain` with the periodic directions `periodic` (the grid-free
  /// pair search: periodic lengths, blocks aligned with its cells).
  /// \throws Error (kConfig) naming the deck key to change
  virtual void check_geometry(const ParticleDomain& /*domain*/, const std::array<bool, 3>& /*periodic*/) const {}
  /// \brief Writes the per-cell state (e.g. v_r,max and the candidate
  /// remainders) of the model's cells, this rank's block of `domain`, under
  /// `group` of a checkpoint, keyed by global cell id so that any rank count
  /// restores it. Collective. Nothing for a model without per-cell state.
  virtual void save(io::H5File& /*file*/, const std::string& /*group*/, const ParticleDomain& /*domain*/) const {}
  /// \brief The model's cells became `cells` (a moved particle region): new
  /// local cell c takes the state of old local cell from[c], or a fresh state
  /// for from[c] = −1 (from has one entry per cell this rank holds: none when
  /// its block is empty). Nothing for a model without per-cell state.
  virtual void remap_cells(const core::Grid& /*cells*/, const std::vector<std::int64_t>& /*from*/) {}
  /// \brief Restores what save() wrote, for the cells of this rank's block of `domain`.
  /// \throws Error (kConfig) if the group holds no state of this model
  virtual void restore(const io::H5File& /*file*/, const std::string& /*group*/, const ParticleDomain& /*domain*/) {}
  /// \brief Records each sweep's collisional transfer per hydro cell into
  /// `cells` (nullptr: stop). Returns false if the model records none (the
  /// cell-based "dsmc": its pairs share a cell, docs/theory.md).
  virtual bool record_cell_virial(CellVirial* /*cells*/) { return false; }
};

/// \brief dt_over_tau × τ of a dilute gas whose pairs collide at the rate of
/// hard spheres of cross-section π σ² (`sigma2` = σ², area units): τ = λ/⟨v⟩,
/// λ = 1/(√2 π n σ²), ⟨v⟩ = sqrt(8 k_B T/(π m)) (Bird 1994 §4.1; docs/theory.md).
[[nodiscard]] double hard_sphere_time_step(double number_density, double k_B_T, double mass, double sigma2,
                                           double dt_over_tau);

/// \brief Builds collision models by name; filled explicitly at start-up
/// (register_builtin_collision_models), looked up by the name a deck gives.
class CollisionModelRegistry {
 public:
  using Factory =
      std::function<std::unique_ptr<CollisionModel>(const DsmcParams&, const core::Grid& cells)>;

  /// \brief Adds a model; throws Error if `name` is already taken.
  void add(const std::string& name, Factory factory);
  /// \brief A new model; throws Error (kConfig) naming the known models if `name` is unknown.
  [[nodiscard]] std::unique_ptr<CollisionModel> create(const std::string& name,
                                                       const DsmcParams& params,
                                                       const core::Grid& cells) const;
  [[nodiscard]] bool contains(const std::string& name) const { return factories_.count(name) != 0; }
  /// \brief Registered names, sorted.
  [[nodiscard]] std::vector<std::string> names() const;

 private:
  std::map<std::string, Factory> factories_;
};

/// \brief Registers the built-in models: "dsmc" (NtcHardSphere), "idsmc"
/// (IsotropicDsmc) and "shsd" (StochasticHardSpheres).
void register_builtin_collision_models(CollisionModelRegistry& registry);

namespace detail {
/// \brief unit_circle's core: (cos φ, sin φ) of φ = (π/4)(o + f), given the
/// octant o (0..7) and x = ψ = (π/4) f for even o, (π/4)(1 − f) for odd o.
/// F is double, or a GCC vector of doubles (the NTC sweep's AVX-512 rounds),
/// U the unsigned 64-bit integers of the same shape: only exactly rounded
/// +, −, × and bit operations, in one order, so every F gives the same doubles.
/// (__builtin_bit_cast, not std::bit_cast: a function returning a vector
/// without the AVX-512 target would change the ABI.)
template <class F, class U>
[[gnu::always_inline]] inline void unit_circle_octant(const U& o, const F& x, F& cos_phi, F& sin_phi) {
  const F x2 = x * x;
  // (−1)^k / (2k + 1)! and (−1)^k / (2k)!, by Estrin in x².
  constexpr double s3 = -1.0 / 6, s5 = 1.0 / 120, s7 = -1.0 / 5040, s9 = 1.0 / 362880, s11 = -1.0 / 39916800,
                   s13 = 1.0 / 6227020800, s15 = -1.0 / 1307674368000, s17 = 1.0 / 355687428096000;
  constexpr double c4 = 1.0 / 24, c6 = -1.0 / 720, c8 = 1.0 / 40320, c10 = -1.0 / 3628800, c12 = 1.0 / 479001600,
                   c14 = -1.0 / 87178291200, c16 = 1.0 / 20922789888000, c18 = -1.0 / 6402373705728000;
  const F x4 = x2 * x2, x8 = x4 * x4;
  const F sq = (s3 + x2 * s5) + x4 * (s7 + x2 * s9) + x8 * ((s11 + x2 * s13) + x4 * (s15 + x2 * s17));
  const F cq = (c4 + x2 * c6) + x4 * (c8 + x2 * c10) + x8 * ((c12 + x2 * c14) + x4 * (c16 + x2 * c18));
  const F sp = x + x * x2 * sq;
  const F cp = 1.0 - 0.5 * x2 + x4 * cq;
  // Quarter turns q: (cos, sin) = (c, s), (−s, c), (−c, −s), (s, −c) of
  // (c, s) = (cos ψ, ±sin ψ), the sign − for odd o.
  const U odd = o & 1u;
  const U q = ((o + 1u) >> 1) & 3u;
  const U swap = U{} - (q & 1u);  // all ones for odd q
  const U cb = __builtin_bit_cast(U, cp);
  const U sb = __builtin_bit_cast(U, sp) ^ (odd << 63);
  const U a = (cb & ~swap) | (sb & swap), b = (sb & ~swap) | (cb & swap);
  cos_phi = __builtin_bit_cast(F, a ^ ((((q + 1u) >> 1) & 1u) << 63));
  sin_phi = __builtin_bit_cast(F, b ^ ((q >> 1) << 63));
}

/// \brief unit_circle_of_word's: the octant and ψ from the word's bits (see
/// there), for the same F and U as unit_circle_octant.
template <class F, class U>
[[gnu::always_inline]] inline void unit_circle_of_bits(const U& word, F& cos_phi, F& sin_phi) {
  constexpr std::uint64_t kLow49 = (std::uint64_t{1} << 49) - 1, kTwo52 = 0x4330000000000000;  // 2^52's bits
  const U m = word >> 12;
  const U o = m >> 49;
  const U k = (m & kLow49) ^ ((U{} - (o & 1u)) & kLow49);
  // k < 2^49 becomes a double exactly by its bits under the exponent of 2^52,
  // less 2^52 (what a conversion gives; AVX-512F has none for 64-bit integers).
  const F x = ((__builtin_bit_cast(F, k | kTwo52) - 0x1p52) + 0.5) * (0.25 * std::numbers::pi * 0x1p-49);
  unit_circle_octant(o, x, cos_phi, sin_phi);
}
}  // namespace detail

/// \brief (cos φ, sin φ) of φ = 2π u, u in [0, 1). The octant of u is split
/// off exactly (8u − ⌊8u⌋ and 1 minus it are exact), leaving ψ in [0, π/4],
/// and the octant's quarter turns and reflection are applied exactly, by
/// swapping and negating (bit operations: the octant is a coin toss per
/// collision, and a branch on it mispredicted most of the time). sin ψ and
/// cos ψ are their Taylor polynomials to ψ^17 and ψ^18 (truncation below 10^-19
/// on [0, π/4], so within an ulp or two of libm after rounding), written out
/// because a call of libm's sincos in the NTC loop cost more than the
/// polynomials (its call spills every live register of the loop), and no
/// library the project depends on has an inline one. They are evaluated by
/// Estrin's scheme (pairs of terms, combined by x⁴ and x⁸): a chain of five
/// multiply-adds where Horner's rule had nine, and the scattering's latency
/// is what a collision waits on (NTC collide −0.9 ns per particle-step at
/// 10^6, the same worst error as Horner).
inline std::array<double, 2> unit_circle(double u) {
  const double w = 8.0 * u;
  const int o = std::min(static_cast<int>(w), 7);
  const double f = w - o;
  // φ = (π/4)(o + f): even o, a quarter turn o/2 plus ψ = (π/4) f; odd o,
  // (o + 1)/2 quarter turns minus ψ = (π/4)(1 − f).
  std::array<double, 2> cs{};
  detail::unit_circle_octant(static_cast<std::uint64_t>(o),
                             0.25 * std::numbers::pi * ((static_cast<unsigned>(o) & 1u) != 0 ? 1.0 - f : f), cs[0],
                             cs[1]);
  return cs;
}

/// \brief unit_circle(u) of u = (⌊word / 2^12⌋ + 1/2) 2^-52, the open uniform
/// of a 64-bit random word (Rng's), bit for bit: the octant is the word's top
/// three bits and f = (k + 1/2) 2^-49 of the next 49 (k), so 1 − f is k's
/// complement, and (π/4) f one rounding of the same product. For the NTC
/// loop, where the conversions to and from doubles were a third of the chain
/// ahead of the polynomials.
inline std::array<double, 2> unit_circle_of_word(std::uint64_t word) {
  std::array<double, 2> cs{};
  detail::unit_circle_of_bits(word, cs[0], cs[1]);
  return cs;
}

/// \brief Gives a pair of equal-mass particles a new relative velocity of the same
/// magnitude along the direction (cos θ, φ = 2π u_φ) — isotropic when cos θ is
/// uniform on [-1, 1] and u_φ on [0, 1) — keeping the centre-of-mass velocity:
/// momentum and energy are conserved up to round-off (Bird 1994 §2.4).
/// \param v1,v2 the two velocities (length/time units), overwritten
/// \param phi (cos φ, sin φ) of the azimuth, unit_circle(u_φ)
inline void scatter_isotropic(double* v1, double* v2, double cos_theta, const std::array<double, 2>& phi) {
  const double g[3] = {v1[0] - v2[0], v1[1] - v2[1], v1[2] - v2[2]};
  const double g_mag = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  const double s2 = 1.0 - cos_theta * cos_theta;  // >= 0 for |cos θ| <= 1; the guard is for round-off
  const double sin_theta = std::sqrt(s2 > 0.0 ? s2 : 0.0);
  const auto [cos_phi, sin_phi] = phi;
  const double h[3] = {g_mag * sin_theta * cos_phi, g_mag * sin_theta * sin_phi, g_mag * cos_theta};
  for (int d = 0; d < 3; ++d) {
    const double cm = 0.5 * (v1[d] + v2[d]);
    v1[d] = cm + 0.5 * h[d];
    v2[d] = cm - 0.5 * h[d];
  }
}

/// \brief scatter_isotropic with the azimuth φ = 2π u_φ.
inline void scatter_isotropic(double* v1, double* v2, double cos_theta, double u_phi) {
  scatter_isotropic(v1, v2, cos_theta, unit_circle(u_phi));
}

}  // namespace fluctus::particles
