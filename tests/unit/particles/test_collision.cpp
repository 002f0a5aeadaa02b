// Unit tests of the collision models: one hard-sphere scattering conserves
// momentum and energy to 1e-14 and gives isotropic directions (mean of cos θ
// and cos² θ, χ² of the cos θ histogram; a biased sampler fails the same
// checks); the NTC candidate count with its carried remainder; v_r,max
// updates; independence of the storage order; the registry; the
// octant-reduced unit circle of the azimuth; the models' own state and
// suggested step.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <tuple>
#include <numbers>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/detail/rng_kernels.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/collision_model.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/particle_domain.hpp"
#include "support/temp_dir.hpp"

namespace fluctus::particles {
namespace {

// Isotropy of a sample of cos θ: |mean| < 5 sd (sd = 1/sqrt(3M)),
// |mean cos² − 1/3| < 5 sd (sd = sqrt(4/45 / M)), and χ² of 20 equal bins below
// 45.3 (the 0.9995 quantile of χ² with 19 degrees of freedom).
testing::AssertionResult isotropic(const std::vector<double>& c) {
  const double m = static_cast<double>(c.size());
  double s1 = 0, s2 = 0;
  std::vector<double> bins(20, 0.0);
  for (double x : c) {
    s1 += x;
    s2 += x * x;
    bins[std::min<std::size_t>(19, static_cast<std::size_t>((x + 1.0) * 10.0))] += 1;
  }
  double chi2 = 0;
  for (double b : bins) chi2 += (b - m / 20) * (b - m / 20) / (m / 20);
  const double mean = s1 / m, mean2 = s2 / m;
  if (std::fabs(mean) > 5 / std::sqrt(3 * m)) return testing::AssertionFailure() << "mean cos " << mean;
  if (std::fabs(mean2 - 1.0 / 3.0) > 5 * std::sqrt(4.0 / 45.0 / m))
    return testing::AssertionFailure() << "mean cos^2 " << mean2;
  if (chi2 > 45.3) return testing::AssertionFailure() << "chi2 " << chi2 << " (19 dof)";
  return testing::AssertionSuccess() << "mean " << mean << ", mean2 " << mean2 << ", chi2 " << chi2;
}

// The octant-reduced (cos 2πu, sin 2πu): within 2 ulps of 1 of libm's values
// at the unreduced angle, on random u and on the octant boundaries k/8 (and
// the doubles either side), where the reduction changes branch.
TEST(Collision, UnitCircleMatchesCosAndSinOfTwoPiU) {
  const core::Rng rng(3);
  std::vector<double> us;
  for (int k = 0; k < 20000; ++k) us.push_back(rng.uniform(core::RngPurpose::kTest, k, 0, 0, 0));
  for (int k = 0; k <= 8; ++k) {
    const double b = k / 8.0;
    if (k < 8) us.push_back(b);
    if (k > 0) us.push_back(std::nextafter(b, 0.0));
    if (k < 8) us.push_back(std::nextafter(b, 1.0));
  }
  us.push_back(1e-300);
  double worst = 0;
  for (const double u : us) {
    const auto [c, s] = unit_circle(u);
    // 2π u itself is rounded (relative 2^-53, i.e. up to ~7e-16 absolute near 2π).
    const double phi = 2.0 * std::numbers::pi * u;
    const double tol = 4.0 * std::numeric_limits<double>::epsilon();
    worst = std::max({worst, std::fabs(c - std::cos(phi)), std::fabs(s - std::sin(phi))});
    ASSERT_NEAR(c, std::cos(phi), tol) << "u " << u;
    ASSERT_NEAR(s, std::sin(phi), tol) << "u " << u;
    ASSERT_NEAR(c * c + s * s, 1.0, tol) << "u " << u;
  }
  std::printf("unit_circle: worst |difference| from cos/sin(2 pi u) %.3g\n", worst);
}

// unit_circle_of_word (the NTC loop's) gives unit_circle of the word's open
// uniform (ulp_u + 1/2) 2^-52 bit for bit: random words, and the words at and
// next to every octant boundary and at both ends.
TEST(Collision, UnitCircleOfWordIsUnitCircleOfItsUniform) {
  const core::Rng rng(11);
  std::vector<std::uint64_t> words{0, ~std::uint64_t{0}};
  for (std::uint64_t o = 0; o < 8; ++o) {
    const std::uint64_t b = o << 61;
    for (const std::uint64_t d : {std::uint64_t{0}, std::uint64_t{1} << 12, (std::uint64_t{1} << 12) - 1})
      words.push_back(b + d);
    if (o > 0) words.push_back(b - (std::uint64_t{1} << 12));
  }
  for (std::uint32_t k = 0; k < 20000; ++k) {
    std::uint64_t w01[16], w23[16];
    const std::uint64_t id[16] = {k};
    const std::uint32_t index[16] = {0};
    rng.blocks(core::RngPurpose::kTest, 0, 0, id, index, 1, w01, w23);
    words.push_back(w01[0]);
    words.push_back(w23[0]);
  }
  for (const std::uint64_t w : words) {
    const double u = (static_cast<double>(w >> 12) + 0.5) * 0x1p-52;
    const auto a = unit_circle_of_word(w), b = unit_circle(u);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a[0]), std::bit_cast<std::uint64_t>(b[0])) << "word " << w;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a[1]), std::bit_cast<std::uint64_t>(b[1])) << "word " << w;
  }
}

