#include "fluctus/llns/staggered_rk3.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fluctus/core/error.hpp"

namespace fluctus::llns {

namespace {

using Clock = std::chrono::steady_clock;

// Components of the scratch field prim_ (cell layout, ghost 2, the index of U):
// face velocities v_d = j_d/ρ_f, cell velocities v̄, T, P, η, κ, h = (E + P)/ρ,
// c; the cell diagonal stresses (σ + Σ)_dd; the edge stresses (σ + Σ)_ab of the
// pairs xy, xz, yz; one momentum-flux scratch; per direction the face fluxes of
// ρ, E, ρc.
enum : int {
  kVf = 0,
  kVb = 3,
  kT = 6,
  kP = 7,
  kEta = 8,
  kKap = 9,
  kH = 10,
  kC = 11,
  kSdiag = 12,
  kTau = 15,
  kFm = 18,
  kFace = 19,  // + 3 d + {0: ρ, 1: E, 2: ρc}
  kNumPrim = 28
};

// Noise kinds (the Rng stage of their stream): diagonal per direction, edge per
// pair, heat per direction, ρc per direction.
constexpr int kKindDiag = 0, kKindEdge = 3, kKindHeat = 6, kKindConc = 9, kNumKinds = 12;

// The pair (a < b) → 0 (xy), 1 (xz), 2 (yz).
constexpr int pair_index(int a, int b) { return a < b ? a + b - 1 : b + a - 1; }

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// body(c) for every index of the box [lo, hi) of field f, x fastest.
template <class F>
inline void for_box(const core::Field& f, const std::array<int, 3>& lo, const std::array<int, 3>& hi, F&& body) {
  const int n0 = hi[0] - lo[0];
  for (int k = lo[2]; k < hi[2]; ++k)
    for (int j = lo[1]; j < hi[1]; ++j) {
      const std::ptrdiff_t base = f.index(lo[0], j, k);
      for (int i = 0; i < n0; ++i) body(base + i);
    }
}

}  // namespace

StaggeredRK3::StaggeredRK3(const core::Decomposition& dec, const LlnsParams& params)
    : dec_(&dec), params_(params), rng_(0), register_(dec) {
  const core::Grid& g = dec.grid();
  for (int d = 0; d < 3; ++d) {
    active_[d] = g.active(d);
    dx_[d] = g.dx(d);
    if (active_[d]) ++dim_;
  }
  if (dim_ == 0) throw Error(ErrorKind::kConfig, "continuum", "the grid has no active direction (every cell count is 1)");
  any_boundary_ = check_boundaries(dec, params_.boundaries);
  dV_ = g.cell_volume();
  if (params_.concentration) {
    ncomp_ = 6;
    if (!(params_.chi > 0))
      throw Error(ErrorKind::kConfig, "continuum", "the concentration needs a diffusion coefficient chi > 0");
    for (int d = 0; d < 3; ++d)
      for (int side = 0; side < 2; ++side)
        if (active_[d] && params_.boundaries[d][side].reservoir() && params_.boundaries[d][side].concentration < 0)
          throw Error(ErrorKind::kConfig, "continuum", "a reservoir needs a concentration >= 0");
  }
  if (2 * params_.gas.eta(1.0) * (1 - dim_ / 3.0) + dim_ * params_.gas.zeta < 0)
    throw Error(ErrorKind::kConfig, "continuum", "negative bulk viscosity");
  std::vector<std::string> names;
  for (int c = 0; c < kNumPrim; ++c) names.push_back(std::string("s").append(std::to_string(c)));
  prim_ = dec.make_field(names, kGhost);
  stage_ = make_state();
  dU_ = make_state();
  std::vector<std::string> wn;
  for (int c = 0; c < 2 * kNumKinds; ++c) wn.push_back(std::string("w").append(std::to_string(c)));
  noise_ = dec.make_field(wn, kGhost);
  for (int d = 0; d < 3; ++d) {
    s_[d] = active_[d] ? prim_.stride(d) : 0;
    inv_dx_[d] = active_[d] ? 1.0 / dx_[d] : 0.0;
  }
}

void StaggeredRK3::set_seed(std::uint32_t seed) { rng_ = core::Rng(seed); }

core::Field StaggeredRK3::make_state() const {
  if (params_.concentration) return dec_->make_field({"rho", "jx", "jy", "jz", "E", "rhoc"}, kGhost);
  return dec_->make_field({"rho", "jx", "jy", "jz", "E"}, kGhost);
}

core::Centering StaggeredRK3::centering(int component) const {
  const int d = component - kJx;
  if (d >= 0 && d < 3 && active_[d]) return core::Centering::face(d);
  return core::Centering::cell();
}

void StaggeredRK3::range(int lo_off, int hi_off, std::array<int, 3>& lo, std::array<int, 3>& hi) const {
  const core::Box& box = dec_->local_box();
  for (int d = 0; d < 3; ++d) {
    lo[d] = active_[d] ? -lo_off : 0;
    hi[d] = active_[d] ? box.n[d] + hi_off : 1;
  }
}

// W_A (and W_B) of every noise kind over the index range it is used on, keyed by
// the global index of the cell it belongs to (the low face, the low-low edge),
// wrapped across periodic faces, so a face or edge shared by two ranks draws
// the same numbers on both. Along a non-periodic direction ghost cells get ids
// of their own (index + 1; only reservoir work terms read them).
void StaggeredRK3::draw_noise(std::int64_t step) {
  const core::Grid& g = dec_->grid();
  const core::Box& box = dec_->local_box();
  std::array<std::int64_t, 3> M{}, N{};
  for (int d = 0; d < 3; ++d) {
    N[d] = g.cells(d);
    M[d] = N[d] + 2;
  }
  auto gid = [&](int d, int l) -> std::int64_t {
    if (!active_[d]) return 0;
    const std::int64_t I = box.lo[d] + l;
    return dec_->periodic(d) ? ((I % N[d]) + N[d]) % N[d] : I + 1;
  };
  const auto st = static_cast<std::uint32_t>(step);
  const std::size_t stride = noise_.component_stride();
  auto fill = [&](std::uint32_t per, const std::array<int, 3>& lo, const std::array<int, 3>& hi) {
    double* base = noise_.component(0);
    for (int k = lo[2]; k < hi[2]; ++k)
      for (int j = lo[1]; j < hi[1]; ++j) {
        const std::int64_t row = (gid(2, k) * M[1] + gid(1, j)) * M[0];
        // Runs of consecutive ids (a periodic x wraps at most twice per row).
        int i = lo[0];
        while (i < hi[0]) {
          const std::int64_t id0 = row + gid(0, i);
          int n = 1;
          while (i + n < hi[0] && row + gid(0, i + n) == id0 + n) ++n;
          rng_.fill_normal(core::RngPurpose::kStaggeredNoise, static_cast<std::uint64_t>(id0),
                           static_cast<std::size_t>(n), per, st, 0, base + noise_.index(i, j, k), stride);
          i += n;
        }
      }
  };
  // One stream per cell id over the cells −1..n (the union of the ranges the
  // kinds are used on): index 2·kind + set, so a row is one vectorised call
  // (per-kind calls on the exact ranges cost twice as much in 3D). Kinds a
  // scheme does not use (ρc off: the last three) are not drawn.
  std::array<int, 3> lo{}, hi{};
  range(1, 1, lo, hi);
  const auto kinds = static_cast<std::uint32_t>(params_.concentration ? kNumKinds : kKindConc);
  fill(2 * kinds, lo, hi);
}

// Ghosts of the non-periodic domain faces (docs/theory.md §4, parities of §2.1):
// ghost cell g mirrors interior cell g − 1; ρ even at walls (odd about ρ_r at a
// reservoir); the tangential momenta odd about ρ_f u_w,t (no-slip) or even
// (slip), odd about ρ_r v_r,t (reservoir); the normal momentum is the boundary
// value j_b (0 at walls, ρ_r v_r,n at a reservoir) on the boundary face and
// odd about it beyond; c odd about c_w where it is held, else even. T gets its
// parity in primitives() (E of the ghosts is not used). Directions in order
// over the full transverse extent, so corners compose the reflections.
void StaggeredRK3::fill_boundary_ghosts(core::Field& U) const {
  const auto& L = U.layout();
  const core::Box& box = dec_->local_box();
  const bool conc = params_.concentration;
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    for (int side = 0; side < 2; ++side) {
      if (!dec_->on_domain_boundary(d, side)) continue;
      const FaceBoundary& b = params_.boundaries[d][side];
      const bool res = b.reservoir(), noslip = b.no_slip(), cfix = b.fixed_concentration();
      const double jb = res ? b.density * b.velocity[d] : 0.0;
      std::array<int, 3> lo{}, hi{};
      for (int e = 0; e < 3; ++e) {
        lo[e] = -L.ghost[e];
        hi[e] = box.n[e] + L.ghost[e];
      }
      const std::ptrdiff_t sd = U.stride(d);
      const int n = box.n[d];
      std::array<int, 3> l0 = lo, l1 = hi;
      // Normal momentum on the boundary face and beyond it.
      l0[d] = side == 0 ? 0 : n;
      l1[d] = l0[d] + 1;
      double* jn = U.component(kJx + d);
      for_box(U, l0, l1, [&](std::ptrdiff_t cf) {
        jn[cf] = jb;
        for (int g = 1; g <= kGhost; ++g) {
          if (side == 1 && g == kGhost) break;  // index n + 1 is the last ghost face
          const std::ptrdiff_t beyond = cf + (side == 0 ? -g : g) * sd, inside = cf + (side == 0 ? g : -g) * sd;
          jn[beyond] = 2 * jb - jn[inside];
        }
      });
      for (int g = 1; g <= kGhost; ++g) {
        const int ig = side == 0 ? -g : n - 1 + g;
        const int ii = side == 0 ? g - 1 : n - g;
        l0[d] = ig;
        l1[d] = ig + 1;
        const std::ptrdiff_t off = static_cast<std::ptrdiff_t>(ii - ig) * sd;
        double* rho = U.component(kRho);
        for_box(U, l0, l1, [&](std::ptrdiff_t cg) {
          const std::ptrdiff_t ci = cg + off;
          const double r = rho[ci];
          const double rg = res ? 2 * b.density - r : r;
          if (conc) {
            const double c = U.component(kRhoC)[ci] / r;
            U.component(kRhoC)[cg] = rg * (cfix ? 2 * b.concentration - c : c);
          }
          rho[cg] = rg;
          U.component(kEnergy)[cg] = U.component(kEnergy)[ci];
        });
        for (int t = 0; t < 3; ++t) {
          if (t == d) continue;
          double* jt = U.component(kJx + t);
          const double u = b.velocity[t];
          const std::ptrdiff_t st = active_[t] ? U.stride(t) : 0;
          const int tlo = lo[t];
          for (int k = l0[2]; k < l1[2]; ++k)
            for (int j = l0[1]; j < l1[1]; ++j)
              for (int i = l0[0]; i < l1[0]; ++i) {
                const std::ptrdiff_t cg = U.index(i, j, k), ci = cg + off;
                if (res) {
                  jt[cg] = 2 * b.density * u - jt[ci];
                } else if (!noslip) {
                  jt[cg] = jt[ci];
                } else if (u == 0) {
                  jt[cg] = -jt[ci];
                } else {
                  // ρ on the t-face of the mirrored cell (its own ρ at the edge of the array).
                  const int it = t == 0 ? i : t == 1 ? j : k;
                  const double rf = (st != 0 && it > tlo) ? 0.5 * (rho[ci] + rho[ci - st]) : rho[ci];
                  jt[cg] = 2 * rf * u - jt[ci];
                }
              }
        }
      }
    }
  }
}

