/// \file particle_domain.cpp
/// \brief Particle cells of the decomposition: the local grid with the global cell size.
#include "fluctus/particles/particle_domain.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

namespace {

core::Grid refined_global(const core::Grid& hydro, const std::array<int, 3>& f) {
  std::array<int, 3> n{};
  std::array<double, 3> len{}, org{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    if (f[u] < 1) throw Error(ErrorKind::kConfig, "particles.refinement", "factors must be >= 1");
    n[u] = hydro.active(d) ? hydro.cells(d) * f[u] : 1;
    len[u] = hydro.length(d);
    org[u] = hydro.origin(d);
  }
  return core::Grid(n, len, org);
}

// A length L for n cells with fl(L / n) == dx bit for bit: dx * n rounded can
// miss by an ulp, and the cell size keys the collision rate.
double length_for(double dx, int n) {
  double L = dx * n;
  if (L / n == dx) return L;
  for (int k = 1; k <= 16; ++k) {
    double up = L, dn = L;
    for (int s = 0; s < k; ++s) {
      up = std::nextafter(up, 2 * L + 1);
      dn = std::nextafter(dn, 0.0);
    }
    if (up / n == dx) return up;
    if (dn / n == dx) return dn;
  }
  throw Error("ParticleDomain: no local box length reproduces the global cell size");
}

}  // namespace

ParticleDomain::ParticleDomain(const core::Decomposition& dec, std::array<int, 3> refinement,
                               const std::optional<core::Box>& region)
    : global_(refined_global(dec.grid(), refinement)),
      region_cells_(global_),
      local_(global_),
      hydro_block_(dec.local_box()),
      refinement_(refinement),
      comm_(dec.comm()),
      rank_(dec.rank()),
      size_(dec.size()) {
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const int f = global_.cells(d) / dec.grid().cells(d);
    if (!dec.grid().active(d)) refinement_[u] = 1;
    dims_[u] = dec.ranks()[u];
    block_[u] = hydro_block_.n[u] * f;
  }
  set_region(region ? *region : dec.grid().box());
}

void ParticleDomain::set_region(const core::Box& region) {
  static const char* const kAxis = "xyz";
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const int N = global_.cells(d) / refinement_[u];  // hydro cells along d
    if (region.n[u] < 1 || region.lo[u] < 0 || region.lo[u] + region.n[u] > N)
      throw Error(ErrorKind::kConfig, "particles.region",
                  std::string("the particle region along ") + kAxis[d] + " is cells [" +
                      std::to_string(region.lo[u]) + ", " + std::to_string(region.lo[u] + region.n[u]) +
                      "), not a non-empty part of the grid's [0, " + std::to_string(N) + ")");
  }
  region_ = region;
  bool empty = false;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const int f = refinement_[u];
    region_box_.lo[u] = region.lo[u] * f;
    region_box_.n[u] = region.n[u] * f;
    const int lo = std::max(hydro_block_.lo[u] * f, region_box_.lo[u]);
    const int hi = std::min((hydro_block_.lo[u] + hydro_block_.n[u]) * f, region_box_.lo[u] + region_box_.n[u]);
    box_.lo[u] = lo;
    box_.n[u] = hi - lo;
    empty = empty || hi <= lo;
  }
  if (empty) box_ = core::Box{region_box_.lo, {0, 0, 0}};
  for (std::size_t u = 0; u < 3; ++u) {
    block_box_.lo[u] = box_.lo[u] - region_box_.lo[u];
    block_box_.n[u] = box_.n[u];
  }
  // A grid of n cells from global cell lo on, with the global cell size.
  const auto grid_of = [this](const std::array<int, 3>& lo, const std::array<int, 3>& n) {
    std::array<double, 3> len{}, org{};
    for (int d = 0; d < 3; ++d) {
      const auto u = static_cast<std::size_t>(d);
      const double dx = global_.dx(d);
      len[u] = n[u] == global_.cells(d) ? global_.length(d) : length_for(dx, n[u]);
      org[u] = global_.origin(d) + lo[u] * dx;
    }
    return core::Grid(n, len, org);
  };
  // The whole grid IS the global one, and on one rank the local grid is the
  // region's (the same bits everywhere).
  region_cells_ = whole_grid() ? global_ : grid_of(region_box_.lo, region_box_.n);
  if (size_ == 1)
    local_ = region_cells_;
  else if (empty)
    local_ = grid_of(region_box_.lo, {1, 1, 1});
  else
    local_ = grid_of(box_.lo, box_.n);
  for (int d = 0; d < 3; ++d)
    if (local_.dx(d) != global_.dx(d) || region_cells_.dx(d) != global_.dx(d))
      throw Error("ParticleDomain: local cell size differs from the global one along " + std::string(1, "xyz"[d]));
  if (!empty && owner(box_.lo[0], box_.lo[1], box_.lo[2]) != rank_)
    throw Error("ParticleDomain: the block owner map disagrees with the decomposition");
}

bool ParticleDomain::region_of_whole_blocks() const {
  for (std::size_t u = 0; u < 3; ++u)
    if (dims_[u] > 1 && (region_box_.lo[u] % block_[u] != 0 || region_box_.n[u] % block_[u] != 0)) return false;
  return true;
}

DomainBoundaries ParticleDomain::region_boundaries(const DomainBoundaries& bc) const {
  DomainBoundaries out = bc;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const bool spans = region_box_.lo[u] == 0 && region_box_.n[u] == global_.cells(d);
    if (spans) continue;
    for (std::size_t side = 0; side < 2; ++side) {
      const bool on_grid_face =
          side == 0 ? region_box_.lo[u] == 0 : region_box_.lo[u] + region_box_.n[u] == global_.cells(d);
      if (!on_grid_face || bc.face[u][side].kind == BoundaryKind::kPeriodic) out.face[u][side] = FaceBoundary::open();
    }
  }
  return out;
}

void ParticleDomain::shift(const std::array<int, 3>& hydro_cells) {
  core::Box r = region_;
  for (std::size_t u = 0; u < 3; ++u) r.lo[u] += hydro_cells[u];
  const core::Box old = region_;
  try {
    set_region(r);
  } catch (const Error&) {
    set_region(old);
    throw;
  }
}

std::uint64_t ParticleDomain::global_cell_id(std::size_t c) const {
  const auto nx = static_cast<std::size_t>(box_.n[0]), ny = static_cast<std::size_t>(box_.n[1]);
  const std::size_t i = c % nx, j = (c / nx) % ny, k = c / (nx * ny);
  return static_cast<std::uint64_t>(global_.cell_id(static_cast<int>(i) + box_.lo[0],
                                                    static_cast<int>(j) + box_.lo[1],
                                                    static_cast<int>(k) + box_.lo[2]));
}

std::optional<std::size_t> ParticleDomain::local_cell_of(std::uint64_t id) const {
  const auto nx = static_cast<std::uint64_t>(global_.cells(0)), ny = static_cast<std::uint64_t>(global_.cells(1));
  const auto i = static_cast<int>(id % nx), j = static_cast<int>((id / nx) % ny), k = static_cast<int>(id / (nx * ny));
  if (!box_.contains(i, j, k)) return std::nullopt;
  return static_cast<std::size_t>(((k - box_.lo[2]) * box_.n[1] + (j - box_.lo[1])) * box_.n[0] + (i - box_.lo[0]));
}

}  // namespace fluctus::particles