// The vectorised NTC sweep (AVX-512: eight cells' candidates at once) gives
// bitwise the scalar sweep's states, v_r,max, remainders and counts: cells
// of 0 to ~50 particles (the rank vector, the 32-id kernel and the sort of
// a big cell), v_r,max raised from a low start, and ids below and above 2^32.
TEST(NtcHardSphere, VectorisedSweepGivesTheScalarStates) {
  if (!core::detail::simd_isa_available(core::detail::SimdIsa::kAvx512)) GTEST_SKIP() << "no AVX-512 here";
  for (const std::uint64_t first_id : {std::uint64_t{1000}, std::uint64_t{7} << 32}) {
    const core::Grid cells({6, 5, 4}, {6.0, 5.0, 4.0});
    DsmcParams p;
    p.n_eff = 0.02;
    p.vr_max_init = 0.5;
    const core::Rng rng(17);
    const auto run = [&](bool vectorised) {
      auto model = std::make_unique<NtcHardSphere>(p, cells);
      NtcHardSphere* ntc = model.get();
      ntc->set_vectorised(vectorised);
      auto dsmc = std::make_unique<Dsmc>(cells, DomainBoundaries::all(FaceBoundary::specular()), p,
                                         std::move(model), rng);
      MaxwellianInit init;
      init.particles_per_cell = 12.0;
      init.first_id = first_id;
      init_maxwellian(dsmc->store(), cells, init, p.mass, rng);
      // Crowd two corners: ~50 and ~25 particles in a cell.
      for (std::uint64_t k = 0; k < 60; ++k)
        dsmc->store().add({0.1 + 0.01 * static_cast<double>(k % 7), 0.5, 0.5 + 0.001 * static_cast<double>(k)},
                          {0.3 * std::sin(static_cast<double>(k)), 0.2, -0.1 * static_cast<double>(k % 5)},
                          first_id + 100000 + k);
      std::uint64_t candidates = 0, collisions = 0;
      std::uint32_t most = 0;  // the largest cell the sweep saw
      for (int step = 0; step < 25; ++step) {
        dsmc->stream(0.3);
        dsmc->sort();
        for (std::size_t c = 0; c < dsmc->store().num_cells(); ++c) most = std::max(most, dsmc->store().cell_count(c));
        const CollisionStats st = dsmc->collide(0.3);
        dsmc->set_step_count(dsmc->step_count() + 1);
        candidates += st.candidates;
        collisions += st.collisions;
      }
      return std::make_tuple(std::move(dsmc), ntc, candidates, collisions, most);
    };
    const auto [a, na, ca, ka, most] = run(false);
    const auto [b, nb, cb, kb, most_b] = run(true);
    EXPECT_GT(ka, 1000u);
    EXPECT_EQ(ca, cb);
    EXPECT_EQ(ka, kb);
    const ParticleStore& sa = a->store();
    const ParticleStore& sb = b->store();
    ASSERT_EQ(sa.size(), sb.size());
    for (std::size_t i = 0; i < sa.size(); ++i) {
      ASSERT_EQ(sa.id()[i], sb.id()[i]) << "slot " << i;
      for (int d = 0; d < 3; ++d) {
        ASSERT_EQ(std::bit_cast<std::uint64_t>(sa.x(d)[i]), std::bit_cast<std::uint64_t>(sb.x(d)[i])) << "slot " << i;
        ASSERT_EQ(std::bit_cast<std::uint64_t>(sa.v(d)[i]), std::bit_cast<std::uint64_t>(sb.v(d)[i])) << "slot " << i;
      }
    }
    for (std::size_t c = 0; c < na->vr_max().size(); ++c) {
      ASSERT_EQ(std::bit_cast<std::uint64_t>(na->vr_max()[c]), std::bit_cast<std::uint64_t>(nb->vr_max()[c]));
      ASSERT_EQ(std::bit_cast<std::uint64_t>(na->remainder()[c]), std::bit_cast<std::uint64_t>(nb->remainder()[c]));
    }
    EXPECT_GT(most, 32u);
    std::printf("[ntc] ids from %llu: %llu candidates, %llu collisions, largest cell %u, bitwise equal\n",
                static_cast<unsigned long long>(first_id), static_cast<unsigned long long>(ca),
                static_cast<unsigned long long>(ka), most);
  }
}