void StaggeredRK3::fill_ghosts(core::Field& U) const {
  dec_->exchange_halos(U);
  if (any_boundary_) fill_boundary_ghosts(U);
}

// Face velocities on faces −1..n+1 along d (−1..n across), cell primitives on
// cells −1..n; then the temperature parity of the boundary ghost cells.
void StaggeredRK3::primitives(const core::Field& U) {
  const IdealGas& gas = params_.gas;
  const double* rho = U.component(kRho);
  const double* E = U.component(kEnergy);
  std::array<int, 3> lo{}, hi{};
  for (int d = 0; d < 3; ++d) {
    range(1, 1, lo, hi);
    if (active_[d]) hi[d] += 1;
    const double* j = U.component(kJx + d);
    double* vf = prim_.component(kVf + d);
    const std::ptrdiff_t s = s_[d];
    for_box(prim_, lo, hi, [&](std::ptrdiff_t c) { vf[c] = j[c] / (0.5 * (rho[c] + rho[c - s])); });
  }
  range(1, 1, lo, hi);
  const double* jx = U.component(kJx);
  const double* jy = U.component(kJy);
  const double* jz = U.component(kJz);
  double* vb[3] = {prim_.component(kVb), prim_.component(kVb + 1), prim_.component(kVb + 2)};
  double* T = prim_.component(kT);
  double* P = prim_.component(kP);
  double* eta = prim_.component(kEta);
  double* kap = prim_.component(kKap);
  double* h = prim_.component(kH);
  const double inv_cv = 1.0 / gas.cv(), inv_m = 1.0 / gas.mass;
  const std::ptrdiff_t sx = s_[0], sy = s_[1], sz = s_[2];
  const bool hs = gas.hard_sphere;
  const double ce = hs ? gas.eta(1.0) : gas.eta0, ck = hs ? gas.kappa(1.0) : gas.kappa0;
  for_box(prim_, lo, hi, [&](std::ptrdiff_t c) {
    const double r = rho[c], ir = 1.0 / r;
    const double ux = 0.5 * (jx[c] + jx[c + sx]) * ir, uy = 0.5 * (jy[c] + jy[c + sy]) * ir,
                 uz = 0.5 * (jz[c] + jz[c + sz]) * ir;
    const double t = (E[c] - 0.5 * r * (ux * ux + uy * uy + uz * uz)) * inv_cv * ir;
    vb[0][c] = ux;
    vb[1][c] = uy;
    vb[2][c] = uz;
    T[c] = t;
    P[c] = r * t * inv_m;
    h[c] = (E[c] + P[c]) * ir;
    const double sq = hs ? std::sqrt(std::max(t, 0.0)) : 1.0;
    eta[c] = ce * sq;
    kap[c] = ck * sq;
  });
  if (params_.concentration) {
    const double* rc = U.component(kRhoC);
    double* cc = prim_.component(kC);
    for_box(prim_, lo, hi, [&](std::ptrdiff_t c) { cc[c] = rc[c] / rho[c]; });
  }
  if (!any_boundary_) return;
  const core::Box& box = dec_->local_box();
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    for (int side = 0; side < 2; ++side) {
      if (!dec_->on_domain_boundary(d, side)) continue;
      const FaceBoundary& b = params_.boundaries[d][side];
      std::array<int, 3> l0 = lo, l1 = hi;
      l0[d] = side == 0 ? -1 : box.n[d];
      l1[d] = l0[d] + 1;
      const std::ptrdiff_t off = (side == 0 ? 1 : -1) * s_[d];
      for_box(prim_, l0, l1, [&](std::ptrdiff_t c) {
        const double t = b.reservoir() ? 2 * b.temperature - T[c + off] : T[c + off];
        const double r = rho[c];
        T[c] = t;
        P[c] = r * t * inv_m;
        h[c] = gas.cv() * t + 0.5 * (vb[0][c] * vb[0][c] + vb[1][c] * vb[1][c] + vb[2][c] * vb[2][c]) + P[c] / r;
        const double sq = hs ? std::sqrt(std::max(t, 0.0)) : 1.0;
        eta[c] = ce * sq;
        kap[c] = ck * sq;
      });
    }
  }
}

