// Unit tests of the face-crossing tally, open faces and face sources:
// - in a periodic box the tally through a plane and the periodic seam equals,
//   to round-off, the change of the mass, momentum and energy on one side,
//   step by step, with collisions on; the same with diffuse and specular walls
//   when the wall faces of that side are tallied too (the wall exchange);
// - an open box fed by sources: the change of its content equals the tally of
//   its six faces (injections and removals) to round-off;
// - the one-sided Maxwellian fluxes: at rest they are the textbook values;
// - a source's injected number, momentum and energy per step match the
//   analytic one-sided fluxes within 4σ (σ from the per-step spread over the
//   independent steps), for drifts into and out of the face and both sides; a
//   source drawing v_n from the Maxwellian instead of the flux-weighted
//   distribution fails the momentum and energy checks;
// - a Chapman–Enskog source's number flux is the Maxwellian's times ⟨Γ⟩.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/face_source.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/particles/face_tally.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"

namespace fluctus::particles {
namespace {

struct Content {
  double mass = 0, energy = 0;
  std::array<double, 3> momentum{0, 0, 0};
};

// What lies in cells with x index < c of the tally grid (m = 1).
Content side_content(const ParticleStore& s, const FaceTally& t, int c) {
  Content r;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (t.cell_index(0, s.x(0)[i]) >= c) continue;
    const double v[3] = {s.v(0)[i], s.v(1)[i], s.v(2)[i]};
    r.mass += 1.0;
    for (int d = 0; d < 3; ++d) r.momentum[d] += v[d];
    r.energy += 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  }
  return r;
}

// Runs `steps` steps of stream (tallied), sort, collide and checks that the
// side x < c changes by exactly what the tally's selected faces say.
void check_side_balance(const DomainBoundaries& bc, bool walls) {
  const core::Grid cells({8, 4, 3}, {8.0, 4.0, 3.0}, {-2.0, 1.0, 0.5});
  const core::Rng rng(11);
  ParticleStore store(static_cast<std::size_t>(cells.num_cells()));
  MaxwellianInit init;
  init.particles_per_cell = 20;
  init.k_B_T = 2.0;
  init.velocity = {0.4, -0.3, 0.2};
  init_maxwellian(store, cells, init, 1.0, rng);
  DsmcParams p;
  p.n_eff = 0.05;
  NtcHardSphere model(p, cells);
  const CellIndexer indexer(cells);
  FaceTally tally(cells, 1.0);
  const int c = 3;
  // The side's boundary: the periodic seam (plane 0) and plane c of x, and with
  // walls the wall faces of the side along y and z.
  const core::FaceSet side = core::FaceSet::box_boundary(cells, core::Box{{0, 0, 0}, {c, 4, 3}}, {true, !walls, !walls});
  tally.select(side);
  double scale = 0;
  std::uint64_t crossings = 0;
  for (std::uint32_t step = 0; step < 40; ++step) {
    const Content before = side_content(store, tally, c);
    tally.reset();
    const StreamStats st = stream(store, cells, bc, 0.3, 1.0, rng, step, &tally);
    crossings += st.wraps + st.wall_hits;
    store.sort_by_cell(indexer);
    model.collide(store, CollisionContext{cells, rng, step, 0.3});
    const Content after = side_content(store, tally, c);
    // Into the side: +axis flux through its low faces, −axis through its high ones.
    const FaceFlux in = tally.inflow(side);
    scale = std::max(scale, before.energy);
    EXPECT_EQ(after.mass - before.mass, in.mass) << "step " << step;
    EXPECT_NEAR(after.energy - before.energy, in.energy, 1e-12 * before.energy) << "step " << step;
    for (int d = 0; d < 3; ++d)
      EXPECT_NEAR(after.momentum[d] - before.momentum[d], in.momentum[d], 1e-12 * before.energy)
          << "step " << step << " component " << d;
  }
  EXPECT_GT(crossings, 1000u);
}

TEST(FaceTally, PeriodicPlaneEqualsTheChangeOfOneSide) {
  check_side_balance(DomainBoundaries::all(FaceBoundary::periodic()), false);
}

TEST(FaceTally, WallFacesTallyTheWallExchange) {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::periodic());
  bc.face[1] = {FaceBoundary::diffuse(1.5, {0.5, 0, 0}), FaceBoundary::diffuse(0.7, {-0.5, 0, 0.2})};
  bc.face[2] = {FaceBoundary::specular(), FaceBoundary::specular()};
  check_side_balance(bc, true);
}