TEST(ScatterIsotropic, ConservesMomentumAndEnergyTo1e14) {
  const core::Rng rng(5);
  for (std::uint32_t k = 0; k < 10000; ++k) {
    double v1[3], v2[3];
    for (std::uint32_t d = 0; d < 3; ++d) {
      v1[d] = 3 * rng.normal(core::RngPurpose::kTest, k, 0, 0, d) + 1.0;
      v2[d] = 3 * rng.normal(core::RngPurpose::kTest, k, 0, 0, d + 3);
    }
    const double p0[3] = {v1[0] + v2[0], v1[1] + v2[1], v1[2] + v2[2]};
    const double e0 = v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2] + v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2];
    scatter_isotropic(v1, v2, 2 * rng.uniform(core::RngPurpose::kTest, k, 1, 0, 0) - 1,
                      rng.uniform(core::RngPurpose::kTest, k, 1, 0, 1));
    const double e1 = v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2] + v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2];
    for (int d = 0; d < 3; ++d) ASSERT_NEAR(v1[d] + v2[d], p0[d], 1e-14 * std::sqrt(e0));
    ASSERT_NEAR(e1, e0, 1e-14 * e0);
  }
}

// A 2-particle cell with v_r,max = |g| and about 1.5 candidates per step: every
// candidate is accepted. After each step the pair is reset to g = (0, 0, 2).
std::vector<double> model_cos_theta(std::size_t samples) {
  const core::Grid g({1, 1, 1}, {1.0, 1.0, 1.0});
  DsmcParams p;
  p.vr_max_init = 2.0;
  // candidates = 2 * n_eff pi d^2 dt / (2 V) * vr_max = 1.5 with dt = 1.
  p.n_eff = 1.5 / (2.0 * std::numbers::pi);
  NtcHardSphere model(p, g);
  ParticleStore s(1);
  s.add({0.5, 0.5, 0.5}, {0, 0, 1}, 10);
  s.add({0.4, 0.5, 0.5}, {0, 0, -1}, 20);
  s.sort_by_cell(CellIndexer(g));
  const core::Rng rng(99);
  std::vector<double> out;
  for (std::uint32_t step = 0; out.size() < samples; ++step) {
    s.v(0)[0] = s.v(1)[0] = s.v(0)[1] = s.v(1)[1] = 0.0;
    s.v(2)[0] = 1.0;
    s.v(2)[1] = -1.0;
    const CollisionStats st = model.collide(s, {g, rng, step, 1.0});
    if (st.collisions == 0) continue;
    EXPECT_EQ(st.collisions, st.candidates);
    const double gz = s.v(2)[0] - s.v(2)[1];
    const double gm = std::hypot(s.v(0)[0] - s.v(0)[1], s.v(1)[0] - s.v(1)[1], gz);
    EXPECT_NEAR(gm, 2.0, 1e-14);
    out.push_back(gz / gm);
  }
  return out;
}

