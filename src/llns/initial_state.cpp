#include "fluctus/llns/initial_state.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/llns/collocated_rk3.hpp"

namespace fluctus::llns {

void initialise_state(core::Field& U, const core::Decomposition& dec, const IdealGas& gas,
                      const ContinuumInit& init, const core::Rng& rng) {
  const core::Grid& g = dec.grid();
  const core::Box& box = dec.local_box();
  const double dV = g.cell_volume(), cv = gas.cv();
  const double rho0 = init.rho0, T0 = init.T0;
  // Equilibrium standard deviations per cell (docs/theory.md §P2.5).
  const double f = init.fluctuation_scale;
  const double s_rho = f * std::sqrt(rho0 * gas.mass / dV), s_v = f * std::sqrt(T0 / (rho0 * dV)),
               s_T = f * std::sqrt(T0 * T0 / (rho0 * cv * dV));
  const double cs = gas.sound_speed(T0);
  const bool conc = U.num_components() > kRhoC;
  const double c0 = init.concentration, s_c = f * std::sqrt(gas.mass * c0 * (1 - c0) / (rho0 * dV));
  const bool equilibrium = init.kind == "equilibrium";
  auto normal = [&](int I, int J, int K, std::uint32_t m) {
    const auto id = static_cast<std::uint64_t>(g.cell_id(I, J, K));
    return rng.normal(core::RngPurpose::kContinuumInit, id, 0, 0, m);
  };
  // Equilibrium fluctuations about exactly the given means: each drawn field's
  // spatial mean is removed. (Otherwise the conserved means of a finite box
  // miss ρ0, T0 by O(1/√(N ΔV)), and every mode of S_vv, S_TT moves with them:
  // 0.1–0.3% at 32 cells of ΔV = 10⁴, a common shift of up to 1.25σ over all
  // modes in the 1D equilibrium test.) The means are summed in 2⁻²⁸ fixed
  // point as integers, exactly and in any order, so the state is bitwise the
  // same on every number of ranks.
  constexpr int kDraws = 6;
  std::array<double, kDraws> mean{};
  if (equilibrium) {
    constexpr double kScale = 268435456.0;  // 2^28: |n| < 10 and 10^9 cells fit in an int64
    std::array<std::int64_t, kDraws> sum{};
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j)
        for (int i = 0; i < box.n[0]; ++i)
          for (int m = 0; m < kDraws; ++m)
            if (m < 5 || conc)
              sum[m] += std::llround(kScale * normal(box.lo[0] + i, box.lo[1] + j, box.lo[2] + k, m));
    const double cells = static_cast<double>(g.cells(0)) * g.cells(1) * g.cells(2);
    for (int m = 0; m < kDraws; ++m) mean[m] = static_cast<double>(dec.comm().sum(sum[m])) / kScale / cells;
  }
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const int I = box.lo[0] + i, J = box.lo[1] + j, K = box.lo[2] + k;
        double rho = rho0, T = T0, c = c0;
        std::array<double, 3> v = init.velocity;
        if (equilibrium) {
          auto n = [&](std::uint32_t m) { return normal(I, J, K, m) - mean[m]; };
          rho += s_rho * n(0);
          for (int a = 0; a < 3; ++a) v[a] += s_v * n(1 + a);
          T += s_T * n(4);
          if (conc) c += s_c * n(5);
        } else if (init.kind == "sound_wave" || init.kind == "shear_wave") {
          double phase = 0, knorm2 = 0;
          std::array<double, 3> kv{};
          const std::array<int, 3> idx{I, J, K};
          for (int d = 0; d < 3; ++d) {
            kv[d] = 2 * std::numbers::pi * init.mode[d] / g.length(d);
            phase += kv[d] * (g.cell_center(d, idx[d]) - g.origin(d));
            knorm2 += kv[d] * kv[d];
          }
          const double A = init.amplitude * std::cos(phase), kn = std::sqrt(knorm2);
          if (init.kind == "sound_wave") {
            // Right-running adiabatic wave: δρ/ρ = A, δv = A c_s k̂, δT/T = (γ−1)A.
            rho *= 1 + A;
            for (int d = 0; d < 3; ++d) v[d] += A * cs * kv[d] / kn;
            T *= 1 + (IdealGas::kGamma - 1) * A;
          } else {
            // Velocity perpendicular to k: along (−k_y, k_x, 0), or x if k ∥ z.
            const double kxy = std::hypot(kv[0], kv[1]);
            if (kxy > 0) {
              v[0] += -A * cs * kv[1] / kxy;
              v[1] += A * cs * kv[0] / kxy;
            } else {
              v[0] += A * cs;
            }
          }
        }
        U(kRho, i, j, k) = rho;
        U(kJx, i, j, k) = rho * v[0];
        U(kJy, i, j, k) = rho * v[1];
        U(kJz, i, j, k) = rho * v[2];
        U(kEnergy, i, j, k) = rho * (cv * T + 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
        if (conc) U(kRhoC, i, j, k) = rho * c;
      }
}

std::array<double, 5> conserved_totals(const core::Field& U, const core::Decomposition& dec) {
  const core::Box& box = dec.local_box();
  std::vector<double> sums(5, 0.0);
  for (int c = 0; c < 5; ++c)
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j)
        for (int i = 0; i < box.n[0]; ++i) sums[c] += U(c, i, j, k);
  dec.comm().sum_in_place(sums);
  const double dV = dec.grid().cell_volume();
  return {sums[0] * dV, sums[1] * dV, sums[2] * dV, sums[3] * dV, sums[4] * dV};
}

double species_total(const core::Field& U, const core::Decomposition& dec) {
  if (U.num_components() <= kRhoC) throw Error("species_total: the state has no concentration component");
  const core::Box& box = dec.local_box();
  std::vector<double> sum(1, 0.0);
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) sum[0] += U(kRhoC, i, j, k);
  dec.comm().sum_in_place(sum);
  return sum[0] * dec.grid().cell_volume();
}

}  // namespace fluctus::llns
