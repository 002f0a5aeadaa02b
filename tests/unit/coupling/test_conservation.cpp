// Unit tests of the hybrid's conservation bookkeeping (coupling/conservation.hpp)
// on a 6 x 4 x 1 hydro grid with a 2 x 2 patch: the overwrite copies the
// particle sums into the patch cells exactly and nothing else; the totals
// count the continuum outside the patch and the particles, not the patch
// cells; a particle that leaves the patch and whose (m, mv, mv²/2) is added
// to the continuum cell it enters keeps the totals to round-off.
#include <gtest/gtest.h>

#include <cmath>

#include "fluctus/core/comm.hpp"
#include "fluctus/coupling/conservation.hpp"
#include "fluctus/llns/collocated_rk3.hpp"
#include "fluctus/particles/sampling.hpp"

namespace fluctus::coupling {
namespace {

constexpr double kMass = 2.0, kNef = 0.5;

struct Case {
  core::Grid grid{{6, 4, 1}, {6.0, 4.0, 1.0}};
  core::Box patch{{2, 1, 0}, {2, 2, 1}};
  core::Field U;
  particles::ParticleStore store{24};
  Case() {
    core::FieldLayout lay;
    lay.box = grid.box();
    lay.ghost = {2, 2, 0};
    lay.owned_extent = lay.box.n;
    U = core::Field(lay, {"rho", "jx", "jy", "jz", "E", "rhoc"});
    for (int c = 0; c < 6; ++c)
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 6; ++i) U(c, i, j, 0) = 1.0 + 0.1 * c + 0.01 * i + 0.003 * j;
    // 40 particles in the patch, ids 0..39, half of them species 1.
    for (std::uint64_t p = 0; p < 40; ++p) {
      const double a = 0.37 * static_cast<double>(p);
      store.add({2.0 + std::fmod(a, 2.0), 1.0 + std::fmod(1.7 * a, 2.0), 0.5},
                {std::sin(a), std::cos(1.3 * a), 0.2 * std::sin(2.1 * a)}, p, static_cast<std::uint8_t>(p % 2));
    }
  }
};

TEST(Conservation, OverwriteCopiesTheParticleSumsIntoThePatchOnly) {
  Case c;
  const core::Field before = c.U;
  const particles::CellIndexer indexer(c.grid);
  c.store.sort_by_cell(indexer);
  core::FieldLayout lay;
  lay.box = c.grid.box();
  lay.owned_extent = lay.box.n;
  core::Field sums(lay, particles::hydro_species_component_names());
  particles::sample_onto_hydro(c.store, c.grid, {1, 1, 1}, kMass, kNef, sums);
  overwrite_patch(c.U, sums, c.patch);
  const Totals p = particle_totals(c.store, kMass, kNef);
  Totals in_patch;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 6; ++i) {
      const bool in = c.patch.contains(i, j, 0);
      for (int comp = 0; comp < 6; ++comp)
        if (in)
          EXPECT_EQ(c.U(comp, i, j, 0), sums(comp, i, j, 0));
        else
          EXPECT_EQ(c.U(comp, i, j, 0), before(comp, i, j, 0));  // untouched, bitwise
      if (in) {
        in_patch.mass += c.U(llns::kRho, i, j, 0);
        in_patch.energy += c.U(llns::kEnergy, i, j, 0);
        in_patch.momentum[0] += c.U(llns::kJx, i, j, 0);
        in_patch.species1 += c.U(llns::kRhoC, i, j, 0);
      }
    }
  const double dV = c.grid.cell_volume();
  EXPECT_NEAR(in_patch.mass * dV, p.mass, 1e-14 * p.mass);
  EXPECT_NEAR(in_patch.energy * dV, p.energy, 1e-14 * p.energy);
  EXPECT_NEAR(in_patch.momentum[0] * dV, p.momentum[0], 1e-14 * p.energy);
  EXPECT_NEAR(in_patch.species1 * dV, p.species1, 1e-14 * p.mass);
  EXPECT_DOUBLE_EQ(p.mass, 40 * kMass * kNef);
  EXPECT_DOUBLE_EQ(p.species1, 20 * kMass * kNef);
}

TEST(Conservation, TotalsCountTheOutsideCellsAndTheParticles) {
  Case c;
  const Totals t0 = hybrid_totals(c.U, c.grid, c.patch, c.store, kMass, kNef, core::Comm::world());
  // The patch cells do not count: changing them changes nothing.
  for (int c2 = 0; c2 < 6; ++c2) c.U(c2, 2, 1, 0) = 7.0;
  const Totals t1 = hybrid_totals(c.U, c.grid, c.patch, c.store, kMass, kNef, core::Comm::world());
  EXPECT_EQ(t0.mass, t1.mass);
  EXPECT_EQ(t0.energy, t1.energy);
  // A particle leaving the patch into cell (4, 1): removed from the store, its
  // (w, w v, w v²/2)/ΔV added to the cell (what the reflux of Φ_p does).
  const std::size_t p = 5;
  const double w = kMass * kNef / c.grid.cell_volume();
  double v2 = 0.0;
  for (int d = 0; d < 3; ++d) {
    c.U(llns::kJx + d, 4, 1, 0) += w * c.store.v(d)[p];
    v2 += c.store.v(d)[p] * c.store.v(d)[p];
  }
  c.U(llns::kRho, 4, 1, 0) += w;
  c.U(llns::kEnergy, 4, 1, 0) += 0.5 * w * v2;
  c.U(llns::kRhoC, 4, 1, 0) += c.store.species()[p] == 1 ? w : 0.0;
  c.store.remove(p);
  const Totals t2 = hybrid_totals(c.U, c.grid, c.patch, c.store, kMass, kNef, core::Comm::world());
  EXPECT_NEAR(t2.mass, t0.mass, 1e-15 * t0.mass);
  EXPECT_NEAR(t2.energy, t0.energy, 1e-15 * t0.energy);
  EXPECT_NEAR(t2.species1, t0.species1, 1e-15 * t0.mass);
  for (std::size_t d = 0; d < 3; ++d) EXPECT_NEAR(t2.momentum[d], t0.momentum[d], 1e-15 * t0.energy);
  // The broken bookkeeping (the particle dropped, nothing refluxed) is seen.
  c.store.remove(0);
  const Totals t3 = hybrid_totals(c.U, c.grid, c.patch, c.store, kMass, kNef, core::Comm::world());
  EXPECT_GT(std::fabs(t3.mass - t0.mass), 1e-3 * t0.mass);
}

}  // namespace
}  // namespace fluctus::coupling