TEST(NtcHardSphere, PostCollisionDirectionsAreIsotropic) {
  // 40000 collisions: sd of mean cos = 0.0029.
  const std::vector<double> c = model_cos_theta(40000);
  EXPECT_TRUE(isotropic(c));
  // Broken variants fail the same check: cos θ = U (forward only) and a
  // direction uniform in θ rather than in cos θ.
  std::vector<double> forward, uniform_theta;
  const core::Rng rng(4);
  for (std::uint32_t k = 0; k < 40000; ++k) {
    const double u = rng.uniform(core::RngPurpose::kTest, k, 0, 0, 0);
    forward.push_back(u);
    uniform_theta.push_back(std::cos(std::numbers::pi * u));
  }
  EXPECT_FALSE(isotropic(forward));
  EXPECT_FALSE(isotropic(uniform_theta));
}

TEST(NtcHardSphere, CellCollisionsConserveMomentumAndEnergy) {
  const core::Grid g({2, 2, 2}, {2.0, 2.0, 2.0});
  DsmcParams p;
  p.n_eff = 0.05;
  NtcHardSphere model(p, g);
  ParticleStore s(8);
  const core::Rng rng(8);
  for (std::uint64_t k = 0; k < 400; ++k)
    s.add({2 * rng.uniform(core::RngPurpose::kTest, k, 0, 0, 0), 2 * rng.uniform(core::RngPurpose::kTest, k, 0, 0, 1),
           2 * rng.uniform(core::RngPurpose::kTest, k, 0, 0, 2)},
          {rng.normal(core::RngPurpose::kTest, k, 0, 1, 0) + 0.3, rng.normal(core::RngPurpose::kTest, k, 0, 1, 1),
           2 * rng.normal(core::RngPurpose::kTest, k, 0, 1, 2)},
          k);
  s.sort_by_cell(CellIndexer(g));
  const ParticleTotals t0 = totals(s, 1.0);
  std::uint64_t coll = 0;
  for (std::uint32_t step = 0; step < 20; ++step) coll += model.collide(s, {g, rng, step, 0.5}).collisions;
  EXPECT_GT(coll, 1000u);
  const ParticleTotals t1 = totals(s, 1.0);
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(t1.momentum[d], t0.momentum[d], 1e-14 * 400 * 2);
  EXPECT_NEAR(t1.kinetic_energy, t0.kinetic_energy, 1e-14 * t0.kinetic_energy);
}

TEST(NtcHardSphere, CandidateCountCarriesTheRemainder) {
  // One cell, N = 7: M = 7 * 6 * n_eff pi d^2 vr_max dt / (2 V) per step, fractional.
  const core::Grid g({1, 1, 1}, {2.0, 1.0, 1.0});
  DsmcParams p;
  p.n_eff = 0.013;
  p.diameter = 1.1;
  p.vr_max_init = 1e3;  // no pair exceeds it: v_r,max stays fixed
  NtcHardSphere model(p, g);
  ParticleStore s(1);
  for (std::uint64_t k = 0; k < 7; ++k) s.add({0.1 * k, 0.5, 0.5}, {0.1 * k, 0, 0}, k);
  s.sort_by_cell(CellIndexer(g));
  const core::Rng rng(1);
  const double m = 7.0 * 6.0 * p.n_eff * std::numbers::pi * 1.21 * 1e3 * 0.01 / (2.0 * 2.0);
  std::uint64_t total = 0;
  for (std::uint32_t step = 0; step < 1000; ++step) {
    const CollisionStats st = model.collide(s, {g, rng, step, 0.01});
    EXPECT_TRUE(st.candidates == static_cast<std::uint64_t>(std::floor(m)) ||
                st.candidates == static_cast<std::uint64_t>(std::floor(m)) + 1);
    total += st.candidates;
  }
  EXPECT_NEAR(static_cast<double>(total), 1000 * m, 1.0);
  EXPECT_NEAR(model.remainder()[0], 1000 * m - static_cast<double>(total), 1e-9);
  EXPECT_EQ(model.vr_max()[0], 1e3);
}

