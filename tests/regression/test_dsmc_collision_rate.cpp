// The NTC collision rate per particle against the hard-sphere kinetic theory
// value ν_c = n π d² sqrt(2) ⟨v⟩, ⟨v⟩ = sqrt(8 k_B T/(π m)) (docs/theory.md §P1),
// with n the physical density (N N_ef / V). Periodic box of 10³ cells, cell
// = λ/2, Δt = 0.15 mean collision times, 20 particles per cell (N = 20000),
// equilibrium start; 50 warm-up steps (v_r,max settles) then 600 steps in 24
// batches of 25. The observable is the collision count per particle per unit
// time; σ is the standard error of the batch means. Expected: the measured
// rate equals ν_c (N − 1)/N (the mean of N_c(N_c − 1)/N_c over multinomial
// cell counts) within 4σ and within 1%. A variant testing 0.8 times the
// candidates fails both.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "test_dsmc_support.hpp"

namespace fluctus::particles {
namespace {

struct Rate {
  double measured, sigma, theory;
  std::uint64_t collisions;
};

Rate measure(double candidate_scale) {
  const test::Gas gas;
  const core::Grid cells({10, 10, 10}, {10.0, 10.0, 10.0});
  DsmcParams p;
  p.n_eff = gas.n_eff();
  DsmcParams model_params = p;
  // The broken variant: the model sees a smaller N_ef, so it tests fewer
  // candidates, while the theory uses the true density.
  model_params.n_eff *= candidate_scale;
  const core::Rng rng(777);
  Dsmc dsmc(cells, DomainBoundaries::all(FaceBoundary::periodic()), p,
            std::make_unique<NtcHardSphere>(model_params, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = gas.particles_per_cell;
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  const double dt = 0.15 * gas.tau();
  for (int s = 0; s < 50; ++s) dsmc.step(dt);
  const int batches = 24, per_batch = 25;
  const double n_part = static_cast<double>(dsmc.store().size());
  std::vector<double> rate;
  std::uint64_t total = 0;
  for (int b = 0; b < batches; ++b) {
    std::uint64_t c = 0;
    for (int s = 0; s < per_batch; ++s) c += dsmc.step(dt).collisions;
    total += c;
    // Each collision involves two particles.
    rate.push_back(2.0 * static_cast<double>(c) / (n_part * per_batch * dt));
  }
  double mean = 0, var = 0;
  for (double r : rate) mean += r / batches;
  for (double r : rate) var += (r - mean) * (r - mean) / (batches - 1);
  const double kT = test::temperature(dsmc.store());  // conserved: exact in a periodic box
  const double n = n_part * p.n_eff / cells.volume();
  const double mean_speed = std::sqrt(8.0 * kT / std::numbers::pi);
  const double theory = n * std::numbers::pi * std::sqrt(2.0) * mean_speed * (n_part - 1) / n_part;
  return {mean, std::sqrt(var / batches), theory, total};
}

TEST(DsmcCollisionRate, MatchesHardSphereTheory) {
  const Rate r = measure(1.0);
  std::printf("collision rate: %llu collisions, measured %.6f +- %.6f, theory %.6f, ratio %.5f +- %.5f\n",
              static_cast<unsigned long long>(r.collisions), r.measured, r.sigma, r.theory,
              r.measured / r.theory, r.sigma / r.theory);
  EXPECT_LT(std::fabs(r.measured - r.theory), 4 * r.sigma);
  EXPECT_LT(std::fabs(r.measured / r.theory - 1.0), 0.01);
  // The error bar must be small enough for the 1% claim to mean something.
  EXPECT_LT(r.sigma / r.theory, 0.0025);
}

TEST(DsmcCollisionRate, TooFewCandidatesFail) {
  const Rate r = measure(0.8);
  std::printf("candidates x0.8: measured %.6f +- %.6f, theory %.6f, ratio %.5f\n", r.measured,
              r.sigma, r.theory, r.measured / r.theory);
  EXPECT_GT(std::fabs(r.measured - r.theory), 4 * r.sigma);
  EXPECT_GT(std::fabs(r.measured / r.theory - 1.0), 0.01);
}

}  // namespace
}  // namespace fluctus::particles
