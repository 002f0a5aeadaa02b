// Isotropic DSMC (docs/theory.md §P3.2; docs/theory.md "Grid-free particle fluids"):
// an ideal, isotropic gas whose collision rate is set by χ and D alone.
//
// Run: periodic box 16³, D = 1, χ = 1, n = 0.5 (2048 particles), Δt = 0.1
// (0.36 mean free times), 10 000 steps after 200 of warm-up (5000 for the
// broken variants), through Dsmc
// (stream, sort, collide) with the registry's "idsmc". Observables, each
// with batch-means errors (20 batches of 500 steps = 50 time units, ≫ the
// ~10 time-unit decay of the slowest density mode):
//
// (a) collision rate: collisions per step against the exact expectation for
//     uniform, independent positions and Maxwellian velocities,
//     E = N(N−1)/2 · (4π D³/3)/V · ⟨1 − exp(−Γ v_r Δt)⟩, Γ = 3χ/(4D), the
//     average over the relative-speed Maxwellian of variance 2 (k_B T/m)
//     N/(N−1) per component (momentum is fixed); and the candidate count
//     against N(N−1)/2 · (4π D³/3)/V (the ideal pair correlation).
//     Broken: the gas run at χ = 0.95 against the χ = 1 prediction.
// (b) S_ρρ(k) = 1 (in units of ρ m) at every mode of the 8³ sampling cells,
//     via analysis::StructureFactor on the cell counts (one snapshot per
//     10 steps). Broken: the SHSD fluid at the same density, S(k) < 1.
// (c) isotropy: the pressure tensor (Σ m v_a v_b + W_ab/Δt)/V per step has
//     zero off-diagonals and equal diagonals, and the collisional part
//     tr W/(3VΔt) is zero (ideal gas) — each within 4σ; the directions of the
//     candidate pairs' separations are uniform on the sphere (χ² over 80
//     equal-area bins, 79 dof, pass below 79 + 4√158 = 129). Broken: a model
//     that sends 10% of post-collision relative velocities along ±z fails the
//     tensor check; candidates chosen by a grid criterion (|r_d| < D along each
//     axis, a cube) fail the direction χ².
// (d) post-collision directions: 40 000 isolated pairs collided once; the
//     lab-frame direction of g' over 80 equal-area bins and the deflection
//     angle cos χ = ĝ·ĝ' over 20 bins, χ² below mean + 4σ. Broken: the ±z
//     model.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/cell_list.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/isotropic_dsmc.hpp"
#include "fluctus/particles/stochastic_hard_spheres.hpp"

using namespace fluctus;
using namespace fluctus::particles;

namespace {

constexpr double kL = 16.0, kDensity = 0.5, kDt = 0.1;
constexpr int kSteps = 10000, kWarm = 200, kBatches = 20;

// I-DSMC with a deliberate anisotropy: with probability 0.1 the new relative
// velocity points along ±z (what a grid-aligned collision rule would do).
class ZBiasedIdsmc final : public CollisionModel {
 public:
  ZBiasedIdsmc(const DsmcParams& p, const core::Grid& g)
      : gamma_(3.0 * p.chi / (4.0 * p.diameter)), diameter_(p.diameter), cells_(g) {}
  [[nodiscard]] std::string name() const override { return "idsmc-zbiased"; }
  [[nodiscard]] double suggested_dt(double n, double k_B_T, double dt_over_tau) const override {
    return hard_sphere_time_step(n, k_B_T, 1.0, diameter_ * diameter_, dt_over_tau);
  }
  [[nodiscard]] std::size_t bytes_per_cell() const override { return 0; }
  [[nodiscard]] const CollisionVirial* last_virial() const override { return &last_; }
  CollisionStats collide(ParticleStore& s, const CollisionContext& ctx) override {
    // The periodic directions come with the context (Dsmc: from its boundaries).
    if (!list_) list_ = std::make_unique<CellList>(cells_, diameter_, ctx.periodic);
    list_->build(s);
    double* vx = s.v(0);
    double* vy = s.v(1);
    double* vz = s.v(2);
    CollisionStats st;
    last_ = {};
    list_->for_each_pair([&](std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double) {
      ++st.candidates;
      const double g[3] = {vx[i] - vx[j], vy[i] - vy[j], vz[i] - vz[j]};
      const double vr = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
      const std::uint64_t key = pair_stream_id(s.id()[i], s.id()[j]);
      if (ctx.rng.uniform(core::RngPurpose::kTest, key, ctx.step, 0, 0) >= -std::expm1(-gamma_ * vr * ctx.dt)) return;
      double c = 2.0 * ctx.rng.uniform(core::RngPurpose::kTest, key, ctx.step, 0, 1) - 1.0;
      if (ctx.rng.uniform(core::RngPurpose::kTest, key, ctx.step, 0, 3) < 0.1) c = c > 0 ? 1.0 : -1.0;
      const double u_phi = ctx.rng.uniform(core::RngPurpose::kTest, key, ctx.step, 0, 2);
      double v1[3] = {vx[i], vy[i], vz[i]}, v2[3] = {vx[j], vy[j], vz[j]};
      scatter_isotropic(v1, v2, c, u_phi);
      const double r[3] = {rx, ry, rz};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) last_.w[static_cast<std::size_t>(3 * a + b)] += (v1[a] - s.v(a)[i]) * r[b];
      vx[i] = v1[0], vy[i] = v1[1], vz[i] = v1[2], vx[j] = v2[0], vy[j] = v2[1], vz[j] = v2[2];
      ++st.collisions;
    });
    last_.time = ctx.dt;
    last_.sweeps = 1;
    return st;
  }

