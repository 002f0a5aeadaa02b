// Equilibrium across the hybrid's interface: a periodic row of 16 hydro cells
// (Δx = λ = 1, cross-section 2 x 2, n = 0.225, k_B T = 1, 100 particles per
// cell so N_ef = 0.009), a 4-cell DSMC patch in the middle (cells 6-9, the
// reservoir cells 5 and 10), Δt = 0.05, K = 1; 30000 steps after 1000 of
// warm-up, sampled every other step, in 15 batches (σ: the batch spread).
// - Fluctuating hybrid: in every cell the mean ρ and T within 1% of the run's
//   mean density and cell temperature, at 4σ (|offset| < 1% + 4σ: the paper's
//   interface bias bound; the
//   initial patch fill moves the box's mean by its Poisson noise, so the
//   references are the run's own mass over the volume and mean cell
//   temperature; the measured offsets are printed), and the variances of ρ, v_x and T within 4σ of the equilibrium
//   values (1 − 1/16) N_ef (ρ m/ΔV, k_BT/(ρΔV), k_BT²/(ρ c_v ΔV)) (particles:
//   Poisson counts; continuum: the same through the sqrt(N_ef) noise; the
//   factor is the conserved k = 0 mode's share).
// - Broken: continuum noise ×1.1 (variances ×1.21) fails in the bulk.
// - Deterministic hybrid (noise off): the continuum bulk is quiet and the
//   variance of ρ in the patch cells next to the interface dips below the
//   equilibrium value (fluctuations leak into a continuum that damps them).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "batch_estimate.hpp"
#include "fluctus/llns/params.hpp"
#include "support/hybrid_case.hpp"

