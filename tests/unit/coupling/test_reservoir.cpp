// Unit tests of the reservoir filler (coupling::Reservoir): a 2³ patch in a
// periodic 6³ hydro grid with a one-cell shell (56 cells).
// - Moments: 300 fills at N_ef = 0.1 (12 particles per cell, ~2·10⁵ particles)
//   of a uniform state with the gradient field of a shear ∂u_x/∂y and a
//   temperature gradient ∂T/∂x chosen for τ_xy = q_x = 0.05: the count per
//   cell (n V/N_ef), the mean velocity, the kinetic energy, the stress τ̂ and
//   the heat flux q̂ (every component) within 4σ of the imposed ones (σ the
//   sample standard error). A Maxwellian reservoir and a truncated Γ (A = 1) fail.
// - Time interpolation: with Uⁿ ≠ Uⁿ⁺¹ the count of substep k of K is that of
//   θ = (k + 1/2)/K within 4σ; θ = k/K (the substep's start) is off by > 4σ.
// - Species: the fraction of species 1 is c = ρc/ρ within 4σ.
// - Ids and decomposition: the union of the fills of four rank blocks is
//   bitwise the fill of the whole grid; ids are unique, >= 2⁶³, and differ
//   between substeps and from the initial patch fill.
// - Errors: a patch outside the grid, a shell that wraps onto itself, width 0,
//   a cell with negative temperature.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <tuple>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/coupling/reservoir.hpp"
#include "fluctus/llns/collocated_rk3.hpp"