// Cell diagonal stresses (σ + Σ)_aa on cells −1..n (docs/theory.md §4):
// σ_aa = 2η ∂_a v_a + (ζ − 2η/3) ∇·v and Σ_aa = α (W_a − W̄) + β W̄ with
// α² = 4ηT/(ΔVΔt), β² = 2T(2η(1 − D/3) + Dζ)/(ΔVΔt), whose covariance is the
// 3D fluid's 2T[2η δ_ab + (ζ − 2η/3)] on the D active diagonals.
template <int D>
void StaggeredRK3::diagonal_stress(double amp0, double w) {
  int act[D];
  for (int a = 0, p = 0; a < 3; ++a)
    if (active_[a]) act[p++] = a;
  std::array<int, 3> lo{}, hi{};
  range(1, 1, lo, hi);
  const double* vf[D];
  double* S[D];
  const double* wa[D];
  const double* wb[D];
  std::ptrdiff_t s[D];
  double idx[D];
  const bool noisy = params_.noise, two = params_.weights.two_noises;
  for (int p = 0; p < D; ++p) {
    vf[p] = prim_.component(kVf + act[p]);
    S[p] = prim_.component(kSdiag + act[p]);
    wa[p] = noise_.component(2 * (kKindDiag + act[p]));
    wb[p] = two ? noise_.component(2 * (kKindDiag + act[p]) + 1) : wa[p];
    s[p] = s_[act[p]];
    idx[p] = inv_dx_[act[p]];
  }
  const double wB = two ? w : 0.0, zeta = params_.gas.zeta;
  const double bulk = 2.0 * (1.0 - D / 3.0);
  const double* eta = prim_.component(kEta);
  const double* T = prim_.component(kT);
  for_box(prim_, lo, hi, [&](std::ptrdiff_t c) {
    double g[D], div = 0;
    for (int p = 0; p < D; ++p) {
      g[p] = (vf[p][c + s[p]] - vf[p][c]) * idx[p];
      div += g[p];
    }
    const double e = eta[c], lam = (zeta - 2.0 / 3.0 * e) * div;
    double W[D], Wbar = 0;
    if (noisy) {
      for (int p = 0; p < D; ++p) {
        W[p] = wa[p][c] + wB * wb[p][c];
        Wbar += W[p];
      }
      Wbar *= 1.0 / D;
    }
    const double t = std::max(T[c], 0.0);
    const double alpha = noisy ? amp0 * std::sqrt(4.0 * e * t) : 0.0;
    const double beta = noisy ? amp0 * std::sqrt(std::max(2.0 * t * (bulk * e + D * zeta), 0.0)) : 0.0;
    for (int p = 0; p < D; ++p)
      S[p][c] = 2.0 * e * g[p] + lam + (noisy ? alpha * (W[p] - Wbar) + beta * Wbar : 0.0);
  });
}

