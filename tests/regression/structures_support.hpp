// Shared set-up of the structures' regression tests: a hard-sphere DSMC gas
// (m = 1, d = 1, k_B T = 1) in a box of unit cells, with a StructureSet
// hooked into the engine's stream.
#pragma once

#include <cmath>
#include <memory>
#include <numbers>

#include "fluctus/core/grid.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/structures/structure_set.hpp"

namespace fluctus::structures::test {

struct Box {
  std::array<int, 3> cells{8, 8, 8};  ///< unit cells
  double per_cell = 4;                ///< simulation particles per cell
  double lambda = 1.0;                ///< mean free path (sets N_ef); <= 0: no collisions
  particles::DomainBoundaries bc = particles::DomainBoundaries::all(particles::FaceBoundary::periodic());
  std::uint32_t seed = 11;
};

/// The engine with its structures (which must outlive it: the hook is not owned).
struct Engine {
  core::Grid grid;
  std::unique_ptr<particles::Dsmc> dsmc;
  StructureSet set;

  Engine(const Box& box, StructureSet structures)
      : grid(box.cells, {static_cast<double>(box.cells[0]), static_cast<double>(box.cells[1]),
                         static_cast<double>(box.cells[2])}),
        set(std::move(structures)) {
    particles::DsmcParams p;
    // N_ef from the mean free path λ = 1/(sqrt(2) π n d²), n = N_ef × per_cell.
    if (box.lambda > 0) p.n_eff = 1.0 / (std::sqrt(2.0) * std::numbers::pi * box.lambda) / box.per_cell;
    const core::Rng rng(box.seed);
    std::unique_ptr<particles::CollisionModel> model;
    if (box.lambda > 0) model = std::make_unique<particles::NtcHardSphere>(p, grid);
    dsmc = std::make_unique<particles::Dsmc>(grid, box.bc, p, std::move(model), rng);
    set.validate(grid, box.bc);
    particles::MaxwellianInit init;
    init.particles_per_cell = box.per_cell;
    particles::init_maxwellian(dsmc->store(), grid, init, 1.0, rng);
    set.exclude(dsmc->store(), grid);
    // Zero total momentum (so the periodic box's constraint is the one of the theory).
    auto& s = dsmc->store();
    const auto mv = set.momentum_energy();
    double total_mass = static_cast<double>(s.size());
    for (const auto& b : set.beads()) total_mass += b.mass;
    for (int d = 0; d < 3; ++d) {
      double sum = mv[static_cast<std::size_t>(d)];
      for (std::size_t i = 0; i < s.size(); ++i) sum += s.v(d)[i];
      const double u = sum / total_mass;
      for (std::size_t i = 0; i < s.size(); ++i) s.v(d)[i] -= u;
      for (auto& b : set.beads()) b.velocity[static_cast<std::size_t>(d)] -= u;
    }
    dsmc->set_stream_hook(&set);
  }

  /// Σ m v + Σ M V (components 0-2) and the kinetic energy of both (3).
  [[nodiscard]] std::array<double, 4> totals() const {
    const auto p = particles::totals(dsmc->store(), 1.0);
    auto t = set.momentum_energy();
    for (std::size_t d = 0; d < 3; ++d) t[d] += p.momentum[d];
    t[3] += p.kinetic_energy;
    return t;
  }
};

}  // namespace fluctus::structures::test
