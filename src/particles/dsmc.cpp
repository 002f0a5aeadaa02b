/// \file dsmc.cpp
/// \brief The DSMC step: stream, sort, collide.
#include "fluctus/particles/dsmc.hpp"

#include <limits>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

core::Grid refine(const core::Grid& hydro, std::array<int, 3> factor) {
  std::array<int, 3> n{};
  std::array<double, 3> len{}, org{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    if (factor[u] < 1) throw Error(ErrorKind::kConfig, "particles.refinement", "factors must be >= 1");
    n[u] = hydro.active(d) ? hydro.cells(d) * factor[u] : 1;
    len[u] = hydro.length(d);
    org[u] = hydro.origin(d);
  }
  return core::Grid(n, len, org);
}

ParticleTotals totals(const ParticleStore& store, double mass) {
  ParticleTotals t;
  const double* vx = store.v(0);
  const double* vy = store.v(1);
  const double* vz = store.v(2);
  double px = 0, py = 0, pz = 0, e = 0;
  for (std::size_t i = 0; i < store.size(); ++i) {
    px += vx[i];
    py += vy[i];
    pz += vz[i];
    e += vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
  }
  t.momentum = {mass * px, mass * py, mass * pz};
  t.kinetic_energy = 0.5 * mass * e;
  t.count = store.size();
  return t;
}

Dsmc::Dsmc(const core::Grid& cells, const DomainBoundaries& bc, const DsmcParams& params,
           std::unique_ptr<CollisionModel> model, const core::Rng& rng)
    : cells_(cells),
      global_cells_(cells),
      bc_(bc),
      params_(params),
      model_(std::move(model)),
      rng_(rng),
      indexer_(cells),
      store_(static_cast<std::size_t>(cells.num_cells())) {
  bc_.validate();
  if (!(params.mass > 0.0)) throw Error(ErrorKind::kConfig, "particles", "mass must be positive");
}

Dsmc::Dsmc(const ParticleDomain& domain, const DomainBoundaries& bc, const DsmcParams& params,
           std::unique_ptr<CollisionModel> model, const core::Rng& rng)
    : cells_(domain.local_cells()),
      global_cells_(domain.global_cells()),
      domain_(std::make_unique<ParticleDomain>(domain)),
      bc_(bc),
      params_(params),
      model_(std::move(model)),
      rng_(rng),
      indexer_(cells_),
      store_(static_cast<std::size_t>(cells_.num_cells())) {
  migrator_ = std::make_unique<Migrator>(*domain_);
  bc_.validate();
  if (!(params.mass > 0.0)) throw Error(ErrorKind::kConfig, "particles", "mass must be positive");
}

std::uint32_t Dsmc::step_key() const {
  if (step_ > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorKind::kRuntime, "particle step " + std::to_string(step_),
                "beyond 2^32 - 1: the random numbers key a particle step by 32 bits");
  return static_cast<std::uint32_t>(step_);
}

StreamStats Dsmc::stream(double dt) {
  // The whole box's faces: a rank's block faces inside the domain are not
  // boundaries, its particles just leave for their new owner in sort(). On
  // one rank of several the stream records the cells in the rank's block and
  // lists the particles that left it.
  const std::uint32_t step = step_key();
  if (domain_ && domain_->size() > 1) {
    const OwnedCells owned{domain_->local_box(), &leavers_};
    const StreamStats s = particles::stream(store_, global_cells_, bc_, dt, params_.mass, rng_, step, tally_, &owned);
    leavers_listed_ = true;
    return s;
  }
  return particles::stream(store_, global_cells_, bc_, dt, params_.mass, rng_, step, tally_);
}

void Dsmc::sort() {
  // One rank: the streaming pass recorded global = local cells. Otherwise the
  // migration records the local cells (found on the global grid), given the
  // stream's list of leavers if nothing moved a particle since.
  if (migrator_ && (domain_->size() > 1 || !store_.cells_recorded())) {
    const MigrationStats m = leavers_listed_ && store_.cells_recorded() ? migrator_->migrate(store_, leavers_)
                                                                        : migrator_->migrate(store_);
    migrated_.sent += m.sent;
    migrated_.received += m.received;
  }
  leavers_listed_ = false;
  store_.sort_by_cell(indexer_);
}

CollisionStats Dsmc::collide(double dt) {
  if (!model_) return {};
  CollisionContext ctx{cells_, rng_, step_key(), dt};
  // The grid-free models pair across periodic faces: the boundaries say which.
  for (std::size_t d = 0; d < 3; ++d) ctx.periodic[d] = bc_.face[d][0].kind == BoundaryKind::kPeriodic;
  if (domain_) {
    ctx.global_lo = domain_->local_box().lo;
    ctx.global_cells = global_cells_.cells();
    ctx.domain = domain_.get();
  }
  const CollisionStats s = model_->collide(store_, ctx);
  total_.candidates += s.candidates;
  total_.collisions += s.collisions;
  return s;
}

CollisionStats Dsmc::step(double dt) {
  stream(dt);
  sort();
  const CollisionStats s = collide(dt);
  ++step_;
  return s;
}

double Dsmc::bytes_per_particle() const {
  if (store_.size() == 0) return 0.0;
  const double model_bytes =
      model_ ? static_cast<double>(model_->bytes_per_cell()) * static_cast<double>(cells_.num_cells()) +
                   static_cast<double>(model_->scratch_bytes())
             : 0.0;
  return store_.bytes_per_particle() + model_bytes / static_cast<double>(store_.size());
}

}  // namespace fluctus::particles