// Edge stresses (σ + Σ)_ab = η_e(∂_b v_a + ∂_a v_b) + √(2η_e T_e/(ΔVΔt)) W_ab on
// the (a, b)-edges 0..n along active a and b (docs/theory.md §4). On a wall
// plane the deterministic part follows from the ghosts (2(v_t,1 − u_w)/Δx at
// no-slip, 0 at slip) and the noise gets √2 (no-slip, reservoir) or 0 (slip)
// per wall plane the edge lies on (method of images).
void StaggeredRK3::edge_stress(int a, int b, double amp0, double w) {
  const int pr = pair_index(a, b);
  std::array<int, 3> lo{}, hi{};
  range(0, 0, lo, hi);
  if (active_[a]) hi[a] += 1;
  if (active_[b]) hi[b] += 1;
  const double* va = prim_.component(kVf + a);
  const double* vb = prim_.component(kVf + b);
  const double* eta = prim_.component(kEta);
  const double* T = prim_.component(kT);
  double* tau = prim_.component(kTau + pr);
  const bool noisy = params_.noise, two = params_.weights.two_noises;
  const double* wa = noise_.component(2 * (kKindEdge + pr));
  const double* wbp = two ? noise_.component(2 * (kKindEdge + pr) + 1) : wa;
  const double wB = two ? w : 0.0;
  const std::ptrdiff_t sa = s_[a], sb = s_[b];
  const double ia = inv_dx_[a], ib = inv_dx_[b];
  auto edge = [&](std::ptrdiff_t c, double fac) {
    const double e = 0.25 * (eta[c] + eta[c - sa] + eta[c - sb] + eta[c - sa - sb]);
    const double t = 0.25 * (T[c] + T[c - sa] + T[c - sb] + T[c - sa - sb]);
    double v = e * ((va[c] - va[c - sb]) * ib + (vb[c] - vb[c - sa]) * ia);
    if (noisy) v += (fac * amp0 * std::sqrt(2.0 * e * std::max(t, 0.0))) * (wa[c] + wB * wbp[c]);
    tau[c] = v;
  };
  for_box(prim_, lo, hi, [&](std::ptrdiff_t c) { edge(c, 1.0); });
  if (!any_boundary_ || !noisy) return;
  const double r2 = params_.wall_noise_correction ? std::sqrt(2.0) : 1.0;
  const core::Box& box = dec_->local_box();
  for (int e : {a, b}) {
    if (!active_[e]) continue;
    for (int side = 0; side < 2; ++side) {
      if (!dec_->on_domain_boundary(e, side)) continue;
      std::array<int, 3> l0 = lo, l1 = hi;
      l0[e] = side == 0 ? 0 : box.n[e];
      l1[e] = l0[e] + 1;
      for (int k = l0[2]; k < l1[2]; ++k)
        for (int j = l0[1]; j < l1[1]; ++j)
          for (int i = l0[0]; i < l1[0]; ++i) {
            const std::array<int, 3> I{i, j, k};
            double fac = 1.0;
            for (int q : {a, b}) {
              if (!active_[q]) continue;
              for (int sq = 0; sq < 2; ++sq)
                if (dec_->on_domain_boundary(q, sq) && I[q] == (sq == 0 ? 0 : box.n[q]))
                  fac *= params_.boundaries[q][sq].no_slip() ? r2 : 0.0;
            }
            edge(prim_.index(i, j, k), fac);
          }
    }
  }
}