 private:
  double gamma_, diameter_;
  core::Grid cells_;
  std::unique_ptr<CellList> list_;
  CollisionVirial last_;
};

struct BatchMean {
  std::vector<double> sums = std::vector<double>(kBatches, 0.0);
  std::vector<int> counts = std::vector<int>(kBatches, 0);
  void add(int batch, double x) {
    sums[static_cast<std::size_t>(batch)] += x;
    ++counts[static_cast<std::size_t>(batch)];
  }
  [[nodiscard]] double mean() const {
    double s = 0;
    for (int b = 0; b < kBatches; ++b) s += sums[static_cast<std::size_t>(b)] / counts[static_cast<std::size_t>(b)];
    return s / kBatches;
  }
  [[nodiscard]] double error() const {
    const double m = mean();
    double v = 0;
    for (int b = 0; b < kBatches; ++b) {
      const double d = sums[static_cast<std::size_t>(b)] / counts[static_cast<std::size_t>(b)] - m;
      v += d * d;
    }
    return std::sqrt(v / (kBatches - 1) / kBatches);
  }
};

// Equal-area direction bin on the sphere: 10 bands in cos θ × 8 sectors in φ.
int direction_bin(double x, double y, double z) {
  const double r = std::sqrt(x * x + y * y + z * z);
  const int band = std::min(9, static_cast<int>((z / r + 1.0) * 5.0));
  double phi = std::atan2(y, x);
  if (phi < 0) phi += 2.0 * std::numbers::pi;
  const int sector = std::min(7, static_cast<int>(phi / (2.0 * std::numbers::pi) * 8.0));
  return band * 8 + sector;
}

double chi2_uniform(const std::vector<double>& h) {
  double n = 0;
  for (double x : h) n += x;
  const double e = n / static_cast<double>(h.size());
  double c = 0;
  for (double x : h) c += (x - e) * (x - e) / e;
  return c;
}

// ⟨1 − exp(−c v)⟩ over the Maxwell speed distribution of variance s2 per component.
double mean_acceptance(double c, double s2) {
  const int m = 20000;
  const double vmax = 12.0 * std::sqrt(s2), h = vmax / m;
  double sum = 0, norm = 0;
  for (int i = 0; i <= m; ++i) {
    const double v = i * h, w = (i == 0 || i == m ? 1.0 : (i % 2 ? 4.0 : 2.0)) * v * v * std::exp(-v * v / (2 * s2));
    sum += w * -std::expm1(-c * v);
    norm += w;
  }
  return sum / norm;
}

struct Outcome {
  BatchMean collisions, candidates, p_coll, p_off[3], p_diff[2];
  double expected_collisions = 0, expected_candidates = 0, kT = 0;
  std::vector<double> pair_dirs = std::vector<double>(80, 0.0), cell_pair_dirs = std::vector<double>(80, 0.0);
  double s_mean = 0, s_mean_se = 0, s_low = 0, s_low_se = 0;
  int modes = 0, beyond = 0;
};

