/// \file dsmc.cpp
/// \brief The DSMC step: stream, sort, collide.
#include "fluctus/particles/dsmc.hpp"

#include <limits>
#include <string>
#include <utility>
#include <vector>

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
      global_cells_(domain.region_cells()),
      domain_(std::make_unique<ParticleDomain>(domain)),
      bc_(domain.region_boundaries(bc)),
      grid_bc_(bc),
      params_(params),
      model_(std::move(model)),
      rng_(rng),
      indexer_(cells_),
      store_(static_cast<std::size_t>(cells_.num_cells())) {
  migrator_ = std::make_unique<Migrator>(*domain_);
  grid_bc_.validate();
  if (!(params.mass > 0.0)) throw Error(ErrorKind::kConfig, "particles", "mass must be positive");
}

void Dsmc::adopt_domain() {
  cells_ = domain_->local_cells();
  global_cells_ = domain_->region_cells();
  bc_ = domain_->region_boundaries(grid_bc_);
  indexer_ = CellIndexer(cells_);
  migrator_ = std::make_unique<Migrator>(*domain_);
}

std::size_t Dsmc::shift_region(const std::array<int, 3>& hydro_cells) {
  if (!domain_) throw Error("Dsmc::shift_region: the engine has no ParticleDomain");
  ParticleDomain moved = *domain_;
  moved.shift(hydro_cells);
  if (model_) {
    std::array<bool, 3> periodic{};
    const DomainBoundaries faces = moved.region_boundaries(grid_bc_);
    for (std::size_t d = 0; d < 3; ++d) periodic[d] = faces.face[d][0].kind == BoundaryKind::kPeriodic;
    model_->check_geometry(moved, periodic);
  }
  const ParticleDomain old = *domain_;
  *domain_ = moved;
  // Keep the particles whose cell (on the old region's grid, in global
  // indices: exact integers, whatever the new grid's origin rounds to) the
  // new region holds.
  const CellIndexer was(old.region_cells());
  const core::Box& now = domain_->region_box();
  const std::array<int, 3> olo = old.region_box().lo;
  std::size_t removed = 0;
  for (std::size_t i = store_.size(); i-- > 0;) {
    const double* x[3] = {std::as_const(store_).x(0), std::as_const(store_).x(1), std::as_const(store_).x(2)};
    const auto g = [&](int d) { return static_cast<int>(was.index(x[d][i], d)) + olo[static_cast<std::size_t>(d)]; };
    if (now.contains(g(0), g(1), g(2))) continue;
    store_.remove(i);
    ++removed;
  }
  adopt_domain();
  if (model_) {
    // The state of the cells still held, by global id; -1: a newly covered cell.
    std::vector<std::int64_t> from(domain_->num_local_cells(), -1);
    for (std::size_t c = 0; c < from.size(); ++c)
      if (const auto o = old.local_cell_of(domain_->global_cell_id(c))) from[c] = static_cast<std::int64_t>(*o);
    model_->remap_cells(cells_, from);
  }
  store_.set_num_cells(static_cast<std::size_t>(cells_.num_cells()));
  leavers_listed_ = false;
  sort();
  return removed;
}

std::uint32_t Dsmc::step_key() const {
  if (step_ > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorKind::kRuntime, "particle step " + std::to_string(step_),
                "beyond 2^32 - 1: the random numbers key a particle step by 32 bits");
  return static_cast<std::uint32_t>(step_);
}

void Dsmc::set_stream_hook(StreamHook* hook) {
  if (hook != nullptr) {
    if (model_ && !model_->takes_cut_cells())
      throw Error(ErrorKind::kConfig, "particles.collisions",
                  "structures need a model that takes cut cells (\"dsmc\"; the grid-free pair searches do not yet)");
    for (const auto& d : bc_.face)
      for (const auto& f : d)
        if (f.kind == BoundaryKind::kOpen)
          throw Error(ErrorKind::kConfig, "particles.boundary", "structures need a closed or periodic box (no open face)");
  }
  hook_ = hook;
}

StreamStats Dsmc::stream(double dt) {
  // The whole box's faces: a rank's block faces inside the domain are not
  // boundaries, its particles just leave for their new owner in sort(). On
  // one rank of several the stream records the cells in the rank's block and
  // lists the particles that left it.
  const std::uint32_t step = step_key();
  const bool split = domain_ && domain_->size() > 1;
  const StreamContext ctx{global_cells_, cells_,       domain_ ? domain_->block() : global_cells_.box(),
                          bc_,           rng_,         step,
                          dt,            params_.mass, tally_,
                          domain_.get(), split ? &leavers_ : nullptr};
  if (hook_ != nullptr) hook_->before_stream(store_, ctx);
  StreamStats s;
  if (split) {
    const OwnedCells owned{domain_->block(), &leavers_};
    s = particles::stream(store_, global_cells_, bc_, dt, params_.mass, rng_, step, tally_, &owned);
    leavers_listed_ = true;
  } else {
    s = particles::stream(store_, global_cells_, bc_, dt, params_.mass, rng_, step, tally_);
  }
  if (hook_ != nullptr) hook_->after_stream(store_, ctx, s);
  return s;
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
    // Keyed by the cells' ids on the whole grid (the region's position does not matter).
    ctx.global_lo = domain_->local_box().lo;
    ctx.global_cells = domain_->global_cells().cells();
    ctx.domain = domain_.get();
  }
  if (hook_ != nullptr) ctx.cuts = hook_->cut_cells();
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