// Fluxes of ρ, E (and ρc) through the d-faces 0..n (docs/theory.md §4): j_d;
// h_f j_d − q − W with the work W on the face; c_f j_d − ρ_f χ ∇c − noise.
void StaggeredRK3::face_fluxes(int d, const core::Field& U, double amp0, double w) {
  std::array<int, 3> lo{}, hi{};
  range(0, 0, lo, hi);
  hi[d] += 1;
  const double* rho = U.component(kRho);
  const double* jd = U.component(kJx + d);
  const double* vf[3] = {prim_.component(kVf), prim_.component(kVf + 1), prim_.component(kVf + 2)};
  const double* T = prim_.component(kT);
  const double* kap = prim_.component(kKap);
  const double* h = prim_.component(kH);
  const double* Sd = prim_.component(kSdiag + d);
  const double* cc = prim_.component(kC);
  double* Fr = prim_.component(kFace + 3 * d);
  double* FE = prim_.component(kFace + 3 * d + 1);
  double* Fc = prim_.component(kFace + 3 * d + 2);
  // The two other directions b and their (d, b)-edge stresses.
  int ob[2], n_ob = 0;
  for (int b = 0; b < 3; ++b)
    if (b != d) ob[n_ob++] = b;
  const double* tau[2] = {prim_.component(kTau + pair_index(d, ob[0])), prim_.component(kTau + pair_index(d, ob[1]))};
  const std::ptrdiff_t sb[2] = {s_[ob[0]], s_[ob[1]]};
  const std::ptrdiff_t s = s_[d];
  const double idx = inv_dx_[d];
  const bool noisy = params_.noise, two = params_.weights.two_noises, conc = params_.concentration;
  const double wB = two ? w : 0.0;
  const double* qa = noise_.component(2 * (kKindHeat + d));
  const double* qb = two ? noise_.component(2 * (kKindHeat + d) + 1) : qa;
  const double* ca = noise_.component(2 * (kKindConc + d));
  const double* cb = two ? noise_.component(2 * (kKindConc + d) + 1) : ca;
  const double chi = params_.chi, mass = params_.gas.mass;
  // The work Σ_b (σ + Σ)_db v_b on the face.
  auto work = [&](std::ptrdiff_t c) {
    double W = 0.5 * (Sd[c] + Sd[c - s]) * vf[d][c];
    for (int q = 0; q < 2; ++q) {
      const std::ptrdiff_t t = sb[q];
      const double* v = vf[ob[q]];
      W += 0.5 * (tau[q][c] + tau[q][c + t]) * (0.25 * ((v[c] + v[c + t]) + (v[c - s] + v[c - s + t])));
    }
    return W;
  };
  auto heat = [&](std::ptrdiff_t c, double fq) {
    const double kf = 0.5 * (kap[c] + kap[c - s]);
    double q = kf * (T[c] - T[c - s]) * idx;
    if (noisy) q += (fq * amp0 * std::sqrt(2.0 * kf) * (0.5 * (T[c] + T[c - s]))) * (qa[c] + wB * qb[c]);
    return q;
  };
  auto species = [&](std::ptrdiff_t c, double fc) {
    const double rf = 0.5 * (rho[c] + rho[c - s]), cf = 0.5 * (cc[c] + cc[c - s]);
    double q = rf * chi * (cc[c] - cc[c - s]) * idx;
    if (noisy) q += (fc * amp0 * std::sqrt(2.0 * chi * mass * rf * std::max(cf * (1.0 - cf), 0.0))) * (ca[c] + wB * cb[c]);
    return q;
  };
  auto open_face = [&](std::ptrdiff_t c, double fq, double fc) {
    const double j = jd[c];
    Fr[c] = j;
    FE[c] = 0.5 * (h[c] + h[c - s]) * j - heat(c, fq) - work(c);
    if (conc) Fc[c] = 0.5 * (cc[c] + cc[c - s]) * j - species(c, fc);
  };
  for_box(prim_, lo, hi, [&](std::ptrdiff_t c) { open_face(c, 1.0, 1.0); });
  if (!any_boundary_) return;
  const double r2 = params_.wall_noise_correction ? std::sqrt(2.0) : 1.0;
  const core::Box& box = dec_->local_box();
  for (int side = 0; side < 2; ++side) {
    if (!dec_->on_domain_boundary(d, side)) continue;
    const FaceBoundary& b = params_.boundaries[d][side];
    std::array<int, 3> l0 = lo, l1 = hi;
    l0[d] = side == 0 ? 0 : box.n[d];
    l1[d] = l0[d] + 1;
    const double fq = b.isothermal() ? r2 : 0.0, fc = b.fixed_concentration() ? r2 : 0.0;
    if (b.reservoir()) {
      // Open, with the odd ghosts (the gradients are 2(X_1 − X_r)/Δx) and √2 noise.
      for_box(prim_, l0, l1, [&](std::ptrdiff_t c) { open_face(c, fq, fc); });
      continue;
    }
    // A wall: no mass or advective flux (j_n = 0 on it); the heat flux
    // 2κ_f(T_1 − T_w)/Δx (isothermal) or none; the work of the shear stress
    // against the wall velocity; ρc through it only where c is held.
    const double sgn = side == 0 ? 2.0 : -2.0;
    const std::ptrdiff_t in = side == 0 ? 0 : -s;
    for_box(prim_, l0, l1, [&](std::ptrdiff_t c) {
      double q = 0;
      if (b.isothermal()) {
        const double kf = 0.5 * (kap[c] + kap[c - s]);
        q = sgn * kf * (T[c + in] - b.temperature) * idx;
        if (noisy) q += (fq * amp0 * std::sqrt(2.0 * kf) * (0.5 * (T[c] + T[c - s]))) * (qa[c] + wB * qb[c]);
      }
      double W = 0;
      for (int p = 0; p < 2; ++p) W += 0.5 * (tau[p][c] + tau[p][c + sb[p]]) * b.velocity[ob[p]];
      Fr[c] = 0.0;
      FE[c] = -q - W;
      if (conc) Fc[c] = b.fixed_concentration() ? -species(c, fc) : 0.0;
    });
  }
}

