/// \file conservation.cpp
/// \brief Totals of the hybrid and the overwrite of the patch cells.
#include "fluctus/coupling/conservation.hpp"

#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/llns/collocated_rk3.hpp"

namespace fluctus::coupling {

namespace {

// The owned cells of `box` (local indices of a field on `owned`) that lie in `patch`, as a local box.
bool patch_part(const core::Box& owned, const core::Box& patch, core::Box& local) {
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const int lo = std::max(owned.lo[u], patch.lo[u]);
    const int hi = std::min(owned.lo[u] + owned.n[u], patch.lo[u] + patch.n[u]);
    if (hi <= lo) return false;
    local.lo[u] = lo - owned.lo[u];
    local.n[u] = hi - lo;
  }
  return true;
}

}  // namespace

Totals continuum_totals_outside(const core::Field& U, const core::Grid& hydro, const core::Box& patch) {
  const core::Box& b = U.layout().box;
  const bool species = U.num_components() > llns::kRhoC;
  const double dV = hydro.cell_volume();
  Totals t;
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i) {
        if (patch.contains(i + b.lo[0], j + b.lo[1], k + b.lo[2])) continue;
        t.mass += U(llns::kRho, i, j, k) * dV;
        for (int d = 0; d < 3; ++d) t.momentum[static_cast<std::size_t>(d)] += U(llns::kJx + d, i, j, k) * dV;
        t.energy += U(llns::kEnergy, i, j, k) * dV;
        if (species) t.species1 += U(llns::kRhoC, i, j, k) * dV;
      }
  return t;
}

Totals particle_totals(const particles::ParticleStore& store, double mass, double n_eff) {
  const double w = mass * n_eff;
  Totals t;
  std::size_t n1 = 0;
  for (std::size_t p = 0; p < store.size(); ++p) {
    double v2 = 0.0;
    for (int d = 0; d < 3; ++d) {
      const double v = store.v(d)[p];
      t.momentum[static_cast<std::size_t>(d)] += w * v;
      v2 += v * v;
    }
    t.energy += 0.5 * w * v2;
    n1 += store.species()[p] == 1 ? 1u : 0u;
  }
  t.mass = w * static_cast<double>(store.size());
  t.species1 = w * static_cast<double>(n1);
  return t;
}

Totals hybrid_totals(const core::Field& U, const core::Grid& hydro, const core::Box& patch,
                     const particles::ParticleStore& store, double mass, double n_eff, const core::Comm& comm) {
  Totals t = continuum_totals_outside(U, hydro, patch);
  t += particle_totals(store, mass, n_eff);
  std::vector<double> v{t.mass, t.momentum[0], t.momentum[1], t.momentum[2], t.energy, t.species1};
  comm.sum_in_place(v);
  return Totals{v[0], {v[1], v[2], v[3]}, v[4], v[5]};
}

void overwrite_patch(core::Field& U, const core::Field& sums, const core::Box& patch) {
  if (!(sums.layout().box == U.layout().box) || sums.num_components() != 6)
    throw Error("coupling::overwrite_patch: the particle sums are not (rho, j, E, rho1) on the state's cells");
  core::Box p;
  if (!patch_part(U.layout().box, patch, p)) return;
  const bool species = U.num_components() > llns::kRhoC;
  for (int c = 0; c < (species ? 6 : 5); ++c)
    for (int k = p.lo[2]; k < p.lo[2] + p.n[2]; ++k)
      for (int j = p.lo[1]; j < p.lo[1] + p.n[1]; ++j)
        for (int i = p.lo[0]; i < p.lo[0] + p.n[0]; ++i) U(c, i, j, k) = sums(c, i, j, k);
}

}  // namespace fluctus::coupling