TEST(FaceTally, DsmcStepTalliesThroughItsHook) {
  const core::Grid cells({6, 2, 2}, {6.0, 2.0, 2.0});
  DsmcParams p;
  p.n_eff = 0.05;
  const core::Rng rng(21);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p,
            std::make_unique<NtcHardSphere>(p, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = 30;
  init.velocity = {0.3, 0, 0};
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  FaceTally tally(cells, 1.0);
  tally.select(core::FaceSet::plane(tally.grid(), 0, 0));
  tally.select(core::FaceSet::plane(tally.grid(), 0, 2));
  dsmc.set_face_tally(&tally);
  EXPECT_EQ(dsmc.face_tally(), &tally);
  for (int s = 0; s < 20; ++s) {
    const Content before = side_content(dsmc.store(), tally, 2);
    tally.reset();
    dsmc.step(0.4);
    const Content after = side_content(dsmc.store(), tally, 2);
    const FaceFlux in = tally.sum(core::FaceSet::plane(tally.grid(), 0, 0)), out = tally.sum(core::FaceSet::plane(tally.grid(), 0, 2));
    EXPECT_EQ(after.mass - before.mass, in.mass - out.mass);
    EXPECT_NEAR(after.momentum[0] - before.momentum[0], in.momentum[0] - out.momentum[0], 1e-12 * before.energy);
    EXPECT_NEAR(after.energy - before.energy, in.energy - out.energy, 1e-12 * before.energy);
  }
  // The drift carries mass through the planes.
  dsmc.set_face_tally(nullptr);
  EXPECT_EQ(dsmc.face_tally(), nullptr);
}

TEST(FaceTally, RejectsBadFacesAndGrids) {
  const core::Grid cells({4, 4, 4}, {4.0, 4.0, 4.0});
  FaceTally t(cells, 1.0);
  const core::Grid other({4, 4, 6}, {4.0, 4.0, 6.0});
  EXPECT_THROW(t.select(core::FaceSet::single(other, {2, {0, 0, 5}})), Error);  // not a face of t's grid
  EXPECT_THROW((void)t.flux({0, {1, 0, 0}}), Error);
  EXPECT_THROW((void)t.sum(core::FaceSet::plane(cells, 0, 1)), Error);
  t.select(core::FaceSet::single(cells, {0, {1, 2, 3}}));
  EXPECT_TRUE(t.selected({0, {1, 2, 3}}));
  EXPECT_FALSE(t.selected({0, {1, 3, 2}}));
  EXPECT_FALSE(t.selected({0, {5, 0, 0}}));
  EXPECT_THROW((void)t.inflow(core::FaceSet::single(cells, {0, {1, 2, 3}})), Error);  // unoriented
  ParticleStore s(64);
  FaceTally wrong(core::Grid({2, 2, 2}, {4.0, 4.0, 5.0}), 1.0);
  const core::Rng rng(1);
  EXPECT_THROW(stream(s, cells, DomainBoundaries::all(FaceBoundary::periodic()), 0.1, 1.0, rng, 0, &wrong),
               Error);
}

TEST(OpenFace, RemovesLeavingParticlesAndTalliesThem) {
  const core::Grid cells({2, 2, 2}, {2.0, 2.0, 2.0});
  ParticleStore s(8);
  s.add({1.9, 1.0, 1.0}, {1.0, 0.0, 0.0}, 1);   // leaves through x high
  s.add({1.0, 1.0, 1.0}, {0.1, 0.0, 0.0}, 2);   // stays
  s.add({0.1, 1.0, 0.05}, {0.0, 0.0, -1.0}, 3);  // leaves through z low
  s.add({1.0, 1.9, 1.0}, {0.0, 0.5, 0.0}, 4);   // wraps in y
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::open());
  bc.face[1] = {FaceBoundary::periodic(), FaceBoundary::periodic()};
  EXPECT_NO_THROW(bc.validate());
  FaceTally t(cells, 2.0);
  t.select(core::FaceSet::plane(t.grid(), 0, 2));
  t.select(core::FaceSet::plane(t.grid(), 2, 0));
  const core::Rng rng(1);
  const StreamStats st = stream(s, cells, bc, 0.5, 1.0, rng, 0, &t);
  EXPECT_EQ(st.removed, 2u);
  EXPECT_EQ(st.wraps, 1u);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(t.sum(core::FaceSet::plane(t.grid(), 0, 2)).mass, 2.0);
  EXPECT_EQ(t.sum(core::FaceSet::plane(t.grid(), 0, 2)).momentum[0], 2.0);
  EXPECT_EQ(t.sum(core::FaceSet::plane(t.grid(), 2, 0)).mass, -2.0);
  EXPECT_EQ(t.sum(core::FaceSet::plane(t.grid(), 2, 0)).energy, -1.0);
  // The survivors' recorded cells are right (the sort uses them).
  const CellIndexer indexer(cells);
  s.sort_by_cell(indexer);
  for (std::size_t c = 0; c < 8; ++c)
    for (std::uint32_t i = s.cell_begin(c); i < s.cell_end(c); ++i)
      EXPECT_EQ(indexer.cell_of(s.x(0)[i], s.x(1)[i], s.x(2)[i]), c);
}