// Momentum fluxes and their divergence (docs/theory.md §4): for j_a along a the
// cell flux ρ v̄_a v̄_a + P − (σ + Σ)_aa, along b ≠ a the edge flux j̃_b ṽ_a −
// (σ + Σ)_ab; each is computed into one scratch array, differenced into dU and
// (when asked) recorded in the flux register.
void StaggeredRK3::momentum_fluxes(const core::Field& U, double register_weight) {
  const double* rho = U.component(kRho);
  const double* P = prim_.component(kP);
  double* F = prim_.component(kFm);
  std::array<int, 3> own_lo{}, own_hi{};
  range(0, 0, own_lo, own_hi);
  for (int a = 0; a < 3; ++a) {
    double* r = dU_.component(kJx + a);
    const double* va = prim_.component(kVf + a);
    for (int b = 0; b < 3; ++b) {
      if (!active_[b]) continue;
      std::array<int, 3> lo = own_lo, hi = own_hi;
      const double ib = inv_dx_[b];
      if (a == b) {
        lo[a] = -1;
        const double* vbar = prim_.component(kVb + a);
        const double* S = prim_.component(kSdiag + a);
        for_box(prim_, lo, hi, [&](std::ptrdiff_t c) { F[c] = rho[c] * vbar[c] * vbar[c] + P[c] - S[c]; });
        const std::ptrdiff_t s = s_[a];
        for_box(prim_, own_lo, own_hi, [&](std::ptrdiff_t c) { r[c] -= (F[c] - F[c - s]) * ib; });
      } else {
        hi[b] += 1;
        const double* jb = U.component(kJx + b);
        const double* tau = prim_.component(kTau + pair_index(a, b));
        const std::ptrdiff_t sa = s_[a], sb = s_[b];
        for_box(prim_, lo, hi, [&](std::ptrdiff_t c) {
          F[c] = (0.5 * (jb[c] + jb[c - sa])) * (0.5 * (va[c] + va[c - sb])) - tau[c];
        });
        for_box(prim_, own_lo, own_hi, [&](std::ptrdiff_t c) { r[c] -= (F[c + sb] - F[c]) * ib; });
      }
      for (const FluxRegister::LocalFace& face : register_.local_faces(b)) {
        const std::ptrdiff_t c = prim_.index(face.index[0], face.index[1], face.index[2]) - (a == b ? s_[a] : 0);
        register_.add(face.n, kJx + a, register_weight * F[c]);
      }
    }
  }
}