TEST(NtcHardSphere, VrMaxRisesToTheLargestCandidate) {
  const core::Grid g({1, 1, 1}, {1.0, 1.0, 1.0});
  DsmcParams p;
  p.vr_max_init = 0.1;
  p.n_eff = 1.0;
  NtcHardSphere model(p, g);
  ParticleStore s(1);
  s.add({0.5, 0.5, 0.5}, {3.0, 0, 0}, 0);
  s.add({0.5, 0.5, 0.5}, {-1.0, 0, 0}, 1);
  s.sort_by_cell(CellIndexer(g));
  const core::Rng rng(1);
  for (std::uint32_t step = 0; step < 200; ++step) (void)model.collide(s, {g, rng, step, 0.5});
  EXPECT_DOUBLE_EQ(model.vr_max()[0], 4.0);  // |g| of the only pair, never changed by collisions
}

TEST(NtcHardSphere, ResultDoesNotDependOnStorageOrder) {
  const core::Grid g({3, 1, 1}, {3.0, 1.0, 1.0});
  DsmcParams p;
  p.n_eff = 0.2;
  const core::Rng rng(21);
  std::map<std::uint64_t, std::array<double, 3>> result[2];
  for (int variant = 0; variant < 2; ++variant) {
    ParticleStore s(3);
    for (int q = 0; q < 60; ++q) {
      const std::uint64_t k = variant == 0 ? q : 59 - q;
      s.add({3 * rng.uniform(core::RngPurpose::kTest, k, 0, 0, 0), 0.5, 0.5},
            {rng.normal(core::RngPurpose::kTest, k, 0, 1, 0), rng.normal(core::RngPurpose::kTest, k, 0, 1, 1),
             rng.normal(core::RngPurpose::kTest, k, 0, 1, 2)},
            k);
    }
    s.sort_by_cell(CellIndexer(g));
    NtcHardSphere model(p, g);
    for (std::uint32_t step = 0; step < 5; ++step) (void)model.collide(s, {g, rng, step, 1.0});
    for (std::size_t i = 0; i < s.size(); ++i) result[variant][s.id()[i]] = {s.v(0)[i], s.v(1)[i], s.v(2)[i]};
  }
  EXPECT_EQ(result[0], result[1]);
}

TEST(CollisionModelRegistry, CreatesBuiltinsByNameAndRejectsUnknown) {
  CollisionModelRegistry reg;
  register_builtin_collision_models(reg);
  EXPECT_EQ(reg.names(), (std::vector<std::string>{"dsmc", "idsmc", "shsd"}));
  const core::Grid g({2, 2, 2}, {1.0, 1.0, 1.0});
  const auto m = reg.create("dsmc", DsmcParams{}, g);
  EXPECT_EQ(m->name(), "dsmc");
  EXPECT_EQ(m->bytes_per_cell(), 16u);
  try {
    (void)reg.create("vss", DsmcParams{}, g);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kConfig);
    EXPECT_NE(std::string(e.what()).find("known: dsmc"), std::string::npos);
  }
  EXPECT_THROW(register_builtin_collision_models(reg), Error);
  ParticleStore unsorted(8);
  const core::Rng rng(1);
  auto model = reg.create("dsmc", DsmcParams{}, g);
  EXPECT_THROW((void)model->collide(unsorted, {g, rng, 0, 1.0}), Error);
}

