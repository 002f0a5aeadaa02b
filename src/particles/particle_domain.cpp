/// \file particle_domain.cpp
/// \brief Particle cells of the decomposition: the local grid with the global cell size.
#include "fluctus/particles/particle_domain.hpp"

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

ParticleDomain::ParticleDomain(const core::Decomposition& dec, std::array<int, 3> refinement)
    : global_(refined_global(dec.grid(), refinement)),
      local_(global_),
      refinement_(refinement),
      comm_(dec.comm()),
      rank_(dec.rank()),
      size_(dec.size()) {
  const core::Box& hb = dec.local_box();
  std::array<int, 3> n{};
  std::array<double, 3> len{}, org{};
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const int f = global_.cells(d) / dec.grid().cells(d);
    if (!dec.grid().active(d)) refinement_[u] = 1;
    box_.lo[u] = hb.lo[u] * f;
    box_.n[u] = hb.n[u] * f;
    dims_[u] = dec.ranks()[u];
    block_[u] = box_.n[u];
    n[u] = box_.n[u];
    const double dx = global_.dx(d);
    len[u] = box_.n[u] == global_.cells(d) ? global_.length(d) : length_for(dx, box_.n[u]);
    org[u] = global_.origin(d) + box_.lo[u] * dx;
  }
  // One rank: the local grid IS the global one (same bits everywhere).
  if (size_ > 1) local_ = core::Grid(n, len, org);
  for (int d = 0; d < 3; ++d)
    if (local_.dx(d) != global_.dx(d))
      throw Error("ParticleDomain: local cell size differs from the global one along " + std::string(1, "xyz"[d]));
  if (owner(box_.lo[0], box_.lo[1], box_.lo[2]) != rank_)
    throw Error("ParticleDomain: the block owner map disagrees with the decomposition");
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