Outcome run(const std::string& model, double chi, int steps = kSteps) {
  const core::Grid cells({8, 8, 8}, {kL, kL, kL});
  DsmcParams p;
  p.diameter = 1.0;
  p.chi = chi;
  const core::Rng rng(4242);
  std::unique_ptr<CollisionModel> m;
  if (model == "zbiased") {
    m = std::make_unique<ZBiasedIdsmc>(p, cells);
  } else {
    CollisionModelRegistry reg;
    register_builtin_collision_models(reg);
    m = reg.create(model, p, cells);
  }
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p, std::move(m), rng);
  GasInit g;
  g.num_particles = static_cast<std::uint64_t>(kDensity * kL * kL * kL);
  init_gas(dsmc.store(), cells, g, p.mass, rng, 0, g.num_particles);
  const double N = static_cast<double>(g.num_particles), V = kL * kL * kL;
  Outcome o;
  {
    const ParticleTotals t = totals(dsmc.store(), 1.0);
    double p2 = 0;
    for (double q : t.momentum) p2 += q * q;
    o.kT = 2.0 / 3.0 * (t.kinetic_energy - p2 / (2 * N)) / N;
  }
  const double pairs = N * (N - 1) / 2.0;
  o.expected_candidates = pairs * (4.0 * std::numbers::pi / 3.0) / V;
  o.expected_collisions =
      o.expected_candidates * mean_acceptance(3.0 * 1.0 / 4.0 * kDt, 2.0 * o.kT * N / (N - 1));  // theory at χ = 1

  const core::Decomposition dec(cells, core::Comm::world(), {true, true, true});
  analysis::StructureFactorParams sp;
  sp.pairs = {{"rho", "rho"}};
  sp.expected_snapshots = steps / 10;
  analysis::StructureFactor sk(dec, sp);
  core::Field f = dec.make_field({"rho"}, 0);
  const CellIndexer index(cells);
  const double dV = cells.cell_volume();
  CellList search(cells, 1.0, {true, true, true});
  CellList cube_search(cells, std::sqrt(3.0) * 1.000001, {true, true, true});

  for (int s = 0; s < kWarm; ++s) dsmc.step(kDt);
  for (int s = 0; s < steps; ++s) {
    const int b = s * kBatches / steps;
    const CollisionStats st = dsmc.step(kDt);
    o.collisions.add(b, static_cast<double>(st.collisions));
    o.candidates.add(b, static_cast<double>(st.candidates));
    const ParticleStore& ps = dsmc.store();
    const CollisionVirial& w = *dsmc.model()->last_virial();
    double kin[9] = {0};
    for (std::size_t i = 0; i < ps.size(); ++i)
      for (int a = 0; a < 3; ++a)
        for (int c = a; c < 3; ++c) kin[3 * a + c] += ps.v(a)[i] * ps.v(c)[i];
    auto P = [&](int a, int c) { return (kin[3 * std::min(a, c) + std::max(a, c)] + w.w[static_cast<std::size_t>(3 * a + c)] / kDt) / V; };
    o.p_coll.add(b, w.trace() / (3.0 * V * kDt));
    o.p_off[0].add(b, 0.5 * (P(0, 1) + P(1, 0)));
    o.p_off[1].add(b, 0.5 * (P(0, 2) + P(2, 0)));
    o.p_off[2].add(b, 0.5 * (P(1, 2) + P(2, 1)));
    o.p_diff[0].add(b, P(0, 0) - P(1, 1));
    o.p_diff[1].add(b, P(1, 1) - P(2, 2));
    if (s % 10) continue;
    for (int k = 0; k < 8; ++k)
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) f(0, i, j, k) = 0.0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      const std::uint32_t c = index.cell_of(ps.x(0)[i], ps.x(1)[i], ps.x(2)[i]);
      f(0, static_cast<int>(c % 8), static_cast<int>(c / 8 % 8), static_cast<int>(c / 64)) += 1.0 / dV;
    }
    sk.add_snapshot({analysis::ScalarVariable("rho", f, 0)});
    if (s % 50) continue;
    // Candidate-pair directions; and, the broken variant, those of a grid
    // criterion: pairs within a cube of side 2D (|r_d| < D along every axis,
    // what a cell search without the distance test gives).
    search.build(ps);
    search.for_each_pair([&](std::uint32_t, std::uint32_t, double rx, double ry, double rz, double) {
      o.pair_dirs[static_cast<std::size_t>(direction_bin(rx, ry, rz))] += 1;
    });
    cube_search.build(ps);
    cube_search.for_each_pair([&](std::uint32_t, std::uint32_t, double rx, double ry, double rz, double) {
      if (std::fabs(rx) < 1.0 && std::fabs(ry) < 1.0 && std::fabs(rz) < 1.0)
        o.cell_pair_dirs[static_cast<std::size_t>(direction_bin(rx, ry, rz))] += 1;
    });
  }
  const analysis::StructureFactorEstimate est = sk.estimate();
  const double theory = N / V;  // ρ m with m = 1
  double sum = 0, var = 0;
  o.modes = static_cast<int>(est.num_modes());
  for (std::size_t q = 0; q < est.num_modes(); ++q) {
    const double sv = est.mean(0, q).real() / theory, se = est.standard_error(0, q) / theory;
    if (std::fabs(sv - 1.0) > 4 * se) ++o.beyond;
    sum += sv;
    var += se * se;
  }
  o.s_mean = sum / o.modes;
  o.s_mean_se = std::sqrt(var) / o.modes;
  o.s_low = est.shell_mean(0, 0) / theory;
  o.s_low_se = est.shell_standard_error(0, 0) / theory;
  return o;
}