TEST(HalfRangeFlux, AtRestIsTheTextbookValue) {
  const double n = 0.3, kT = 1.7, m = 2.0;
  const HalfRangeFlux f = maxwellian_influx(n, kT, m, {0, 0, 0}, 1, 1);
  const double number = n * std::sqrt(kT / (2 * std::numbers::pi * m));
  EXPECT_NEAR(f.number, number, 1e-14);
  EXPECT_NEAR(f.momentum[1], -0.5 * n * kT, 1e-14);  // half the pressure, along −y (inward)
  EXPECT_NEAR(f.energy, 2 * kT * number, 1e-14);
  // A drift along the face: the number flux does not change, the momentum carries it.
  const HalfRangeFlux g = maxwellian_influx(n, kT, m, {0.4, 0, 0}, 1, 1);
  EXPECT_NEAR(g.number, number, 1e-14);
  EXPECT_NEAR(g.momentum[0], m * 0.4 * number, 1e-14);
  // A drift into the domain raises it, out of it lowers it; the sum over the
  // two directions of the net flux is n u.
  const HalfRangeFlux a = maxwellian_influx(n, kT, m, {0.3, 0, 0}, 0, 0);
  const HalfRangeFlux b = maxwellian_influx(n, kT, m, {0.3, 0, 0}, 0, 1);
  EXPECT_NEAR(a.number - b.number, n * 0.3, 1e-14);
  // Net x-momentum flux along +x (those entering at the high face carry
  // negative momentum along −x): n m u² + P.
  EXPECT_NEAR(a.momentum[0] - b.momentum[0], n * m * 0.09 + n * kT, 1e-14);
}

struct InflowResult {
  double z_number, z_momentum_n, z_momentum_t, z_energy;  // (measured − theory)/σ
  double rel_number;
};

