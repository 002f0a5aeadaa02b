/// \file reservoir.cpp
/// \brief The reservoir shell of a particle patch and its Chapman–Enskog filler.
#include "fluctus/coupling/reservoir.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"
#include "fluctus/core/poisson.hpp"
#include "fluctus/llns/collocated_rk3.hpp"

namespace fluctus::coupling {

namespace {

constexpr core::RngPurpose kPurpose = core::RngPurpose::kReservoir;
// Stages of kReservoir; FaceSource uses 0..2, so the two never share a stream.
constexpr std::uint32_t kStageCount = 16, kStagePlace = 17, kStageVelocity = 18;  // 18 and 19

std::string cell_name(const std::array<int, 3>& g) {
  return "hydro cell (" + std::to_string(g[0]) + ", " + std::to_string(g[1]) + ", " + std::to_string(g[2]) + ")";
}

// (ρ, u, k_B T, c) of the state (1 − θ) U0 + θ U1 at local cell (i, j, k).
struct Primitive {
  double rho, kT, c;
  std::array<double, 3> u;
};

Primitive primitive(const core::Field& U0, const core::Field& U1, double theta, int i, int j, int k, double mass,
                    bool concentration) {
  const auto at = [&](int comp) { return (1.0 - theta) * U0(comp, i, j, k) + theta * U1(comp, i, j, k); };
  Primitive p{};
  p.rho = at(llns::kRho);
  const double inv = 1.0 / p.rho;
  p.u = {at(llns::kJx) * inv, at(llns::kJy) * inv, at(llns::kJz) * inv};
  const double u2 = p.u[0] * p.u[0] + p.u[1] * p.u[1] + p.u[2] * p.u[2];
  p.kT = (2.0 / 3.0) * mass * (at(llns::kEnergy) * inv - 0.5 * u2);
  p.c = concentration ? at(llns::kRhoC) * inv : 0.0;
  return p;
}

}  // namespace

Reservoir::Reservoir(const core::Grid& hydro, const core::Box& local, std::array<bool, 3> periodic,
                     const ReservoirParams& params)
    : hydro_(hydro), local_(local), periodic_(periodic), params_(params), grown_(params.patch) {
  const core::Box& P = params.patch;
  if (params.width < 1) throw Error(ErrorKind::kConfig, "hybrid.reservoir_width", "must be >= 1");
  if (!(params.mass > 0.0) || !(params.n_eff > 0.0))
    throw Error(ErrorKind::kConfig, "hybrid", "the particle mass and N_ef must be positive");
  for (int d = 0; d < 3; ++d) {
    const int N = hydro.cells(d);
    if (P.n[d] < 1 || P.lo[d] < 0 || P.lo[d] + P.n[d] > N)
      throw Error(ErrorKind::kConfig, "hybrid.patch_lo",
                  std::string("the patch leaves the grid along ") + "xyz"[d] + ": cells [" + std::to_string(P.lo[d]) +
                      ", " + std::to_string(P.lo[d] + P.n[d]) + ") of " + std::to_string(N));
    // A direction the patch spans has no shell along it (inactive, or the patch fills it).
    if (P.n[d] == N) continue;
    grown_.lo[d] -= params.width;
    grown_.n[d] += 2 * params.width;
    if (periodic[d] && grown_.n[d] > N)
      throw Error(ErrorKind::kConfig, "hybrid.reservoir_width",
                  std::string("along the periodic ") + "xyz"[d] + " the patch (" + std::to_string(P.n[d]) +
                      " cells) and its reservoir (2 x " + std::to_string(params.width) + ") need " +
                      std::to_string(grown_.n[d]) + " of the " + std::to_string(N) + " cells: the shell would wrap onto itself");
  }
  const auto volume = static_cast<std::uint64_t>(grown_.count());
  const int bbits = std::bit_width(volume - 1);
  kbits_ = 30 - bbits;
  if (kbits_ < 10)
    throw Error(ErrorKind::kConfig, "hybrid.patch_n",
                "the patch and its reservoir span " + std::to_string(volume) +
                    " hydro cells: the reservoir particle ids have room for 2^20 at most");
  for (int k = grown_.lo[2]; k < grown_.lo[2] + grown_.n[2]; ++k)
    for (int j = grown_.lo[1]; j < grown_.lo[1] + grown_.n[1]; ++j)
      for (int i = grown_.lo[0]; i < grown_.lo[0] + grown_.n[0]; ++i) {
        const std::uint64_t b = static_cast<std::uint64_t>(
            ((k - grown_.lo[2]) * static_cast<std::int64_t>(grown_.n[1]) + (j - grown_.lo[1])) * grown_.n[0] +
            (i - grown_.lo[0]));
        std::array<int, 3> g{i, j, k};
        bool inside = true;
        for (int d = 0; d < 3; ++d) {
          const int N = hydro.cells(d);
          if (g[d] >= 0 && g[d] < N) continue;
          if (!periodic[d]) inside = false;  // clipped at a wall or open face
          g[d] = (g[d] % N + N) % N;
        }
        if (!inside || !local.contains(g[0], g[1], g[2])) continue;
        if (P.contains(i, j, k)) {
          patch_cells_.push_back(g);
          patch_keys_.push_back(b);
        } else {
          cells_.push_back(g);
          cell_keys_.push_back(b);
        }
      }
}

CellGas Reservoir::cell_gas(const std::array<int, 3>& g, double theta, const core::Field& U0, const core::Field& U1,
                            const core::Field& G0, const core::Field& G1) const {
  const int i = g[0] - local_.lo[0], j = g[1] - local_.lo[1], k = g[2] - local_.lo[2];
  const Primitive p = primitive(U0, U1, theta, i, j, k, params_.mass, params_.concentration);
  if (!(p.rho > 0.0) || !(p.kT > 0.0))
    throw Error(ErrorKind::kNumerical, cell_name(g),
                "reservoir state with density " + std::to_string(p.rho) + " and k_B T " + std::to_string(p.kT));
  CellGas gas;
  gas.n = p.rho / params_.mass;
  gas.k_B_T = p.kT;
  gas.velocity = p.u;
  gas.concentration = std::clamp(p.c, 0.0, 1.0);
  if (params_.chapman_enskog) {
    for (int d = 0; d < 3; ++d) {
      if (!hydro_.active(d)) continue;
      std::array<int, 3> lo{i, j, k}, hi{i, j, k};
      --lo[static_cast<std::size_t>(d)];
      ++hi[static_cast<std::size_t>(d)];
      const Primitive a = primitive(G0, G1, theta, lo[0], lo[1], lo[2], params_.mass, false);
      const Primitive b = primitive(G0, G1, theta, hi[0], hi[1], hi[2], params_.mass, false);
      const double inv2dx = 0.5 / hydro_.dx(d);
      for (std::size_t c = 0; c < 3; ++c) gas.grad_u[c][static_cast<std::size_t>(d)] = (b.u[c] - a.u[c]) * inv2dx;
      gas.grad_kT[static_cast<std::size_t>(d)] = (b.kT - a.kT) * inv2dx;
    }
  }
  return gas;
}

std::size_t Reservoir::fill_cell(particles::ParticleStore& store, const std::array<int, 3>& g, std::uint64_t b,
                                 const CellGas& gas, std::uint32_t s, const core::Rng& rng) const {
  const double T = gas.k_B_T;
  const particles::ChapmanEnskogState ce =
      particles::chapman_enskog_state(gas.n, T, params_.mass, params_.transport.eta(T), params_.transport.kappa(T),
                                      gas.velocity, gas.grad_u, gas.grad_kT);
  const particles::ChapmanEnskogSampler sampler(ce, params_.mass, params_.bound_factor);
  const double mean = gas.n * hydro_.cell_volume() / params_.n_eff;
  const std::uint64_t cell_key = static_cast<std::uint64_t>(hydro_.cell_id(g[0], g[1], g[2]));
  const std::uint64_t count = core::poisson(rng, kPurpose, cell_key, s, kStageCount, mean);
  if (count > max_count())
    throw Error(ErrorKind::kRuntime, cell_name(g),
                std::to_string(count) + " reservoir particles in one substep: the ids have room for " +
                    std::to_string(max_count()) + " (use fewer particles per cell or a smaller patch)");
  std::array<double, 3> lo{}, hi{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    lo[u] = hydro_.origin(d) + g[u] * hydro_.dx(d);
    hi[u] = hydro_.origin(d) + (g[u] + 1) * hydro_.dx(d);
  }
  store.reserve(store.size() + count);
  for (std::uint64_t q = 0; q < count; ++q) {
    const std::uint64_t id = particle_id(s, b, q);
    std::array<double, 3> x{};
    for (std::uint32_t d = 0; d < 3; ++d) {
      const double r = rng.uniform(kPurpose, id, s, kStagePlace, d);
      x[d] = std::min(lo[d] + (hi[d] - lo[d]) * r, std::nextafter(hi[d], lo[d]));
    }
    const auto species = static_cast<std::uint8_t>(
        params_.concentration && rng.uniform(kPurpose, id, s, kStagePlace, 3) < gas.concentration ? 1 : 0);
    store.add(x, sampler.sample(rng, kPurpose, id, s, kStageVelocity), id, species);
  }
  return count;
}

std::size_t Reservoir::fill(particles::ParticleStore& store, const core::Field& U0, const core::Field& U1,
                            const core::Field& G0, const core::Field& G1, int substep, int num_substeps,
                            std::uint32_t global_substep, const core::Rng& rng) const {
  if (num_substeps < 1 || substep < 0 || substep >= num_substeps)
    throw Error(ErrorKind::kRuntime, "coupling.reservoir",
                "substep " + std::to_string(substep) + " of " + std::to_string(num_substeps));
  if (global_substep == 0xffffffffu)
    throw Error(ErrorKind::kRuntime, "coupling.reservoir", "the run has used all 2^32 - 1 particle substeps");
  const double theta = (substep + 0.5) / num_substeps;
  std::size_t added = 0;
  for (std::size_t c = 0; c < cells_.size(); ++c)
    added += fill_cell(store, cells_[c], cell_keys_[c], cell_gas(cells_[c], theta, U0, U1, G0, G1),
                       global_substep + 1, rng);
  return added;
}

std::size_t Reservoir::fill_patch(particles::ParticleStore& store, const core::Field& U, const core::Field& G,
                                  const core::Rng& rng) const {
  std::size_t added = 0;
  for (std::size_t c = 0; c < patch_cells_.size(); ++c)
    added += fill_cell(store, patch_cells_[c], patch_keys_[c], cell_gas(patch_cells_[c], 0.0, U, U, G, G), 0, rng);
  return added;
}

}  // namespace fluctus::coupling