void print(const char* what, const Outcome& o) {
  std::printf("[idsmc] %s: kT %.5f\n", what, o.kT);
  std::printf("  collisions/step %.4f +- %.4f, theory(chi=1) %.4f -> z = %.2f\n", o.collisions.mean(),
              o.collisions.error(), o.expected_collisions,
              (o.collisions.mean() - o.expected_collisions) / o.collisions.error());
  std::printf("  candidates/step %.4f +- %.4f, ideal %.4f -> z = %.2f\n", o.candidates.mean(), o.candidates.error(),
              o.expected_candidates, (o.candidates.mean() - o.expected_candidates) / o.candidates.error());
  std::printf("  P_coll %.2e +- %.2e (n kT = %.4f); P_xy %.2e +- %.2e, P_xz %.2e +- %.2e, P_yz %.2e +- %.2e\n",
              o.p_coll.mean(), o.p_coll.error(), kDensity * o.kT, o.p_off[0].mean(), o.p_off[0].error(),
              o.p_off[1].mean(), o.p_off[1].error(), o.p_off[2].mean(), o.p_off[2].error());
  std::printf("  P_xx - P_yy %.2e +- %.2e, P_yy - P_zz %.2e +- %.2e\n", o.p_diff[0].mean(), o.p_diff[0].error(),
              o.p_diff[1].mean(), o.p_diff[1].error());
  std::printf("  S_rho_rho/(rho m): %d modes, all-mode mean %.5f +- %.5f, %d beyond 4 sigma; lowest shell %.4f +- %.4f\n",
              o.modes, o.s_mean, o.s_mean_se, o.beyond, o.s_low, o.s_low_se);
  std::printf("  pair-direction chi2 (79 dof): candidates %.1f, cube criterion (broken) %.1f\n", chi2_uniform(o.pair_dirs),
              chi2_uniform(o.cell_pair_dirs));
}

bool isotropic_tensor(const Outcome& o) {
  bool ok = true;
  for (const auto& b : o.p_off) ok = ok && std::fabs(b.mean()) < 4 * b.error();
  for (const auto& b : o.p_diff) ok = ok && std::fabs(b.mean()) < 4 * b.error();
  return ok;
}

constexpr double kChi2Limit79 = 79.0 + 4.0 * 12.5698;  // mean + 4σ of χ² with 79 dof

}  // namespace

TEST(Idsmc, IdealIsotropicGasWithTheExpectedCollisionRate) {
  const Outcome o = run("idsmc", 1.0);
  print("idsmc, chi = 1", o);
  EXPECT_LT(std::fabs(o.collisions.mean() - o.expected_collisions), 4 * o.collisions.error());
  EXPECT_LT(std::fabs(o.candidates.mean() - o.expected_candidates), 4 * o.candidates.error());
  EXPECT_LT(std::fabs(o.p_coll.mean()), 4 * o.p_coll.error());
  EXPECT_TRUE(isotropic_tensor(o));
  EXPECT_EQ(o.beyond, 0);
  EXPECT_LT(std::fabs(o.s_mean - 1.0), 4 * o.s_mean_se);
  EXPECT_LT(std::fabs(o.s_low - 1.0), 4 * o.s_low_se);
  EXPECT_LT(chi2_uniform(o.pair_dirs), kChi2Limit79);
  // Broken variant (same run): a cube criterion instead of |r| < D shows the grid.
  EXPECT_GT(chi2_uniform(o.cell_pair_dirs), kChi2Limit79);
}