namespace fluctus::coupling {
namespace {

constexpr double kMass = 1.0;

core::Field make_state(const core::Grid& g, const core::Box& box, int ncomp = 5) {
  core::FieldLayout lay;
  lay.box = box;
  for (int d = 0; d < 3; ++d) lay.ghost[static_cast<std::size_t>(d)] = g.active(d) ? 1 : 0;
  lay.owned_extent = box.n;
  std::vector<std::string> names{"rho", "jx", "jy", "jz", "E", "rhoc"};
  names.resize(static_cast<std::size_t>(ncomp));
  return core::Field(lay, names);
}

// Sets every value of U (ghosts included) to the state at global cell (i, j, k).
template <class F>
void set_state(core::Field& U, F&& state) {
  const auto& lay = U.layout();
  for (int k = -lay.ghost[2]; k < lay.box.n[2] + lay.ghost[2]; ++k)
    for (int j = -lay.ghost[1]; j < lay.box.n[1] + lay.ghost[1]; ++j)
      for (int i = -lay.ghost[0]; i < lay.box.n[0] + lay.ghost[0]; ++i) {
        const auto [rho, u, kT, c] = state(i + lay.box.lo[0], j + lay.box.lo[1], k + lay.box.lo[2]);
        U(llns::kRho, i, j, k) = rho;
        for (int d = 0; d < 3; ++d) U(llns::kJx + d, i, j, k) = rho * u[static_cast<std::size_t>(d)];
        const double u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        U(llns::kEnergy, i, j, k) = rho * (1.5 * kT / kMass + 0.5 * u2);
        if (U.num_components() > 5) U(llns::kRhoC, i, j, k) = rho * c;
      }
}

using State = std::tuple<double, std::array<double, 3>, double, double>;

struct Patch {
  core::Grid grid{{6, 6, 6}, {6.0, 6.0, 6.0}};
  ReservoirParams params;
  double rho = 1.2, kT = 1.3, gamma = 0, dkT = 0;
  std::array<double, 3> u{0.1, -0.2, 0.05};
  Patch() {
    params.patch = core::Box{{2, 2, 2}, {2, 2, 2}};
    params.mass = kMass;
    params.n_eff = 0.1;
    // τ_xy = (η/P) γ = 0.05 and q_x = −(κ/P) sqrt(2m/kT) ∂kT = 0.05.
    const double P = rho / kMass * kT;
    gamma = 0.05 * P / params.transport.eta(kT);
    dkT = -0.05 * P / (params.transport.kappa(kT) * std::sqrt(2.0 * kMass / kT));
  }
};

struct Sums {
  double n = 0, fills = 0;
  double c[3] = {}, c2[3] = {}, cc[3][3] = {}, cc2[3][3] = {}, h[3] = {}, h2[3] = {}, e = 0, e2 = 0;
};

Sums sample(const Patch& s, const ReservoirParams& params, int fills) {
  const core::Box whole = s.grid.box();
  core::Field U = make_state(s.grid, whole), G = make_state(s.grid, whole);
  set_state(U, [&](int, int, int) { return State{s.rho, s.u, s.kT, 0.0}; });
  set_state(G, [&](int i, int j, int) {
    return State{s.rho, {s.u[0] + s.gamma * (j - 2.5), s.u[1], s.u[2]}, s.kT + s.dkT * (i - 2.5), 0.0};
  });
  const Reservoir res(s.grid, whole, {true, true, true}, params);
  EXPECT_EQ(res.cells().size(), 56u);
  const core::Rng rng(77);
  Sums r;
  particles::ParticleStore store(1);
  for (int f = 0; f < fills; ++f) {
    store.clear();
    r.n += static_cast<double>(res.fill(store, U, U, G, G, 0, 1, static_cast<std::uint32_t>(f), rng));
    r.fills += 1;
    for (std::size_t p = 0; p < store.size(); ++p) {
      double c[3], c2 = 0;
      for (int d = 0; d < 3; ++d) {
        c[d] = store.v(d)[p] - s.u[static_cast<std::size_t>(d)];
        c2 += c[d] * c[d];
      }
      r.e += 0.5 * kMass * c2;
      r.e2 += 0.25 * kMass * kMass * c2 * c2;
      for (int i = 0; i < 3; ++i) {
        r.c[i] += c[i];
        r.c2[i] += c[i] * c[i];
        const double hh = 0.5 * kMass * c2 * c[i];
        r.h[i] += hh;
        r.h2[i] += hh * hh;
        for (int j = 0; j < 3; ++j) {
          r.cc[i][j] += kMass * c[i] * c[j];
          r.cc2[i][j] += kMass * kMass * c[i] * c[i] * c[j] * c[j];
        }
      }
    }
  }
  return r;
}

// Largest |z| of the moments against the imposed τ_xy = q_x = 0.05 state.
struct Z {
  double count = 0, u = 0, energy = 0, tau = 0, q = 0;
};

Z score(const Patch& s, const Sums& r, const char* label) {
  const double N = r.n;
  const auto mean_se = [N](double a, double a2) {
    const double m = a / N;
    return std::array<double, 2>{m, std::sqrt((a2 / N - m * m) / N)};
  };
  Z z;
  const double expect_count = s.rho / kMass * s.grid.cell_volume() / 0.1;
  const double cells = 56.0 * r.fills;
  z.count = std::fabs(N / cells - expect_count) / std::sqrt(expect_count / cells);  // Poisson: var = mean
  const auto e = mean_se(r.e, r.e2);
  z.energy = std::fabs(e[0] - 1.5 * s.kT) / e[1];
  const double q_unit = 0.25 * kMass * std::pow(2.0 * s.kT / kMass, 1.5);
  for (int i = 0; i < 3; ++i) {
    const auto u = mean_se(r.c[i], r.c2[i]);
    z.u = std::max(z.u, std::fabs(u[0]) / u[1]);
    const auto q = mean_se(r.h[i], r.h2[i]);
    const double q_expect = i == 0 ? 0.05 : 0.0;
    z.q = std::max(z.q, std::fabs(q[0] / q_unit - q_expect) / (q[1] / q_unit));
    if (i == 0) std::printf("%s: q_x %.5f +- %.5f (imposed 0.05)\n", label, q[0] / q_unit, q[1] / q_unit);
    for (int j = 0; j < 3; ++j) {
      const auto t = mean_se(r.cc[i][j], r.cc2[i][j]);
      const double tau_hat = -(t[0] - (i == j ? s.kT : 0.0)) / s.kT;
      const double t_expect = (i == 0 && j == 1) || (i == 1 && j == 0) ? 0.05 : 0.0;
      z.tau = std::max(z.tau, std::fabs(tau_hat - t_expect) / (t[1] / s.kT));
      if (i == 0 && j == 1) std::printf("%s: tau_xy %.5f +- %.5f (imposed 0.05)\n", label, tau_hat, t[1] / s.kT);
    }
  }
  std::printf("%s: %.0f particles in %.0f fills; max |z|: count %.2f, u %.2f, energy %.2f, tau %.2f, q %.2f\n",
              label, N, r.fills, z.count, z.u, z.energy, z.tau, z.q);
  return z;
}

TEST(Reservoir, FilledMomentsAreTheImposedOnes) {
  const Patch s;
  const Z z = score(s, sample(s, s.params, 300), "chapman-enskog");
  EXPECT_LT(z.count, 4.0);
  EXPECT_LT(z.u, 4.0);
  EXPECT_LT(z.energy, 4.0);
  EXPECT_LT(z.tau, 4.0);
  EXPECT_LT(z.q, 4.0);
}

TEST(Reservoir, BrokenReservoirsFail) {
  const Patch s;
  ReservoirParams maxwell = s.params;
  maxwell.chapman_enskog = false;
  const Z zm = score(s, sample(s, maxwell, 300), "maxwellian (broken)");
  EXPECT_GT(zm.tau, 4.0);
  EXPECT_GT(zm.q, 4.0);
  ReservoirParams truncated = s.params;
  truncated.bound_factor = 0.0;
  const Z zt = score(s, sample(s, truncated, 300), "truncated Gamma (broken)");
  EXPECT_GT(std::max(zt.tau, zt.q), 4.0);
}

TEST(Reservoir, SubstepStateIsInterpolatedAtItsMiddle) {
  const Patch s;
  const core::Box whole = s.grid.box();
  core::Field U0 = make_state(s.grid, whole), U1 = make_state(s.grid, whole);
  set_state(U0, [&](int, int, int) { return State{1.0, {0, 0, 0}, 1.0, 0.0}; });
  set_state(U1, [&](int, int, int) { return State{1.4, {0, 0, 0}, 1.0, 0.0}; });
  const Reservoir res(s.grid, whole, {true, true, true}, s.params);
  const core::Rng rng(5);
  constexpr int kK = 4, kFills = 200;
  for (int k = 0; k < kK; ++k) {
    double n = 0;
    particles::ParticleStore store(1);
    for (int f = 0; f < kFills; ++f) {
      store.clear();
      n += static_cast<double>(res.fill(store, U0, U1, U0, U1, k, kK, static_cast<std::uint32_t>(kK * f + k), rng));
    }
    const double cells = 56.0 * kFills, mean = n / cells;
    const auto expect = [&](double theta) { return (1.0 + 0.4 * theta) / 0.1; };
    const double sigma = std::sqrt(expect((k + 0.5) / kK) / cells);
    std::printf("substep %d of %d: %.4f per cell, expected %.4f +- %.4f (start of substep: %.4f)\n", k, kK, mean,
                expect((k + 0.5) / kK), sigma, expect(static_cast<double>(k) / kK));
    EXPECT_LT(std::fabs(mean - expect((k + 0.5) / kK)), 4.0 * sigma);
    EXPECT_GT(std::fabs(mean - expect(static_cast<double>(k) / kK)), 4.0 * sigma);  // the broken variant
  }
}

TEST(Reservoir, SpeciesFollowTheConcentration) {
  const Patch s;
  ReservoirParams p = s.params;
  p.concentration = true;
  const core::Box whole = s.grid.box();
  core::Field U = make_state(s.grid, whole, 6);
  set_state(U, [&](int, int, int) { return State{1.0, {0, 0, 0}, 1.0, 0.3}; });
  const Reservoir res(s.grid, whole, {true, true, true}, p);
  const core::Rng rng(9);
  double n = 0, n1 = 0;
  particles::ParticleStore store(1);
  for (int f = 0; f < 50; ++f) {
    store.clear();
    res.fill(store, U, U, U, U, 0, 1, static_cast<std::uint32_t>(f), rng);
    for (std::size_t q = 0; q < store.size(); ++q) n1 += store.species()[q];
    n += static_cast<double>(store.size());
  }
  const double sigma = std::sqrt(0.3 * 0.7 / n);
  std::printf("species 1: %.4f +- %.4f of %.0f particles (c = 0.3)\n", n1 / n, sigma, n);
  EXPECT_LT(std::fabs(n1 / n - 0.3), 4.0 * sigma);
}

struct Drawn {
  std::uint64_t id;
  std::array<double, 6> xv;
  std::uint8_t species;
  friend bool operator<(const Drawn& a, const Drawn& b) { return a.id < b.id; }
};

std::vector<Drawn> drawn(const particles::ParticleStore& store) {
  std::vector<Drawn> out;
  for (std::size_t p = 0; p < store.size(); ++p)
    out.push_back({store.id()[p],
                   {store.x(0)[p], store.x(1)[p], store.x(2)[p], store.v(0)[p], store.v(1)[p], store.v(2)[p]},
                   store.species()[p]});
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Reservoir, IdsAreUniqueAndTheFillIsTheSameOnAnyDecomposition) {
  const Patch s;
  const core::Rng rng(3);
  const auto fill_on = [&](const core::Box& box, std::uint32_t substep, bool patch) {
    core::Field U = make_state(s.grid, box), G = make_state(s.grid, box);
    set_state(U, [&](int, int, int) { return State{s.rho, s.u, s.kT, 0.0}; });
    set_state(G, [&](int i, int j, int) {
      return State{s.rho, {s.u[0] + s.gamma * (j - 2.5), s.u[1], s.u[2]}, s.kT + s.dkT * (i - 2.5), 0.0};
    });
    const Reservoir res(s.grid, box, {true, true, true}, s.params);
    particles::ParticleStore store(1);
    if (patch)
      res.fill_patch(store, U, G, rng);
    else
      res.fill(store, U, U, G, G, 0, 1, substep, rng);
    return drawn(store);
  };
  const std::vector<Drawn> whole = fill_on(s.grid.box(), 7, false);
  std::vector<Drawn> pieces;
  for (int bx = 0; bx < 2; ++bx)
    for (int by = 0; by < 2; ++by) {
      const auto part = fill_on(core::Box{{3 * bx, 3 * by, 0}, {3, 3, 6}}, 7, false);
      pieces.insert(pieces.end(), part.begin(), part.end());
    }
  std::sort(pieces.begin(), pieces.end());
  ASSERT_EQ(whole.size(), pieces.size());
  for (std::size_t p = 0; p < whole.size(); ++p) {
    ASSERT_EQ(whole[p].id, pieces[p].id);
    ASSERT_EQ(whole[p].xv, pieces[p].xv);  // bitwise
    ASSERT_EQ(whole[p].species, pieces[p].species);
  }
  std::set<std::uint64_t> ids;
  for (const auto& d : whole) ids.insert(d.id);
  for (const auto& d : fill_on(s.grid.box(), 8, false)) ids.insert(d.id);
  for (const auto& d : fill_on(s.grid.box(), 0, true)) ids.insert(d.id);
  const std::size_t n_other = fill_on(s.grid.box(), 8, false).size() + fill_on(s.grid.box(), 0, true).size();
  EXPECT_EQ(ids.size(), whole.size() + n_other);  // no id drawn twice
  EXPECT_GE(*ids.begin(), std::uint64_t{1} << 63);
  // Every particle lies in a shell cell (outside the patch, inside the grown box).
  for (const auto& d : whole) {
    const int i = static_cast<int>(d.xv[0]), j = static_cast<int>(d.xv[1]), k = static_cast<int>(d.xv[2]);
    EXPECT_FALSE(s.params.patch.contains(i, j, k));
    EXPECT_TRUE(core::Box({{1, 1, 1}, {4, 4, 4}}).contains(i, j, k));
  }
}

TEST(Reservoir, ClearErrors) {
  const Patch s;
  const auto make = [&](core::Box patch, int width) {
    ReservoirParams p = s.params;
    p.patch = patch;
    p.width = width;
    return Reservoir(s.grid, s.grid.box(), {true, true, false}, p);
  };
  EXPECT_THROW(make(core::Box{{4, 2, 2}, {3, 2, 2}}, 1), Error);  // leaves the grid along x
  EXPECT_THROW(make(core::Box{{0, 2, 2}, {5, 2, 2}}, 1), Error);  // periodic x: 5 + 2 > 6 cells
  EXPECT_THROW(make(core::Box{{2, 2, 2}, {2, 2, 2}}, 0), Error);
  // Along the non-periodic z the shell is clipped: a patch on the face is fine.
  const Reservoir clipped = make(core::Box{{2, 2, 0}, {2, 2, 2}}, 1);
  EXPECT_EQ(clipped.cells().size(), 4u * 4u * 3u - 8u);
  // A patch spanning a direction has no shell along it.
  EXPECT_EQ(make(core::Box{{0, 2, 2}, {6, 2, 2}}, 1).cells().size(), 6u * (16u - 4u));
  core::Field U = make_state(s.grid, s.grid.box());
  set_state(U, [&](int i, int, int) { return State{1.0, {0, 0, 0}, i == 1 ? -0.1 : 1.0, 0.0}; });
  const Reservoir res = make(s.params.patch, 1);
  particles::ParticleStore store(1);
  try {
    res.fill(store, U, U, U, U, 0, 1, 0, core::Rng(1));
    FAIL() << "a negative temperature must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kNumerical);
    EXPECT_NE(e.where().find("hydro cell (1, "), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fluctus::coupling