// Injects `steps` steps into an empty open box and compares the per-step
// tally of the source face with the analytic flux.
InflowResult measure_inflow(int side, std::array<double, 3> u, bool flux_weighted) {
  const core::Grid cells({3, 2, 2}, {3.0, 2.0, 2.0}, {0.0, -1.0, 0.0});
  DsmcParams gas;
  gas.n_eff = 0.01;
  FaceSourceParams p = FaceSourceParams::whole_face(cells, 0, side);
  p.number_density = 0.5;
  p.gas.k_B_T = 1.3;
  p.gas.velocity = u;
  p.key = 7;
  p.flux_weighted = flux_weighted;
  const FaceSource src(cells, p, gas);
  const DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::open());
  const core::Rng rng(5);
  FaceTally tally(cells, 1.0);
  tally.select(core::FaceSet::plane(tally.grid(), 0, side == 0 ? 0 : 3));
  const double dt = 0.05, area = 4.0;
  const int steps = 4000;
  const int t = 1;  // a tangential component
  std::vector<double> num, pn, pt, en;
  std::uint64_t next_id = 0;
  ParticleStore store(static_cast<std::size_t>(cells.num_cells()));
  for (int s = 0; s < steps; ++s) {
    store.clear();
    tally.reset();
    src.inject(store, dt, static_cast<std::uint32_t>(s), next_id, rng, bc, &tally);
    const FaceFlux f = tally.sum(core::FaceSet::plane(tally.grid(), 0, side == 0 ? 0 : 3));
    // Per unit area and time, physical (× N_ef). The tally is signed along +x:
    // at the high face the injected totals are minus the tally.
    const double w = gas.n_eff / (area * dt);
    const double in = side == 0 ? 1.0 : -1.0;
    num.push_back(in * f.mass * w);
    pn.push_back(in * f.momentum[0] * w);
    pt.push_back(in * f.momentum[t] * w);
    en.push_back(in * f.energy * w);
  }
  const HalfRangeFlux th = maxwellian_influx(p.number_density, p.gas.k_B_T, gas.mass, u, 0, side);
  const auto z = [&](const std::vector<double>& x, double theory) {
    double mean = 0, var = 0;
    for (double v : x) mean += v / static_cast<double>(x.size());
    for (double v : x) var += (v - mean) * (v - mean) / static_cast<double>(x.size() - 1);
    return (mean - theory) / std::sqrt(var / static_cast<double>(x.size()));
  };
  InflowResult r{z(num, th.number), z(pn, th.momentum[0]), z(pt, th.momentum[t]), z(en, th.energy), 0};
  double mean = 0;
  for (double v : num) mean += v / steps;
  r.rel_number = mean / th.number - 1.0;
  std::printf("inflow side %d u = (%.2f, %.2f, %.2f)%s: (measured - theory)/sigma: number %.2f, "
              "normal momentum %.2f, tangential %.2f, energy %.2f\n",
              side, u[0], u[1], u[2], flux_weighted ? "" : " [v_n Maxwellian: broken]", r.z_number,
              r.z_momentum_n, r.z_momentum_t, r.z_energy);
  return r;
}

TEST(FaceSource, InjectsTheOneSidedMaxwellianFluxes) {
  for (int side : {0, 1})
    for (const std::array<double, 3>& u :
         {std::array<double, 3>{0, 0, 0}, {0.6, 0.3, 0}, {-0.5, -0.2, 0.1}}) {
      const InflowResult r = measure_inflow(side, u, true);
      EXPECT_LT(std::fabs(r.z_number), 4.0);
      EXPECT_LT(std::fabs(r.z_momentum_n), 4.0);
      EXPECT_LT(std::fabs(r.z_momentum_t), 4.0);
      EXPECT_LT(std::fabs(r.z_energy), 4.0);
    }
}

TEST(FaceSource, MaxwellianNormalVelocityFails) {
  const InflowResult r = measure_inflow(0, {0, 0, 0}, false);
  // The count is right (it does not depend on the velocities), the fluxes are not.
  EXPECT_LT(std::fabs(r.z_number), 4.0);
  EXPECT_GT(std::fabs(r.z_momentum_n), 4.0);
  EXPECT_GT(std::fabs(r.z_energy), 4.0);
}

TEST(FaceSource, ChapmanEnskogNumberFluxIsMaxwellianTimesMeanGamma) {
  ChapmanEnskogState ce;
  ce.k_B_T = 1.0;
  ce.q = {0.1, 0.05, 0};
  ce.tau = {{{0.2, 0.05, 0}, {0.05, -0.1, 0}, {0, 0, -0.1}}};
  // At rest the heat flux does not change the one-sided number flux; τ_nn does.
  const double n = 0.4;
  const double m = maxwellian_influx(n, 1.0, 1.0, {0, 0, 0}, 0, 0).number;
  EXPECT_NEAR(chapman_enskog_influx_number(n, 1.0, ce, 0, 0), m * (1.0 - 0.5 * 0.2), 1e-14);
  // The source count follows it.
  const core::Grid cells({2, 2, 2}, {2.0, 2.0, 2.0});
  DsmcParams gas;
  gas.n_eff = 0.01;
  FaceSourceParams p = FaceSourceParams::whole_face(cells, 0, 0);
  p.number_density = n;
  p.gas = ce;
  p.key = 3;
  const FaceSource src(cells, p, gas);
  EXPECT_NEAR(src.mean_count(0.1), 0.9 * m * 4.0 * 0.1 / 0.01, 1e-9);
  const core::Rng rng(2);
  std::uint64_t total = 0, next_id = 0;
  ParticleStore store(8);
  const int steps = 2000;
  for (int s = 0; s < steps; ++s) {
    store.clear();
    total += src.inject(store, 0.1, static_cast<std::uint32_t>(s), next_id, rng,
                        DomainBoundaries::all(FaceBoundary::open()), nullptr);
  }
  const double mean = src.mean_count(0.1) * steps;
  EXPECT_LT(std::fabs(static_cast<double>(total) - mean), 4.0 * std::sqrt(mean));
}

