// The particle stress sampler (docs/theory.md, "Stress, heat flux and pressure
// of the particle fluid"):
// - the kinetic P_ab and q_a of a hydro cell are the moments of the peculiar
//   velocities c = v − u (u the cell's mean velocity), computed directly, to
//   round-off; the flight value is the mean of the moments before and after
//   the collisions; a uniform drift changes neither P nor q;
// - the per-cell collisional transfer of I-DSMC and SHSD adds up over the
//   cells to the model's CollisionVirial, every sweep (one rank), momentum
//   and energy parts;
// - the averages of a steady gas are those of the instantaneous samples.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/boundary.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/isotropic_dsmc.hpp"
#include "fluctus/particles/stochastic_hard_spheres.hpp"
#include "fluctus/particles/stress_sampler.hpp"

namespace fluctus::particles {
namespace {

// P_ab, q_a of the particles of hydro cell (0, J, 0) of a 1 × 2 × 1 hydro grid, directly.
void direct(const ParticleStore& s, double ymid, int J, double m, double w_over_V, double P[3][3], double q[3]) {
  double n = 0, u[3] = {0, 0, 0};
  for (std::size_t i = 0; i < s.size(); ++i)
    if ((s.x(1)[i] >= ymid) == (J == 1)) {
      n += 1;
      for (int a = 0; a < 3; ++a) u[a] += s.v(a)[i];
    }
  for (double& x : u) x /= n;
  for (int a = 0; a < 3; ++a) {
    q[a] = 0;
    for (int b = 0; b < 3; ++b) P[a][b] = 0;
  }
  for (std::size_t i = 0; i < s.size(); ++i) {
    if ((s.x(1)[i] >= ymid) != (J == 1)) continue;
    const double c[3] = {s.v(0)[i] - u[0], s.v(1)[i] - u[1], s.v(2)[i] - u[2]};
    const double c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    for (int a = 0; a < 3; ++a) {
      q[a] += w_over_V * 0.5 * m * c2 * c[a];
      for (int b = 0; b < 3; ++b) P[a][b] += w_over_V * m * c[a] * c[b];
    }
  }
}

TEST(StressSampler, KineticPartsArePeculiarMoments) {
  const core::Grid hydro({1, 2, 1}, {2.0, 4.0, 1.5});
  core::Decomposition dec(hydro, core::Comm(MPI_COMM_SELF), {true, true, true});
  const core::Grid cells({1, 4, 1}, {2.0, 4.0, 1.5});  // refinement 2 along y
  const double m = 1.7, n_eff = 3.0;
  ParticleStore s(4);
  MaxwellianInit init;
  init.particles_per_cell = 30;
  init.velocity = {0.7, -0.4, 1.1};  // a drift (Galilean: P, q unchanged)
  init.k_B_T = 1.3;
  init_maxwellian(s, cells, init, m, core::Rng(5));
  // A skewed, sheared distribution so that q and P_ab ≠ 0.
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.v(0)[i] += 0.3 * s.v(1)[i] + 0.2 * s.v(1)[i] * s.v(1)[i];
    s.v(2)[i] += 0.1 * s.v(0)[i] * s.v(0)[i];
  }
  s.sort_by_cell(CellIndexer(cells));
  StressSampler st(dec, cells, {1, 2, 1}, m, n_eff);
  st.pre_collision(s);
  st.post_collision(s, 0.1, false);
  const double wV = n_eff / hydro.cell_volume();
  for (int J = 0; J < 2; ++J) {
    double P[3][3], q[3];
    direct(s, 2.0, J, m, wV, P, q);
    const core::Field& f = st.instantaneous();
    const int pair[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    for (int p = 0; p < 6; ++p)
      EXPECT_NEAR(f(p, 0, J, 0), P[pair[p][0]][pair[p][1]], 1e-12 * P[0][0]) << "P " << p << " cell " << J;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(f(6 + a, 0, J, 0), q[a], 1e-11 * P[0][0]) << "q " << a << " cell " << J;
    EXPECT_NEAR(f(9, 0, J, 0), (P[0][0] + P[1][1] + P[2][2]) / 3, 1e-12 * P[0][0]);
    EXPECT_GT(std::abs(q[1]), 1e-3 * P[0][0]);  // not trivially 0
  }
  // The flight value is the mean of the moments before and after: with the
  // post-collision velocities scaled about the mean, P and q move half way.
  ParticleStore t = s;
  for (std::size_t i = 0; i < t.size(); ++i) t.v(0)[i] = 2.0 * t.v(0)[i];
  StressSampler half(dec, cells, {1, 2, 1}, m, n_eff);
  half.pre_collision(s);
  half.post_collision(t, 0.1, false);
  StressSampler after(dec, cells, {1, 2, 1}, m, n_eff);
  after.pre_collision(t);
  after.post_collision(t, 0.1, false);
  for (int J = 0; J < 2; ++J)
    EXPECT_NEAR(half.instantaneous()(1, 0, J, 0),
                0.5 * (st.instantaneous()(1, 0, J, 0) + after.instantaneous()(1, 0, J, 0)),
                1e-12 * st.instantaneous()(0, 0, J, 0));
  // Averages of one sample are the sample; the snapshot average is the post-collision one.
  half.accumulate();
  const core::Field a = half.averages(false), b = half.averages(true);
  for (int J = 0; J < 2; ++J) {
    EXPECT_NEAR(a(1, 0, J, 0), half.instantaneous()(1, 0, J, 0), 1e-12 * st.instantaneous()(0, 0, J, 0));
    EXPECT_NEAR(b(1, 0, J, 0), after.instantaneous()(1, 0, J, 0), 1e-12 * st.instantaneous()(0, 0, J, 0));
  }
}

template <class Model>
void check_cells_add_up_to_the_virial() {
  const core::Grid hydro({3, 2, 2}, {6.0, 4.0, 4.0});
  core::Decomposition dec(hydro, core::Comm(MPI_COMM_SELF), {true, true, true});
  const core::Grid cells = hydro;
  DsmcParams p;
  p.n_eff = 1.0;
  p.diameter = 1.0;
  p.chi = 1.0;
  const core::Rng rng(17);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p, std::make_unique<Model>(p, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = 60;
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  dsmc.sort();
  StressSampler st(dec, cells, {1, 1, 1}, p.mass, p.n_eff), kinetic(dec, cells, {1, 1, 1}, p.mass, p.n_eff);
  ASSERT_TRUE(dsmc.model()->record_cell_virial(&st.virial()));
  for (int step = 0; step < 5; ++step) {
    dsmc.stream(0.2);
    dsmc.sort();
    st.pre_collision(dsmc.store());
    kinetic.pre_collision(dsmc.store());
    (void)dsmc.collide(0.2);
    // Σ_cells W_ab, U_b = the sweep's W_ab (and U, from the velocities' energy change).
    const CollisionVirial& w = *dsmc.model()->last_virial();
    double sum[12] = {};
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 3; ++i)
          for (int v = 0; v < CellVirial::kValues; ++v) sum[v] += st.virial().cell(i, j, k)[v];
    for (int v = 0; v < 9; ++v)
      EXPECT_NEAR(sum[v], w.w[static_cast<std::size_t>(v)], 1e-12 * (std::abs(w.trace()) + 1.0)) << v;
    EXPECT_NE(sum[0], 0.0);
    EXPECT_NE(sum[9], 0.0);
    // The cells' collisional pressure (with the virial minus without) is tr W/(3 V Δt) in total.
    st.post_collision(dsmc.store(), 0.2, true);
    kinetic.post_collision(dsmc.store(), 0.2, false);
    double pc = 0;
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 3; ++i)
          pc += (st.instantaneous()(9, i, j, k) - kinetic.instantaneous()(9, i, j, k)) * hydro.cell_volume();
    EXPECT_NEAR(pc, p.n_eff * w.trace() / (3.0 * 0.2), 1e-10 * (std::abs(pc) + 1.0));
    for (int v = 0; v < CellVirial::kValues; ++v) EXPECT_EQ(st.virial().cell(1, 1, 1)[v], 0.0);  // cleared
    dsmc.set_step_count(static_cast<std::uint64_t>(step + 1));
  }
}

TEST(StressSampler, IdsmcCellsAddUpToTheVirial) { check_cells_add_up_to_the_virial<IsotropicDsmc>(); }
TEST(StressSampler, ShsdCellsAddUpToTheVirial) { check_cells_add_up_to_the_virial<StochasticHardSpheres>(); }

}  // namespace
}  // namespace fluctus::particles