void StaggeredRK3::rhs(const core::Field& U, double dt, double w, double register_weight) {
  primitives(U);
  const double amp0 = params_.noise_scale / std::sqrt(dt * dV_);
  switch (dim_) {
    case 1: diagonal_stress<1>(amp0, w); break;
    case 2: diagonal_stress<2>(amp0, w); break;
    default: diagonal_stress<3>(amp0, w); break;
  }
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b)
      if (active_[a] || active_[b]) edge_stress(a, b, amp0, w);
  for (int c = 0; c < ncomp_; ++c) std::fill_n(dU_.component(c), dU_.layout().volume(), 0.0);
  std::array<int, 3> own_lo{}, own_hi{};
  range(0, 0, own_lo, own_hi);
  const int cell_comp[3] = {kRho, kEnergy, kRhoC};
  const int ncell = params_.concentration ? 3 : 2;
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    face_fluxes(d, U, amp0, w);
    const std::ptrdiff_t s = s_[d];
    const double idx = inv_dx_[d];
    for (int q = 0; q < ncell; ++q) {
      const double* f = prim_.component(kFace + 3 * d + q);
      double* r = dU_.component(cell_comp[q]);
      for_box(prim_, own_lo, own_hi, [&](std::ptrdiff_t c) { r[c] -= (f[c + s] - f[c]) * idx; });
    }
    for (const FluxRegister::LocalFace& face : register_.local_faces(d)) {
      const std::ptrdiff_t c = prim_.index(face.index[0], face.index[1], face.index[2]);
      for (int q = 0; q < ncell; ++q) register_.add(face.n, cell_comp[q], register_weight * prim_.component(kFace + 3 * d + q)[c]);
    }
  }
  momentum_fluxes(U, register_weight);
  // The normal momentum on a low boundary face is a boundary value, not evolved.
  if (!any_boundary_) return;
  for (int d = 0; d < 3; ++d) {
    if (!active_[d] || !dec_->on_domain_boundary(d, 0)) continue;
    std::array<int, 3> l0 = own_lo, l1 = own_hi;
    l1[d] = 1;
    double* r = dU_.component(kJx + d);
    for_box(dU_, l0, l1, [&](std::ptrdiff_t c) { r[c] = 0.0; });
  }
}