TEST(FaceSource, RefusesAPeriodicFace) {
  const core::Grid cells({2, 2, 2}, {2.0, 2.0, 2.0});
  DsmcParams gas;
  gas.n_eff = 0.01;
  FaceSourceParams p = FaceSourceParams::whole_face(cells, 1, 1);
  p.number_density = 0.4;
  p.gas.k_B_T = 1.0;
  const FaceSource src(cells, p, gas);
  const core::Rng rng(2);
  std::uint64_t next_id = 0;
  ParticleStore store(8);
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::open());
  EXPECT_GT(src.inject(store, 0.1, 0, next_id, rng, bc, nullptr) + src.inject(store, 0.1, 1, next_id, rng, bc, nullptr),
            0u);
  bc.face[1][0] = FaceBoundary::periodic();
  bc.face[1][1] = FaceBoundary::periodic();
  try {
    (void)src.inject(store, 0.1, 2, next_id, rng, bc, nullptr);
    ADD_FAILURE() << "a source on a periodic face was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("periodic"), std::string::npos) << e.what();
  }
}

TEST(FaceSource, OpenBoxContentChangesByItsFaceTally) {
  const core::Grid cells({4, 3, 2}, {4.0, 3.0, 2.0});
  DsmcParams gas;
  gas.n_eff = 0.02;
  const DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::open());
  std::vector<FaceSource> sources;
  std::uint64_t key = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      FaceSourceParams p = FaceSourceParams::whole_face(cells, axis, side);
      p.number_density = 0.4;
      p.gas.velocity = {0.2, -0.1, 0.3};
      p.key = key++;
      sources.emplace_back(cells, p, gas);
    }
  FaceTally tally(cells, 1.0);
  for (int axis = 0; axis < 3; ++axis) {
    tally.select(core::FaceSet::plane(tally.grid(), axis, 0));
    tally.select(core::FaceSet::plane(tally.grid(), axis, cells.cells(axis)));
  }
  const core::Rng rng(9);
  ParticleStore store(static_cast<std::size_t>(cells.num_cells()));
  std::uint64_t next_id = 0;
  NtcHardSphere model(gas, cells);
  const CellIndexer indexer(cells);
  for (std::uint32_t step = 0; step < 200; ++step) {
    const ParticleTotals before = totals(store, 1.0);
    tally.reset();
    stream(store, cells, bc, 0.2, 1.0, rng, step, &tally);
    for (const FaceSource& s : sources) s.inject(store, 0.2, step, next_id, rng, bc, &tally);
    store.sort_by_cell(indexer);
    model.collide(store, CollisionContext{cells, rng, step, 0.2});
    const ParticleTotals after = totals(store, 1.0);
    FaceFlux in;
    for (int axis = 0; axis < 3; ++axis) {
      const FaceFlux lo = tally.sum(core::FaceSet::plane(tally.grid(), axis, 0)), hi = tally.sum(core::FaceSet::plane(tally.grid(), axis, cells.cells(axis)));
      in.mass += lo.mass - hi.mass;
      in.energy += lo.energy - hi.energy;
      for (int d = 0; d < 3; ++d) in.momentum[d] += lo.momentum[d] - hi.momentum[d];
    }
    EXPECT_EQ(static_cast<double>(after.count) - static_cast<double>(before.count), in.mass);
    EXPECT_NEAR(after.kinetic_energy - before.kinetic_energy, in.energy, 1e-11 * (1 + after.kinetic_energy));
    for (std::size_t d = 0; d < 3; ++d)
      EXPECT_NEAR(after.momentum[d] - before.momentum[d], in.momentum[d], 1e-11 * (1 + after.kinetic_energy));
  }
  // The box holds about n V / N_ef = 480 particles.
  EXPECT_GT(store.size(), 300u);
}

}  // namespace
}  // namespace fluctus::particles