TEST(Idsmc, BrokenVariantsFail) {
  // Rate: χ = 0.95 against the χ = 1 prediction.
  const Outcome slow = run("idsmc", 0.95, kSteps / 2);
  print("broken: idsmc at chi = 0.95 vs chi = 1 theory", slow);
  EXPECT_GT(std::fabs(slow.collisions.mean() - slow.expected_collisions), 4 * slow.collisions.error());
  // Isotropy: 10% of collisions along ±z.
  const Outcome z = run("zbiased", 1.0, kSteps / 2);
  print("broken: 10% of post-collision directions along z", z);
  EXPECT_FALSE(isotropic_tensor(z));
  // S(k) = 1: the non-ideal SHSD fluid at the same density fails it.
  const Outcome shsd = run("shsd", 1.0, kSteps / 2);
  print("broken: shsd (non-ideal) against S = 1", shsd);
  EXPECT_GT(std::fabs(shsd.s_low - 1.0), 4 * shsd.s_low_se);
  EXPECT_GT(std::fabs(shsd.p_coll.mean()), 4 * shsd.p_coll.error());
}

TEST(Idsmc, PostCollisionDirectionsAreUniformOnTheSphere) {
  // 40 000 isolated pairs (spacing 3 > D) at separation 0.5, Maxwellian
  // velocities; Δt so large that every pair collides (P = 1 in double).
  auto collide_pairs = [](CollisionModel& model, const core::Grid& g, std::vector<double>& lab,
                          std::vector<double>& deflection) {
    ParticleStore s(1);
    const core::Rng rng(17);
    std::uint64_t id = 0;
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j < 200; ++j) {
        std::array<double, 3> v1{}, v2{};
        for (int d = 0; d < 3; ++d) {
          v1[static_cast<std::size_t>(d)] = rng.normal(core::RngPurpose::kTest, id, 0, 0, static_cast<std::uint32_t>(d));
          v2[static_cast<std::size_t>(d)] = rng.normal(core::RngPurpose::kTest, id + 1, 0, 0, static_cast<std::uint32_t>(d));
        }
        s.add({3.0 * i + 1.0, 3.0 * j + 1.0, 1.5}, v1, id++);
        s.add({3.0 * i + 1.3, 3.0 * j + 1.4, 1.5}, v2, id++);
      }
    std::vector<std::array<double, 3>> g0(s.size() / 2);
    for (std::size_t q = 0; q < g0.size(); ++q)
      for (int d = 0; d < 3; ++d) g0[q][static_cast<std::size_t>(d)] = s.v(d)[2 * q] - s.v(d)[2 * q + 1];
    const CollisionStats st = model.collide(s, CollisionContext{g, rng, 0, 1e6});
    EXPECT_EQ(st.collisions, 40000u);
    for (std::size_t q = 0; q < g0.size(); ++q) {
      double g1[3], dot = 0, n0 = 0, n1 = 0;
      for (int d = 0; d < 3; ++d) {
        g1[d] = s.v(d)[2 * q] - s.v(d)[2 * q + 1];
        dot += g1[d] * g0[q][static_cast<std::size_t>(d)];
        n0 += g0[q][static_cast<std::size_t>(d)] * g0[q][static_cast<std::size_t>(d)];
        n1 += g1[d] * g1[d];
      }
      lab[static_cast<std::size_t>(direction_bin(g1[0], g1[1], g1[2]))] += 1;
      const double c = dot / std::sqrt(n0 * n1);
      deflection[static_cast<std::size_t>(std::min(19, static_cast<int>((c + 1.0) * 10.0)))] += 1;
    }
  };
  const core::Grid g({1, 1, 1}, {600.0, 600.0, 3.0});
  DsmcParams p;
  const double limit20 = 19.0 + 4.0 * std::sqrt(38.0);
  IsotropicDsmc good(p, g);
  std::vector<double> lab(80, 0.0), defl(20, 0.0);
  collide_pairs(good, g, lab, defl);
  std::printf("[idsmc] post-collision directions: lab chi2 %.1f (79 dof, limit %.1f), deflection chi2 %.1f (19 dof, "
              "limit %.1f)\n", chi2_uniform(lab), kChi2Limit79, chi2_uniform(defl), limit20);
  EXPECT_LT(chi2_uniform(lab), kChi2Limit79);
  EXPECT_LT(chi2_uniform(defl), limit20);
  ZBiasedIdsmc bad(p, g);
  std::vector<double> lab_b(80, 0.0), defl_b(20, 0.0);
  collide_pairs(bad, g, lab_b, defl_b);
  std::printf("[idsmc] broken (10%% along z): lab chi2 %.1f, deflection chi2 %.1f\n", chi2_uniform(lab_b),
              chi2_uniform(defl_b));
  EXPECT_GT(chi2_uniform(lab_b), kChi2Limit79);
}