namespace fluctus {
namespace {

constexpr int kCells = 16, kWarm = 1000, kSteps = 30000, kEvery = 2, kBatches = 15;
constexpr double kRho = 0.2250790790392765, kT = 1.0, kDV = 4.0, kPpc = 100.0;

std::string deck(bool noise) {
  return std::string("[run]\nsteps = 1\ndt = 0.05\nseed = 11\n") +
         "[grid]\ncells = [16, 1, 1]\nlength = [16.0, 2.0, 2.0]\n"
         "[continuum]\ndensity = 0.2250790790392765\ntemperature = 1.0\nnoise = " +
         (noise ? "true" : "false") +
         "\n[particles]\ndensity = 0.2250790790392765\nparticles_per_cell = 100\n"
         "[hybrid]\npatch_lo = [6, 0, 0]\npatch_n = [4, 1, 1]\n";
}

struct CellStats {
  test::BatchEstimate rho, T, var_rho, var_v, var_T;
  double rho_ref = kRho, T_ref = kT;  ///< the run's mean density and mean cell k_B T
};

std::vector<CellStats> measure(bool noise, double noise_factor) {
  test::HybridCase c(deck(noise), [&](sim::HybridDeck& d) { d.continuum.params.noise_scale *= noise_factor; });
  c.run(0, kWarm);
  const int per_batch = kSteps / kEvery / kBatches;
  // batch, cell: sums of ρ, ρ², v, v², T, T²
  std::vector<std::array<double, 6>> s(static_cast<std::size_t>(kBatches * kCells));
  std::int64_t step = kWarm;
  for (int b = 0; b < kBatches; ++b)
    for (int n = 0; n < per_batch; ++n) {
      c.run(step, step + kEvery);
      step += kEvery;
      const core::Field& U = c.hybrid->state();
      for (int i = 0; i < kCells; ++i) {
        const double rho = U(llns::kRho, i, 0, 0), v = U(llns::kJx, i, 0, 0) / rho;
        const double u2 = v * v + std::pow(U(llns::kJy, i, 0, 0) / rho, 2) + std::pow(U(llns::kJz, i, 0, 0) / rho, 2);
        const double T = (2.0 / 3.0) * (U(llns::kEnergy, i, 0, 0) / rho - 0.5 * u2);
        auto& a = s[static_cast<std::size_t>(b * kCells + i)];
        a[0] += rho, a[1] += rho * rho, a[2] += v, a[3] += v * v, a[4] += T, a[5] += T * T;
      }
    }
  std::vector<CellStats> out(kCells);
  for (int i = 0; i < kCells; ++i) {
    const auto at = [&](int b) { return s[static_cast<std::size_t>(b * kCells + i)]; };
    const double N = per_batch;
    const auto var = [N](double x, double x2) { return x2 / N - (x / N) * (x / N); };
    CellStats& st = out[static_cast<std::size_t>(i)];
    st.rho = test::batch_estimate(kBatches, [&](int b) { return at(b)[0] / N; });
    st.T = test::batch_estimate(kBatches, [&](int b) { return at(b)[4] / N; });
    st.var_rho = test::batch_estimate(kBatches, [&](int b) { return var(at(b)[0], at(b)[1]); });
    st.var_v = test::batch_estimate(kBatches, [&](int b) { return var(at(b)[2], at(b)[3]); });
    st.var_T = test::batch_estimate(kBatches, [&](int b) { return var(at(b)[4], at(b)[5]); });
  }
  // The references: the run's mean density (its conserved mass over the
  // volume) and the mean over every cell of the cell temperature.
  const coupling::Totals tot = c.hybrid->totals();
  double T_mean = 0;
  for (const CellStats& st : out) T_mean += st.T.mean / kCells;
  for (CellStats& st : out) {
    st.rho_ref = tot.mass / (kCells * kDV);
    st.T_ref = T_mean;
  }
  return out;
}

// Equilibrium variances per cell (m = 1, c_v = 3/2), times 1 − 1/16: the
// box's mass, momentum and energy are conserved, so its k = 0 mode does not
// fluctuate and each cell's variance lacks that mode's share.
const double n_eff = kRho * kDV / kPpc, kModes = 1.0 - 1.0 / kCells;
const double kVarRho = kModes * n_eff * kRho / kDV, kVarV = kModes * n_eff * kT / (kRho * kDV),
             kVarT = kModes * n_eff * kT * kT / (kRho * 1.5 * kDV);

const char* where(int i) { return i >= 6 && i <= 9 ? (i == 6 || i == 9 ? "patch edge" : "patch") : (i == 5 || i == 10 ? "next to patch" : "bulk"); }

double max_variance_z(const std::vector<CellStats>& st, bool bulk_only, const char* label) {
  double zmax = 0;
  for (int i = 0; i < kCells; ++i) {
    const CellStats& c = st[static_cast<std::size_t>(i)];
    const double zr = (c.var_rho.mean - kVarRho) / c.var_rho.sigma, zv = (c.var_v.mean - kVarV) / c.var_v.sigma,
                 zt = (c.var_T.mean - kVarT) / c.var_T.sigma;
    std::printf("%s cell %2d (%-13s): rho/rho0-1 %+.4f+-%.4f T/T0-1 %+.4f+-%.4f | var rho/eq %.3f+-%.3f v %.3f+-%.3f T %.3f+-%.3f\n",
                label, i, where(i), c.rho.mean / c.rho_ref - 1, c.rho.sigma / c.rho_ref, c.T.mean / c.T_ref - 1,
                c.T.sigma / c.T_ref, c.var_rho.mean / kVarRho,
                c.var_rho.sigma / kVarRho, c.var_v.mean / kVarV, c.var_v.sigma / kVarV, c.var_T.mean / kVarT,
                c.var_T.sigma / kVarT);
    if (bulk_only && std::string(where(i)) != "bulk") continue;
    zmax = std::max({zmax, std::fabs(zr), std::fabs(zv), std::fabs(zt)});
  }
  return zmax;
}

TEST(HybridEquilibrium, MeansAndVariancesAcrossTheInterface) {
  const std::vector<CellStats> st = measure(true, 1.0);
  const double z = max_variance_z(st, false, "fluctuating");
  EXPECT_LT(z, 4.0);
  for (int i = 0; i < kCells; ++i) {
    const CellStats& c = st[static_cast<std::size_t>(i)];
    // A bias above 1% is rejected when the offset exceeds 1% + 4σ (σ of the cell's mean).
    EXPECT_LT(std::fabs(c.rho.mean / c.rho_ref - 1), 0.01 + 4 * c.rho.sigma / c.rho_ref) << "cell " << i;
    EXPECT_LT(std::fabs(c.T.mean / c.T_ref - 1), 0.01 + 4 * c.T.sigma / c.T_ref) << "cell " << i;
  }
  const std::vector<CellStats> broken = measure(true, 1.1);
  EXPECT_GT(max_variance_z(broken, true, "noise x1.1 (broken)"), 4.0);
}

TEST(HybridEquilibrium, DeterministicHybridDampsTheFluctuationsAtTheInterface) {
  const std::vector<CellStats> st = measure(false, 1.0);
  (void)max_variance_z(st, false, "deterministic");
  EXPECT_LT(st[0].var_rho.mean, 0.1 * kVarRho);  // the continuum far from the patch is quiet
  for (const int edge : {6, 9}) {
    const CellStats& c = st[static_cast<std::size_t>(edge)];
    EXPECT_LT(c.var_rho.mean + 4 * c.var_rho.sigma, kVarRho) << "patch edge cell " << edge;
  }
}

}  // namespace
}  // namespace fluctus