// The models own their per-cell state: NtcHardSphere's v_r,max and remainders
// go to a checkpoint group and come back into a fresh model bitwise (keyed by
// global cell id); a group without them is refused; the grid-free models have
// none. The suggested step is the hard-sphere one with σ² = d² (dsmc) or χ D²
// (idsmc, shsd), and only the grid-free models need one molecule per particle.
TEST(CollisionModel, OwnsItsStateAndSuggestsTheStep) {
  const test::TempDir dir("model_state", core::Comm::world());
  const core::Grid hydro({4, 3, 1}, {4.0, 3.0, 1.0});
  const core::Decomposition dec(hydro, core::Comm::world(), {true, true, true});
  const ParticleDomain domain(dec);
  DsmcParams p;
  p.n_eff = 3.0;
  p.vr_max_init = 4.0;
  Dsmc gas(domain, DomainBoundaries::all(FaceBoundary::periodic()), p,
           std::make_unique<NtcHardSphere>(p, domain.local_cells()), core::Rng(5));
  GasInit g;
  g.num_particles = 240;
  init_gas(gas.store(), domain.global_cells(), g, p.mass, core::Rng(5), 0, g.num_particles);
  gas.sort();
  for (int s = 0; s < 3; ++s) (void)gas.step(0.3);
  const auto& ntc = dynamic_cast<const NtcHardSphere&>(*gas.model());
  const std::string path = dir.path() + "/state.h5";
  {
    io::H5File f = io::H5File::create(path, core::Comm::world());
    f.create_group("/m");
    gas.model()->save(f, "/m", domain);
    f.commit();
  }
  NtcHardSphere fresh(p, domain.local_cells());
  const io::H5File f = io::H5File::open(path, core::Comm::world());
  fresh.restore(f, "/m", domain);
  ASSERT_EQ(fresh.vr_max().size(), 12u);
  int changed = 0;
  for (std::size_t c = 0; c < 12; ++c) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(fresh.vr_max()[c]), std::bit_cast<std::uint64_t>(ntc.vr_max()[c]));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(fresh.remainder()[c]), std::bit_cast<std::uint64_t>(ntc.remainder()[c]));
    changed += ntc.remainder()[c] != 0.0 ? 1 : 0;
  }
  EXPECT_GT(changed, 0);  // the state is not the initial one
  EXPECT_THROW(fresh.restore(f, "/nothing", domain), Error);

  CollisionModelRegistry r;
  register_builtin_collision_models(r);
  p.diameter = 0.8;
  p.chi = 0.5;
  const auto dsmc = r.create("dsmc", p, domain.local_cells());
  const auto idsmc = r.create("idsmc", p, domain.local_cells());
  const auto shsd = r.create("shsd", p, domain.local_cells());
  EXPECT_EQ(dsmc->suggested_dt(0.2, 1.5, 0.25), hard_sphere_time_step(0.2, 1.5, 1.0, 0.8 * 0.8, 0.25));
  EXPECT_EQ(idsmc->suggested_dt(0.2, 1.5, 0.25), hard_sphere_time_step(0.2, 1.5, 1.0, 0.5 * 0.8 * 0.8, 0.25));
  EXPECT_EQ(shsd->suggested_dt(0.2, 1.5, 0.25), idsmc->suggested_dt(0.2, 1.5, 0.25));
  // τ = λ/⟨v⟩ by hand: λ = 1/(√2 π n σ²), ⟨v⟩ = sqrt(8 k_B T/(π m)).
  const double tau = 1.0 / (std::sqrt(2.0) * std::numbers::pi * 0.2 * 0.64) / std::sqrt(8.0 * 1.5 / std::numbers::pi);
  EXPECT_NEAR(dsmc->suggested_dt(0.2, 1.5, 0.25), 0.25 * tau, 1e-14 * tau);
  EXPECT_FALSE(dsmc->one_molecule_per_particle());
  EXPECT_TRUE(idsmc->one_molecule_per_particle());
  EXPECT_TRUE(shsd->one_molecule_per_particle());
}

}  // namespace
}  // namespace fluctus::particles
