/// \file isotropic_dsmc.cpp
/// \brief The I-DSMC collision sweep.
#include "fluctus/particles/isotropic_dsmc.hpp"

#include <cmath>
#include <numbers>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/particle_domain.hpp"

namespace fluctus::particles {

namespace {

// The splitmix64 finaliser: a bijection of 64-bit words with full avalanche.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// Rng's open uniform of a 64-bit word (as NtcHardSphere and Rng::uniform).
inline double open_uniform(std::uint32_t lo, std::uint32_t hi) {
  const std::uint64_t w = std::uint64_t{lo} | (std::uint64_t{hi} << 32);
  return (static_cast<double>(w >> 12) + 0.5) * 0x1p-52;
}

}  // namespace

std::uint64_t pair_stream_id(std::uint64_t a, std::uint64_t b) { return mix64(a ^ mix64(b)); }

CellList& PairListCache::get(const CollisionContext& ctx, const std::string& model) {
  if (!ctx.domain && ctx.global_cells[0] != 0 &&
      (ctx.global_cells != ctx.cells.cells() || ctx.global_lo != std::array<int, 3>{0, 0, 0}))
    throw Error(ErrorKind::kConfig, "particles.collision_model",
                "'" + model + "' on a block of a larger domain needs CollisionContext::domain (Dsmc on a "
                              "ParticleDomain fills it) for the ghost layer");
  std::array<int, 3> cells{};
  std::array<double, 3> origin{}, length{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    cells[u] = ctx.cells.cells(d);
    origin[u] = ctx.cells.origin(d);
    length[u] = ctx.cells.length(d);
  }
  const core::Box region = ctx.domain ? ctx.domain->region() : core::Box{};
  if (!list_ || domain_ != ctx.domain || periodic_ != ctx.periodic || cells_ != cells || origin_ != origin ||
      length_ != length || region_ != region) {
    list_ = ctx.domain ? std::make_unique<CellList>(*ctx.domain, cutoff_, ctx.periodic)
                       : std::make_unique<CellList>(ctx.cells, cutoff_, ctx.periodic);
    domain_ = ctx.domain;
    periodic_ = ctx.periodic;
    cells_ = cells;
    origin_ = origin;
    length_ = length;
    region_ = region;
  }
  return *list_;
}

void check_grid_free_params(const DsmcParams& params, const std::string& section) {
  if (!(params.mass > 0.0) || !(params.chi >= 0.0))
    throw Error(ErrorKind::kConfig, section, "mass must be positive and chi >= 0");
  if (!(params.diameter > 0.0))
    throw Error(ErrorKind::kConfig, "particles.diameter", "the collision diameter must be positive");
}

GridFreeModel::GridFreeModel(const DsmcParams& params, double gamma, const std::string& section)
    : params_(params), gamma_(gamma), pairs_(params.diameter) {
  check_grid_free_params(params, section);
}

double GridFreeModel::suggested_dt(double number_density, double k_B_T, double dt_over_tau) const {
  const double d = params_.diameter;
  return hard_sphere_time_step(number_density, k_B_T, params_.mass, (params_.chi > 0.0 ? params_.chi : 1.0) * d * d,
                               dt_over_tau);
}

void GridFreeModel::check_geometry(const ParticleDomain& domain, const std::array<bool, 3>& periodic) const {
  // The pair search's ghost layout needs equal blocks: with a region, whole
  // rank blocks or none (checked alike on every rank, so all refuse together).
  if (!domain.region_of_whole_blocks())
    throw Error(ErrorKind::kConfig, "particles.region",
                "'" + name() + "' needs a particle region made of whole rank blocks along every split direction "
                "(its pair search exchanges ghosts between equal blocks): move the region's faces onto rank-block "
                "faces, or run on fewer ranks");
  if (!domain.empty()) (void)CellList(domain, params_.diameter, periodic);
}

IsotropicDsmc::IsotropicDsmc(const DsmcParams& params, const core::Grid& /*cells*/)
    : GridFreeModel(params, 3.0 * params.chi / (4.0 * params.diameter), "particles.idsmc") {}

CollisionStats IsotropicDsmc::collide(ParticleStore& store, const CollisionContext& ctx) {
  return sweep(store, ctx,
               [&ctx](const Pairs& p, std::uint32_t i, std::uint32_t j, double, double, double, double,
                      double (&dv)[3]) {
                 const double gx = p.vx[i] - p.vx[j], gy = p.vy[i] - p.vy[j], gz = p.vz[i] - p.vz[j];
                 const double vr = std::sqrt(gx * gx + gy * gy + gz * gz);
                 const std::uint64_t key = pair_stream_id(p.id[i], p.id[j]);
                 const auto a = ctx.rng.block(core::RngPurpose::kCollision, key, ctx.step, kPairStage, 0);
                 // Collide with probability 1 − exp(−Γ v_r Δt): the chance that a Poisson
                 // clock of rate Γ v_r rings within the step.
                 if (open_uniform(a[0], a[1]) >= -std::expm1(-p.coeff * vr)) return false;
                 const auto b = ctx.rng.block(core::RngPurpose::kCollision, key, ctx.step, kPairStage, 1);
                 const double cos_theta = 2.0 * open_uniform(b[0], b[1]) - 1.0;
                 const double u_phi = open_uniform(b[2], b[3]);
                 double v1[3] = {p.vx[i], p.vy[i], p.vz[i]};
                 double v2[3] = {p.vx[j], p.vy[j], p.vz[j]};
                 scatter_isotropic(v1, v2, cos_theta, u_phi);
                 dv[0] = v1[0] - p.vx[i];
                 dv[1] = v1[1] - p.vy[i];
                 dv[2] = v1[2] - p.vz[i];
                 p.vx[i] = v1[0];
                 p.vy[i] = v1[1];
                 p.vz[i] = v1[2];
                 p.vx[j] = v2[0];
                 p.vy[j] = v2[1];
                 p.vz[j] = v2[2];
                 return true;
               });
}

}  // namespace fluctus::particles