void StaggeredRK3::advance(core::Field& U, double dt, std::int64_t step) {
  if (!(dt > 0)) throw Error("StaggeredRK3::advance: dt must be positive");
  register_.clear();
  auto t0 = Clock::now();
  if (params_.noise) draw_noise(step);
  seconds_[0] += seconds_since(t0);
  const RK3Weights& wt = params_.weights;
  std::array<int, 3> lo{}, hi{};
  range(0, 0, lo, hi);
  // out = U + b (S + dt dU − U) on the owned indices (weights summing to one exactly).
  auto combine = [&](core::Field& out, const core::Field& Un, double b, const core::Field& S) {
    for (int c = 0; c < ncomp_; ++c) {
      const double* un = Un.component(c);
      const double* s = S.component(c);
      const double* r = dU_.component(c);
      double* o = out.component(c);
      for_box(Un, lo, hi, [&](std::ptrdiff_t m) { o[m] = un[m] + b * (s[m] + dt * r[m] - un[m]); });
    }
  };
  auto stage = [&](core::Field& S, double w, double reg) {
    auto th = Clock::now();
    fill_ghosts(S);
    seconds_[2] += seconds_since(th);
    auto tf = Clock::now();
    rhs(S, dt, w, reg * dt);
    seconds_[1] += seconds_since(tf);
  };
  stage(U, wt.w1, 1.0 / 6.0);
  combine(stage_, U, 1.0, U);
  stage(stage_, wt.w2, 1.0 / 6.0);
  combine(stage_, U, 0.25, stage_);
  stage(stage_, wt.w3, 2.0 / 3.0);
  combine(U, U, 2.0 / 3.0, stage_);
  // Leave the ghosts valid: the top faces of a rank are its neighbours' (cell_fields).
  auto th = Clock::now();
  fill_ghosts(U);
  seconds_[2] += seconds_since(th);
}

void StaggeredRK3::cell_fields(const core::Field& U, core::Field& out) const {
  const core::Box& box = dec_->local_box();
  const double inv_cv = 1.0 / params_.gas.cv();
  const bool conc = params_.concentration;
  const std::ptrdiff_t s[3] = {s_[0], s_[1], s_[2]};
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const std::ptrdiff_t c = U.index(i, j, k);
        const double r = U.component(kRho)[c], ir = 1.0 / r;
        double v[3], v2 = 0;
        for (int a = 0; a < 3; ++a) {
          const double* ja = U.component(kJx + a);
          v[a] = 0.5 * (ja[c] + ja[c + s[a]]) * ir;
          v2 += v[a] * v[a];
        }
        out(0, i, j, k) = (U.component(kEnergy)[c] - 0.5 * r * v2) * inv_cv * ir;
        for (int a = 0; a < 3; ++a) out(1 + a, i, j, k) = v[a];
        if (conc) out(4, i, j, k) = U.component(kRhoC)[c] * ir;
      }
}

void StaggeredRK3::face_velocities(const core::Field& U, core::Field& out) const {
  const core::Box& box = dec_->local_box();
  for (int a = 0; a < 3; ++a) {
    const double* ja = U.component(kJx + a);
    const double* rho = U.component(kRho);
    const std::ptrdiff_t s = s_[a];
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j)
        for (int i = 0; i < box.n[0]; ++i) {
          const std::ptrdiff_t c = U.index(i, j, k);
          out(a, i, j, k) = ja[c] / (0.5 * (rho[c] + rho[c - s]));
        }
  }
}

double StaggeredRK3::stable_dt(const core::Field& U, double cfl) const {
  const IdealGas& gas = params_.gas;
  const core::Box& box = dec_->local_box();
  double rate = 0, nu_max = 0;
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const std::ptrdiff_t c = U.index(i, j, k);
        const double r = U.component(kRho)[c];
        double v[3], v2 = 0;
        for (int a = 0; a < 3; ++a) {
          // The owned face only: the top face may be a stale ghost before the first step.
          v[a] = U.component(kJx + a)[c] / r;
          v2 += v[a] * v[a];
        }
        const double T = (U.component(kEnergy)[c] / r - 0.5 * v2) / gas.cv();
        const double cs = gas.sound_speed(std::max(T, 0.0));
        double s = 0;
        for (int d = 0; d < 3; ++d)
          if (active_[d]) s += 2.0 * (std::abs(v[d]) + cs) / dx_[d];
        rate = std::max(rate, s);
        const double Tp = std::max(T, 0.0);
        nu_max = std::max(nu_max, std::max(4.0 / 3.0 * gas.eta(Tp) + gas.zeta, gas.kappa(Tp) / gas.cv()) / r);
        if (params_.concentration) nu_max = std::max(nu_max, params_.chi);
      }
  const core::Comm comm = dec_->comm();
  rate = comm.max(rate);
  nu_max = comm.max(nu_max);
  double inv_dx2 = 0;
  for (int d = 0; d < 3; ++d)
    if (active_[d]) inv_dx2 += 1.0 / (dx_[d] * dx_[d]);
  // RK3 is stable on the imaginary axis up to √3 and on the negative real axis to
  // about −2.5; the centred staggered acoustics have |ω| ≤ Σ 2 c_s/Δx, the compact
  // Laplacian 4 ν Σ 1/Δx².
  const double dt_adv = rate > 0 ? cfl * std::sqrt(3.0) / rate : 1e300;
  const double dt_diff = nu_max > 0 ? cfl * 2.5 / (4.0 * nu_max * inv_dx2) : 1e300;
  return std::min(dt_adv, dt_diff);
}

}  // namespace fluctus::llns
