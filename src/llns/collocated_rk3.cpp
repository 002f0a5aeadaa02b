#include "fluctus/llns/collocated_rk3.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fluctus/core/error.hpp"

namespace fluctus::llns {

namespace {

using Clock = std::chrono::steady_clock;

// Components of the primitive scratch field.
enum : int { kVx = 0, kVy = 1, kVz = 2, kT = 3, kP = 4, kEta = 5, kKappa = 6, kC = 7 };

// Slot of a random-number id: faces along x, y, z, and nodes.
constexpr int kNodeSlot = 3;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The node stress of one row of nodes in the bulk: the same arithmetic, in
// the same order, as the `node` lambda of node_stress_d with every noise
// factor 1, vectorised like face_row.
template <int D>
struct NodeRow {
  const double* v[D];  // velocities of the active directions, at the row's high cells
  const double *T, *eta;
  const float *pa, *pb;  // the node noise of the two sets
  double* out[D][D];   // T_{b a}, component (act b, act a), at the row's nodes
  std::array<std::ptrdiff_t, 1 << D> off{};  // the node's cells, relative to its high cell
  std::array<double, D> gscale{};
  double inv_n = 0, zeta = 0, amp0 = 0, w = 0;
};

template <int D, bool kNoisy>
__attribute__((target_clones("avx512f", "avx2", "default"))) void node_row(const NodeRow<D>& r, int n) {
  constexpr int kCells = 1 << D;
  std::ptrdiff_t off[kCells];
  for (int m = 0; m < kCells; ++m) off[m] = r.off[m];
  const double* __restrict v[D];
  for (int q = 0; q < D; ++q) v[q] = r.v[q];
  const double* __restrict T = r.T;
  const double* __restrict eta = r.eta;
  const float* __restrict pa = r.pa;
  const float* __restrict pb = r.pb;
  double* __restrict out[D][D];
  for (int p = 0; p < D; ++p)
    for (int q = 0; q < D; ++q) out[p][q] = r.out[p][q];
  double gscale[D];
  for (int p = 0; p < D; ++p) gscale[p] = r.gscale[p];
  const double inv_n = r.inv_n, zeta = r.zeta, amp0 = r.amp0, wb = r.w;
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    double eta_n = 0, T_n = 0;
    double G[D][D] = {};  // G[p][q] = ∂_{act p} v_{act q}
    // Fully unrolled (beyond GCC's default limit in 3D), so that every array
    // index is a constant and the loop over i vectorises.
#pragma GCC unroll 8
    for (int m = 0; m < kCells; ++m) {
      const std::ptrdiff_t c = i + off[m];
      eta_n += eta[c];
      T_n += T[c];
#pragma GCC unroll 3
      for (int p = 0; p < D; ++p)
#pragma GCC unroll 3
        for (int q = 0; q < D; ++q) G[p][q] += (((m >> p) & 1) ? 1.0 : -1.0) * v[q][c];
    }
    eta_n *= inv_n;
    T_n *= inv_n;
    double div = 0;
    for (int p = 0; p < D; ++p) {
      for (int q = 0; q < D; ++q) G[p][q] *= gscale[p];
      div += G[p][p];
    }
    double phi = 0.0;
    if constexpr (kNoisy) phi = amp0 * std::sqrt(2.0 * (eta_n / 3.0 + zeta) * T_n) * (pa[i] + wb * pb[i]);
    for (int p = 0; p < D; ++p)
      for (int q = 0; q < D; ++q)
        out[p][q][i] = eta_n * G[q][p] + (p == q ? (zeta - 2.0 / 3.0 * eta_n) * div + phi : 0.0);
  }
}

// The bulk face fluxes of one row of d-faces, the hot loop of the solver: the
// same arithmetic, in the same order, as `parts` + `open_face` in
// face_fluxes_d with every noise factor 1 (×1 is exact), so the result is
// bitwise that of the general path. Written out by hand rather than through
// the lambdas so that the compiler vectorises it (`omp simd`: the arrays are
// distinct, which it cannot prove through the pointer tables).
struct FaceRow {
  const double* u[6];       // conserved components at the row's high cells
  const double* v[3];       // velocities
  const double *T, *eta, *kap, *cc;
  const double* node[3];    // node stress T_{d a}, at the row's first nodes
  const float* wa[5];       // W_A and W_B per face stream (0–2 momentum, 3 heat, 4 ρc)
  const float* wb[5];
  double* out[6];           // the fluxes of the row's faces
  std::ptrdiff_t sd = 0;    // stride along d
  std::array<std::ptrdiff_t, 4> noff{};  // the face's nodes
  double inv_dx = 0, gm1 = 0, amp0 = 0, w = 0, inv_nn = 0, chi = 0, mass = 0;
};

// One clone per ISA, chosen at load time: AVX-512 and AVX2 lanes give the
// same doubles as the SSE2 default (no FMA contraction: -ffp-contract=off).
template <int kNodes, int d, bool kNoisy, bool kConc>
__attribute__((target_clones("avx512f", "avx2", "default"))) void face_row(const FaceRow& r, int n) {
  const double* __restrict u0 = r.u[0];
  const double* __restrict u1 = r.u[1];
  const double* __restrict u2 = r.u[2];
  const double* __restrict u3 = r.u[3];
  const double* __restrict u4 = r.u[4];
  const double* __restrict u5 = r.u[5];
  const double* __restrict v0 = r.v[0];
  const double* __restrict v1 = r.v[1];
  const double* __restrict v2 = r.v[2];
  const double* __restrict T = r.T;
  const double* __restrict eta = r.eta;
  const double* __restrict kap = r.kap;
  const double* __restrict cc = r.cc;
  const double* __restrict n0 = r.node[0];
  const double* __restrict n1 = r.node[1];
  const double* __restrict n2 = r.node[2];
  double* __restrict o0 = r.out[0];
  double* __restrict o1 = r.out[1];
  double* __restrict o2 = r.out[2];
  double* __restrict o3 = r.out[3];
  double* __restrict o4 = r.out[4];
  double* __restrict o5 = r.out[5];
  const std::ptrdiff_t sd = r.sd;
  std::ptrdiff_t noff[kNodes];
  for (int m = 0; m < kNodes; ++m) noff[m] = r.noff[m];
  const float* __restrict wa0 = r.wa[0];
  const float* __restrict wa1 = r.wa[1];
  const float* __restrict wa2 = r.wa[2];
  const float* __restrict wa3 = r.wa[3];
  const float* __restrict wa4 = r.wa[4];
  const float* __restrict wb0 = r.wb[0];
  const float* __restrict wb1 = r.wb[1];
  const float* __restrict wb2 = r.wb[2];
  const float* __restrict wb3 = r.wb[3];
  const float* __restrict wb4 = r.wb[4];
  const double chi = r.chi, mass = r.mass;
  const double inv_dx = r.inv_dx, gm1 = r.gm1, amp0 = r.amp0, wb = r.w, inv_nn = r.inv_nn;
  const auto interp = [sd](const double* __restrict x, std::ptrdiff_t i) {
    return (7.0 / 12.0) * (x[i - sd] + x[i]) - (1.0 / 12.0) * (x[i - 2 * sd] + x[i + sd]);
  };
  const auto nodes = [&noff](const double* __restrict x, std::ptrdiff_t i) {
    double s = 0;
    for (int m = 0; m < kNodes; ++m) s += x[i + noff[m]];
    return s;
  };
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    const std::ptrdiff_t cm = i - sd;
    const double f0 = interp(u0, i), f1 = interp(u1, i), f2 = interp(u2, i), f3 = interp(u3, i),
                 f4 = interp(u4, i);
    const double ir = 1.0 / f0;
    const double vf0 = f1 * ir, vf1 = f2 * ir, vf2 = f3 * ir;
    const double Pf = gm1 * (f4 - 0.5 * f0 * (vf0 * vf0 + vf1 * vf1 + vf2 * vf2));
    const double eta_f = 0.5 * (eta[cm] + eta[i]), kap_f = 0.5 * (kap[cm] + kap[i]);
    const double T_f = 0.5 * (T[cm] + T[i]);
    const double qd = kap_f * (T[i] - T[cm]) * inv_dx;
    double qn = 0.0;
    double t0 = eta_f * (v0[i] - v0[cm]) * inv_dx + nodes(n0, i) * inv_nn;
    double t1 = eta_f * (v1[i] - v1[cm]) * inv_dx + nodes(n1, i) * inv_nn;
    double t2 = eta_f * (v2[i] - v2[cm]) * inv_dx + nodes(n2, i) * inv_nn;
    if constexpr (kNoisy) {
      const double am = amp0 * std::sqrt(2.0 * eta_f * T_f), aq = amp0 * std::sqrt(2.0 * kap_f) * T_f;
      t0 += am * (wa0[i] + wb * wb0[i]);
      t1 += am * (wa1[i] + wb * wb1[i]);
      t2 += am * (wa2[i] + wb * wb2[i]);
      qn = aq * (wa3[i] + wb * wb3[i]);
    }
    double fn;
    if constexpr (d == 0) fn = f1;
    else if constexpr (d == 1) fn = f2;
    else fn = f3;
    const double vn = fn * (1.0 / f0);
    double work = 0;
    work += t0 * 0.5 * (v0[cm] + v0[i]);
    work += t1 * 0.5 * (v1[cm] + v1[i]);
    work += t2 * 0.5 * (v2[cm] + v2[i]);
    o0[i] = fn;
    o1[i] = f1 * vn + (d == 0 ? Pf : 0.0) - t0;  // constant conditions: no branch
    o2[i] = f2 * vn + (d == 1 ? Pf : 0.0) - t1;
    o3[i] = f3 * vn + (d == 2 ? Pf : 0.0) - t2;
    o4[i] = (f4 + Pf) * vn - (qd + qn) - work;
    if constexpr (kConc) {
      const double f5 = interp(u5, i);
      const double rho_f = 0.5 * (u0[cm] + u0[i]), c_f = 0.5 * (cc[cm] + cc[i]);
      double qc = rho_f * chi * (cc[i] - cc[cm]) * inv_dx;
      if constexpr (kNoisy) {
        const double x = c_f * (1.0 - c_f);
        const double ac = amp0 * std::sqrt(2.0 * chi * mass * rho_f * (x > 0.0 ? x : 0.0));  // std::max(x, 0)
        qc += ac * (wa4[i] + wb * wb4[i]);
      }
      o5[i] = f5 * vn - qc;
    }
  }
}

}  // namespace

CollocatedRK3::CollocatedRK3(const core::Decomposition& dec, const LlnsParams& params)
    : dec_(&dec), params_(params), rng_(0), register_(dec) {
  const core::Grid& g = dec.grid();
  for (int d = 0; d < 3; ++d) {
    active_[d] = g.active(d);
    dx_[d] = g.dx(d);
  }
  any_boundary_ = check_boundaries(dec, params_.boundaries);
  dV_ = g.cell_volume();
  for (int d = 0; d < 3; ++d)
    if (active_[d]) act_[dim_++] = d;
  if (dim_ == 0) throw Error(ErrorKind::kConfig, "continuum", "the grid has no active direction (every cell count is 1)");
  const bool conc = params_.concentration;
  if (conc) {
    ncomp_ = 6;
    if (!(params_.chi > 0))
      throw Error(ErrorKind::kConfig, "continuum", "the concentration needs a diffusion coefficient chi > 0");
    for (int d = 0; d < 3; ++d)
      for (int side = 0; side < 2; ++side)
        if (active_[d] && params_.boundaries[d][side].reservoir() && params_.boundaries[d][side].concentration < 0)
          throw Error(ErrorKind::kConfig, "continuum", "a reservoir needs a concentration >= 0");
  }
  auto names = [&](std::vector<std::string> n, const char* extra) {
    if (conc) n.emplace_back(extra);
    return n;
  };
  prim_ = dec.make_field(names({"vx", "vy", "vz", "T", "P", "eta", "kappa"}, "c"), kGhost);
  stage_ = make_state();
  dU_ = dec.make_field(names({"rho", "jx", "jy", "jz", "E"}, "rhoc"), 0);
  core::Centering node;
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    node.stagger[d] = 1;
    flux_[d] = dec.make_field(names({"rho", "jx", "jy", "jz", "E"}, "rhoc"), 0, core::Centering::face(d));
    // With ρc, set A also holds the concentration's W_B (component 5): its
    // normal is the odd half of the Philox block that draws wc (component 4),
    // which would otherwise be thrown away.
    noise_a_[d].assign((conc ? 6 : 4) * flux_[d].component_stride(), 0.0f);
    noise_b_[d].assign(4 * flux_[d].component_stride(), 0.0f);
  }
  node_ = dec.make_field({"Txx", "Txy", "Txz", "Tyx", "Tyy", "Tyz", "Tzx", "Tzy", "Tzz"}, 0, node);
  // Both sets of the node noise from one Philox block per node (the two halves).
  node_noise_.assign(2 * node_.component_stride(), 0.0f);
}

void CollocatedRK3::set_seed(std::uint32_t seed) { rng_ = core::Rng(seed); }

core::Field CollocatedRK3::make_state() const {
  if (params_.concentration) return dec_->make_field({"rho", "jx", "jy", "jz", "E", "rhoc"}, kGhost);
  return dec_->make_field({"rho", "jx", "jy", "jz", "E"}, kGhost);
}

// Fills W_A and W_B on every face and node this rank needs, keyed by the global
// face (node) id so a face shared by two ranks gets the same numbers on both.
void CollocatedRK3::draw_noise(std::int64_t step) {
  const core::Grid& g = dec_->grid();
  const core::Box& box = dec_->local_box();
  const std::array<std::int64_t, 3> N{g.cells(0) + 1, g.cells(1) + 1, g.cells(2) + 1};
  auto id_of = [&](int slot, std::array<int, 3> I) {
    for (int e = 0; e < 3; ++e)
      if (active_[e] && dec_->periodic(e)) I[e] %= g.cells(e);
    return static_cast<std::uint64_t>(((std::int64_t(slot) * N[2] + I[2]) * N[1] + I[1]) * N[0] + I[0]);
  };
  const auto st = static_cast<std::uint32_t>(step);
  // Draws `per_id` normals for every face (node) of the layout of `f` into
  // `out` (component m at m * f.component_stride()), a row at a time: drawn
  // in double into noise_row_, then rounded once to float (the stages read
  // the noise three times per step; float halves that memory traffic, and the
  // rounding changes a normal's variance by ~1e-15 relative).
  auto fill = [&](const core::Field& f, float* out, int slot, std::uint32_t per_id, std::uint32_t set) {
    const auto& L = f.layout();
    const int nx = L.extent(0);  // faces/nodes along x, ghost-free layouts
    const auto nxs = static_cast<std::size_t>(nx);
    noise_row_.resize(per_id * nxs);
    double* row = noise_row_.data();
    const std::size_t stride = f.component_stride();
    for (int k = 0; k < L.extent(2); ++k)
      for (int j = 0; j < L.extent(1); ++j) {
        const std::array<int, 3> I0{box.lo[0], box.lo[1] + j, box.lo[2] + k};
        // The row's ids are contiguous except where a periodic x wraps (last entry).
        int n_contig = nx;
        if (L.centering.stagger[0] == 1 && active_[0] && dec_->periodic(0) && box.lo[0] + nx - 1 >= g.cells(0))
          n_contig = nx - 1;
        rng_.fill_normal(core::RngPurpose::kContinuumNoise, id_of(slot, I0), static_cast<std::size_t>(n_contig),
                         per_id, st, set, row, nxs);
        for (int i = n_contig; i < nx; ++i) {
          // The wrapped face is face 0 of the row: when this rank holds that
          // face too, its numbers are already drawn (the same stream).
          const auto at = static_cast<std::size_t>(i);
          if (box.lo[0] + i == g.cells(0) && box.lo[0] == 0) {
            for (std::uint32_t m = 0; m < per_id; ++m) row[m * nxs + at] = row[m * nxs];
            continue;
          }
          const std::uint64_t id = id_of(slot, {box.lo[0] + i, I0[1], I0[2]});
          for (std::uint32_t m = 0; m < per_id; ++m)
            row[m * nxs + at] = rng_.normal(core::RngPurpose::kContinuumNoise, id, st, set, m);
        }
        const auto base = static_cast<std::size_t>(f.index(0, j, k));
        for (std::uint32_t m = 0; m < per_id; ++m) {
          float* dst = out + m * stride + base;
          const double* src = row + m * nxs;
          for (std::size_t i = 0; i < nxs; ++i) dst[i] = static_cast<float>(src[i]);
        }
      }
  };
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    // The concentration's normals are indices 4 (W_A) and 5 (W_B) of set A's
    // per-face stream, so the first four are the same numbers with or without it.
    const bool two = params_.weights.two_noises;
    fill(flux_[d], noise_a_[d].data(), d, params_.concentration ? (two ? 6 : 5) : 4, 0);
    if (two) fill(flux_[d], noise_b_[d].data(), d, 4, 1);
  }
  fill(node_, node_noise_.data(), kNodeSlot, params_.weights.two_noises ? 2 : 1, 0);
}

// Primitive variables and transport coefficients on every local cell, ghosts included.
void CollocatedRK3::primitives(const core::Field& U) {
  const IdealGas& gas = params_.gas;
  const std::size_t n = U.layout().volume();
  const double* rho = U.component(kRho);
  const double* jx = U.component(kJx);
  const double* jy = U.component(kJy);
  const double* jz = U.component(kJz);
  const double* E = U.component(kEnergy);
  double* vx = prim_.component(kVx);
  double* vy = prim_.component(kVy);
  double* vz = prim_.component(kVz);
  double* T = prim_.component(kT);
  double* P = prim_.component(kP);
  double* eta = prim_.component(kEta);
  double* kap = prim_.component(kKappa);
  const double inv_cv = 1.0 / gas.cv(), inv_m = 1.0 / gas.mass;
  for (std::size_t c = 0; c < n; ++c) {
    const double r = rho[c], ir = 1.0 / r;
    const double ux = jx[c] * ir, uy = jy[c] * ir, uz = jz[c] * ir;
    const double t = (E[c] * ir - 0.5 * (ux * ux + uy * uy + uz * uz)) * inv_cv;
    vx[c] = ux;
    vy[c] = uy;
    vz[c] = uz;
    T[c] = t;
    P[c] = r * t * inv_m;
  }
  if (gas.hard_sphere) {
    // Both ∝ √T: one square root per cell.
    const double ce = gas.eta(1.0), ck = gas.kappa(1.0);
    for (std::size_t c = 0; c < n; ++c) {
      const double r = std::sqrt(std::max(T[c], 0.0));
      eta[c] = ce * r;
      kap[c] = ck * r;
    }
  } else {
    std::fill_n(eta, n, gas.eta0);
    std::fill_n(kap, n, gas.kappa0);
  }
  if (params_.concentration) {
    const double* rc = U.component(kRhoC);
    double* c = prim_.component(kC);
    for (std::size_t m = 0; m < n; ++m) c[m] = rc[m] / rho[m];
  }
}

// Ghost cells of the non-periodic domain faces (docs/theory.md §2.1): ghost
// layer g mirrors interior cell g − 1 from the face, each primitive even or odd
// about its face value. At walls ρ and T (so P) are even and v_n odd, the
// mirror image of the Euler equations, so the hyperbolic part stays
// skew-adjoint next to the wall; an isothermal wall acts only through its
// heat flux on the wall face (an odd T ghost would make P of mixed parity and
// measurably raises the variances of T and v_x in the wall cells). Reservoirs:
// every primitive odd about the reservoir value. Directions are done in order
// over the full transverse extent (ghosts included), so an edge or corner
// ghost is the composition of the reflections.
void CollocatedRK3::fill_boundary_ghosts(core::Field& U) const {
  const IdealGas& gas = params_.gas;
  const double cv = gas.cv();
  const auto& L = U.layout();
  const core::Box& box = dec_->local_box();
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    for (int side = 0; side < 2; ++side) {
      if (!dec_->on_domain_boundary(d, side)) continue;
      const FaceBoundary& b = params_.boundaries[d][side];
      // Face values and parities: X_g = 2 X_b − X_i (odd) or X_i (even).
      const bool res = b.reservoir(), noslip = b.no_slip();
      const bool conc = params_.concentration, cfix = b.fixed_concentration();
      std::array<double, 3> vb{};
      for (int a = 0; a < 3; ++a) vb[a] = a == d ? (res ? b.velocity[a] : 0.0) : b.velocity[a];
      std::array<int, 3> lo{}, hi{};
      for (int e = 0; e < 3; ++e) {
        lo[e] = -L.ghost[e];
        hi[e] = box.n[e] + L.ghost[e];
      }
      const std::ptrdiff_t sd = U.stride(d);
      for (int g = 1; g <= kGhost; ++g) {
        const int ig = side == 0 ? -g : box.n[d] - 1 + g;
        const int ii = side == 0 ? g - 1 : box.n[d] - g;
        std::array<int, 3> l0 = lo, l1 = hi;
        l0[d] = ig;
        l1[d] = ig + 1;
        for (int k = l0[2]; k < l1[2]; ++k)
          for (int j = l0[1]; j < l1[1]; ++j)
            for (int i = l0[0]; i < l1[0]; ++i) {
              const std::ptrdiff_t cg = U.index(i, j, k), ci = cg + (ii - ig) * sd;
              const double r = U.component(kRho)[ci];
              double v[3];
              double v2 = 0;
              for (int a = 0; a < 3; ++a) {
                v[a] = U.component(kJx + a)[ci] / r;
                v2 += v[a] * v[a];
              }
              const double T = (U.component(kEnergy)[ci] / r - 0.5 * v2) / cv;
              const double rg = res ? 2 * b.density - r : r;
              const double Tg = res ? 2 * b.temperature - T : T;
              double vg2 = 0;
              for (int a = 0; a < 3; ++a) {
                const bool odd = a == d || noslip;
                const double vg = odd ? 2 * vb[a] - v[a] : v[a];
                U.component(kJx + a)[cg] = rg * vg;
                vg2 += vg * vg;
              }
              U.component(kRho)[cg] = rg;
              U.component(kEnergy)[cg] = rg * (cv * Tg + 0.5 * vg2);
              if (conc) {
                // c is passive (no pressure coupling): odd about c_w where it is
                // held fixed, even at a no-flux wall.
                const double c = U.component(kRhoC)[ci] / r;
                U.component(kRhoC)[cg] = rg * (cfix ? 2 * b.concentration - c : c);
              }
            }
      }
    }
  }
}

template <int D>
void CollocatedRK3::node_noise_factors(const std::array<int, 3>& n, std::array<double, D>& fac) const {
  const double amp = params_.wall_noise_correction ? std::sqrt(2.0) : 1.0;
  fac.fill(1.0);
  const core::Box& box = dec_->local_box();
  for (int p = 0; p < D; ++p) {
    const int e = act_[p];
    for (int side = 0; side < 2; ++side) {
      if (!dec_->on_domain_boundary(e, side) || n[e] != (side == 0 ? 0 : box.n[e])) continue;
      for (int q = 0; q < D; ++q) fac[q] *= amp;
      if (params_.boundaries[e][side].no_slip())
        for (int q = 0; q < D; ++q)
          if (q != p) fac[q] = 0.0;
    }
  }
}

// The node part of the stress (docs/theory.md §2): T_ba = η_n [G_a v_b − (2/3) δ_ab G·v]
// + ζ δ_ab G·v, plus the node noise on the diagonal. Nodes are the low corners
// of the cells, one more than the cells along every active direction. D is the
// number of active directions (compile time, so the stencil loops unroll and
// the x loop vectorises); act_ lists them.
template <int D>
void CollocatedRK3::node_stress_d(double amp_scale, double w) {
  constexpr int kCells = 1 << D;
  const auto& L = node_.layout();
  // The cells around a node: offsets {0, −s} along each active direction; sgn
  // is +1 on the high side, −1 on the low side.
  std::array<std::ptrdiff_t, kCells> off{};
  std::array<std::array<double, D>, kCells> sgn{};
  for (int m = 0; m < kCells; ++m)
    for (int p = 0; p < D; ++p) {
      const bool hi = (m >> p) & 1;
      sgn[m][p] = hi ? 1.0 : -1.0;
      if (!hi) off[m] -= prim_.stride(act_[p]);
    }
  std::array<double, D> gscale{};
  for (int p = 0; p < D; ++p) gscale[p] = 2.0 / kCells / dx_[act_[p]];  // 1/(2^(D−1) Δx)
  const double inv_n = 1.0 / kCells, zeta = params_.gas.zeta;
  const bool noisy = params_.noise, two = params_.weights.two_noises;
  const double amp0 = amp_scale / std::sqrt(dV_), wb = two ? w : 0.0;
  const double* v[D];
  for (int q = 0; q < D; ++q) v[q] = prim_.component(kVx + act_[q]);
  const double* T = prim_.component(kT);
  const double* eta = prim_.component(kEta);
  const float* pa = node_noise_.data();
  const float* pb = two ? pa + node_.component_stride() : pa;
  double* out[D][D];
  for (int p = 0; p < D; ++p)
    for (int q = 0; q < D; ++q) out[p][q] = node_.component(act_[p] * 3 + act_[q]);
  // One node: c0 its high cell in prim_, n0 its index in node_, fac the node
  // noise factor per diagonal (1 in the bulk; multiplying by 1 is exact).
  auto node = [&](std::ptrdiff_t c0, std::ptrdiff_t n0, const std::array<double, D>& fac) {
        double eta_n = 0, T_n = 0;
        double G[D][D] = {};  // G[p][q] = ∂_{act p} v_{act q}
        for (int m = 0; m < kCells; ++m) {
          const std::ptrdiff_t c = c0 + off[m];
          eta_n += eta[c];
          T_n += T[c];
          for (int p = 0; p < D; ++p)
            for (int q = 0; q < D; ++q) G[p][q] += sgn[m][p] * v[q][c];
        }
        eta_n *= inv_n;
        T_n *= inv_n;
        double div = 0;
        for (int p = 0; p < D; ++p) {
          for (int q = 0; q < D; ++q) G[p][q] *= gscale[p];
          div += G[p][p];
        }
        const double phi =
            noisy ? amp0 * std::sqrt(2.0 * (eta_n / 3.0 + zeta) * T_n) * (pa[n0] + wb * pb[n0]) : 0.0;
        // T_{b a} (flux of j_a through b-faces) = η G[a][b] + diagonal terms.
        for (int p = 0; p < D; ++p)
          for (int q = 0; q < D; ++q)
            out[p][q][n0] = eta_n * G[q][p] + (p == q ? (zeta - 2.0 / 3.0 * eta_n) * div + fac[p] * phi : 0.0);
  };
  // The bulk: whole rows through the vectorised kernel (same numbers as `node`).
  NodeRow<D> row;
  row.off = off;
  row.gscale = gscale;
  row.inv_n = inv_n;
  row.zeta = zeta;
  row.amp0 = amp0;
  row.w = wb;
  const auto row_kernel = noisy ? &node_row<D, true> : &node_row<D, false>;
  for (int k = 0; k < L.extent(2); ++k)
    for (int j = 0; j < L.extent(1); ++j) {
      const std::ptrdiff_t c_row = prim_.index(0, j, k), n_row = node_.index(0, j, k);
      for (int q = 0; q < D; ++q) row.v[q] = v[q] + c_row;
      row.T = T + c_row;
      row.eta = eta + c_row;
      row.pa = pa + n_row;
      row.pb = pb + n_row;
      for (int p = 0; p < D; ++p)
        for (int q = 0; q < D; ++q) row.out[p][q] = out[p][q] + n_row;
      row_kernel(row, L.extent(0));
    }
  if (!any_boundary_ || !noisy) return;
  // Nodes on wall and reservoir planes: the noise of the image system (§2.1).
  for (int p = 0; p < D; ++p) {
    const int e = act_[p];
    for (int side = 0; side < 2; ++side) {
      if (!dec_->on_domain_boundary(e, side)) continue;
      std::array<int, 3> l0{0, 0, 0}, l1{L.extent(0), L.extent(1), L.extent(2)};
      l0[e] = side == 0 ? 0 : L.extent(e) - 1;
      l1[e] = l0[e] + 1;
      std::array<double, D> fac;
      for (int k = l0[2]; k < l1[2]; ++k)
        for (int j = l0[1]; j < l1[1]; ++j)
          for (int i = l0[0]; i < l1[0]; ++i) {
            node_noise_factors<D>({i, j, k}, fac);
            node(prim_.index(i, j, k), node_.index(i, j, k), fac);
          }
    }
  }
}

// Fluxes through every d-face of the owned cells (n_d + 1 faces along d).
template <int D>
void CollocatedRK3::face_fluxes_d(int d, const core::Field& U, double amp_scale, double w) {
  constexpr int kNodes = 1 << (D - 1);
  core::Field& F = flux_[d];
  const auto& L = F.layout();
  const std::ptrdiff_t sd = U.stride(d);
  const double inv_dx = 1.0 / dx_[d];
  const double gm1 = IdealGas::kGamma - 1.0;
  const bool noisy = params_.noise, two = params_.weights.two_noises;
  const double amp0 = amp_scale / std::sqrt(dV_), wb = two ? w : 0.0;
  const bool conc = params_.concentration;
  const double* u[6] = {U.component(0), U.component(1), U.component(2), U.component(3), U.component(4),
                        conc ? U.component(kRhoC) : nullptr};
  const double* cc = conc ? prim_.component(kC) : nullptr;
  const double chi = params_.chi, mass = params_.gas.mass;
  const double* v[3] = {prim_.component(kVx), prim_.component(kVy), prim_.component(kVz)};
  const double* T = prim_.component(kT);
  const double* eta = prim_.component(kEta);
  const double* kap = prim_.component(kKappa);
  double* out[6] = {F.component(0), F.component(1), F.component(2), F.component(3), F.component(4),
                    conc ? F.component(kRhoC) : nullptr};
  const float* na = noise_a_[d].data();
  const float* nb = two ? noise_b_[d].data() : na;
  const std::size_t ns = F.component_stride();  // the noise has the layout of the fluxes
  const float* wa[5] = {na, na + ns, na + 2 * ns, na + 3 * ns, conc ? na + 4 * ns : nullptr};
  const float* wbp[5] = {nb, nb + ns, nb + 2 * ns, nb + 3 * ns, conc ? na + (two ? 5 : 4) * ns : nullptr};
  // Nodes of a d-face: node (i, j, k) and its neighbours along the other active directions.
  std::array<std::ptrdiff_t, kNodes> noff{};
  if constexpr (D > 1) {
    int nn = 1;
    for (int p = 0; p < D; ++p) {
      const int e = act_[p];
      if (e == d) continue;
      for (int m = 0; m < nn && nn + m < kNodes; ++m) noff[nn + m] = noff[m] + node_.stride(e);
      nn *= 2;
    }
  }
  const double inv_nn = 1.0 / kNodes;
  const double* Tn[3] = {node_.component(d * 3 + 0), node_.component(d * 3 + 1), node_.component(d * 3 + 2)};
  // The pieces of one face's flux: interpolated state uf, its pressure Pf, the
  // dissipative + stochastic momentum flux tau and heat flux q (entering with
  // a minus sign). cp: the high cell, f: the face, nd: its first node; fm, fq:
  // factors of the momentum and heat noise (1 in the bulk; ×1 is exact); qc
  // the diffusive + stochastic flux of ρc (entering with a minus sign), fc
  // the factor of its noise.
  struct Parts {
    double uf[6], Pf, tau[3], qd, qn, T_f, kap_f, qc;  // q = qd + qn (deterministic, noise)
  };
  auto parts = [&](std::ptrdiff_t cp, std::ptrdiff_t f, std::ptrdiff_t nd, const double* fm, double fq, double fc,
                   Parts& o) {
        const std::ptrdiff_t cm = cp - sd;
        // Hyperbolic flux of the fourth-order interpolated state.
        double* uf = o.uf;
        for (int c = 0; c < 5; ++c)
          uf[c] = (7.0 / 12.0) * (u[c][cm] + u[c][cp]) - (1.0 / 12.0) * (u[c][cm - sd] + u[c][cp + sd]);
        const double ir = 1.0 / uf[0];
        const double vf[3] = {uf[1] * ir, uf[2] * ir, uf[3] * ir};
        o.Pf = gm1 * (uf[4] - 0.5 * uf[0] * (vf[0] * vf[0] + vf[1] * vf[1] + vf[2] * vf[2]));
        // Dissipative and stochastic fluxes τ (entering with a minus sign).
        const double eta_f = 0.5 * (eta[cm] + eta[cp]), kap_f = 0.5 * (kap[cm] + kap[cp]);
        const double T_f = 0.5 * (T[cm] + T[cp]);
        o.qd = kap_f * (T[cp] - T[cm]) * inv_dx;
        o.qn = 0.0;
        o.T_f = T_f;
        o.kap_f = kap_f;
        double* tau = o.tau;
        for (int a = 0; a < 3; ++a) {
          double node_part = 0;
          for (int m = 0; m < kNodes; ++m) node_part += Tn[a][nd + noff[m]];
          tau[a] = eta_f * (v[a][cp] - v[a][cm]) * inv_dx + node_part * inv_nn;
        }
        if (noisy) {
          const double am = amp0 * std::sqrt(2.0 * eta_f * T_f), aq = amp0 * std::sqrt(2.0 * kap_f) * T_f;
          for (int a = 0; a < 3; ++a) tau[a] += (am * fm[a]) * (wa[a][f] + wb * wbp[a][f]);
          o.qn = (aq * fq) * (wa[3][f] + wb * wbp[3][f]);
        }
        if (conc) {
          // ρc: the same interpolated state; compact Fick flux ρ_f χ ∇c and the
          // noise sqrt(2 χ m ρ_f c_f (1 − c_f)) W/sqrt(ΔV Δt) (docs/theory.md §2.2).
          uf[5] = (7.0 / 12.0) * (u[5][cm] + u[5][cp]) - (1.0 / 12.0) * (u[5][cm - sd] + u[5][cp + sd]);
          const double rho_f = 0.5 * (u[0][cm] + u[0][cp]), c_f = 0.5 * (cc[cm] + cc[cp]);
          o.qc = rho_f * chi * (cc[cp] - cc[cm]) * inv_dx;
          if (noisy) {
            const double ac = amp0 * std::sqrt(2.0 * chi * mass * rho_f * std::max(c_f * (1.0 - c_f), 0.0));
            o.qc += (ac * fc) * (wa[4][f] + wb * wbp[4][f]);
          }
        }
  };
  // The open-face flux (bulk, periodic and reservoir faces).
  auto open_face = [&](std::ptrdiff_t cp, std::ptrdiff_t f, std::ptrdiff_t nd, const double* fm, double fq,
                       double fc) {
    Parts o;
    parts(cp, f, nd, fm, fq, fc, o);
    const std::ptrdiff_t cm = cp - sd;
    const double* uf = o.uf;
    const double vn = uf[1 + d] * (1.0 / uf[0]);
    double work = 0;
    for (int a = 0; a < 3; ++a) work += o.tau[a] * 0.5 * (v[a][cm] + v[a][cp]);
    out[0][f] = uf[1 + d];
    for (int a = 0; a < 3; ++a) out[1 + a][f] = uf[1 + a] * vn + (a == d ? o.Pf : 0.0) - o.tau[a];
    out[4][f] = (uf[4] + o.Pf) * vn - (o.qd + o.qn) - work;
    if (conc) out[5][f] = uf[5] * vn - o.qc;
  };
  // The bulk: whole rows through the vectorised kernel (same numbers as open_face).
  FaceRow row;
  row.sd = sd;
  row.inv_dx = inv_dx;
  row.gm1 = gm1;
  row.amp0 = amp0;
  row.w = wb;
  row.inv_nn = inv_nn;
  row.chi = chi;
  row.mass = mass;
  for (int m = 0; m < kNodes; ++m) row.noff[m] = noff[m];
  using Kernel = void (*)(const FaceRow&, int);
  static constexpr Kernel kKernels[3][2][2] = {
      {{&face_row<kNodes, 0, false, false>, &face_row<kNodes, 0, false, true>},
       {&face_row<kNodes, 0, true, false>, &face_row<kNodes, 0, true, true>}},
      {{&face_row<kNodes, 1, false, false>, &face_row<kNodes, 1, false, true>},
       {&face_row<kNodes, 1, true, false>, &face_row<kNodes, 1, true, true>}},
      {{&face_row<kNodes, 2, false, false>, &face_row<kNodes, 2, false, true>},
       {&face_row<kNodes, 2, true, false>, &face_row<kNodes, 2, true, true>}}};
  const Kernel row_kernel = kKernels[d][noisy ? 1 : 0][conc ? 1 : 0];
  for (int k = 0; k < L.extent(2); ++k)
    for (int j = 0; j < L.extent(1); ++j) {
      const std::ptrdiff_t c_row = U.index(0, j, k), f_row = F.index(0, j, k), n_row = node_.index(0, j, k);
      for (int c = 0; c < 6; ++c) {
        row.u[c] = u[c] ? u[c] + c_row : nullptr;
        row.out[c] = out[c] ? out[c] + f_row : nullptr;
      }
      for (int a = 0; a < 3; ++a) {
        row.v[a] = v[a] + c_row;
        row.node[a] = Tn[a] + n_row;
      }
      row.T = T + c_row;
      row.eta = eta + c_row;
      row.kap = kap + c_row;
      row.cc = cc ? cc + c_row : nullptr;
      for (int c = 0; c < 5; ++c) {
        row.wa[c] = wa[c] ? wa[c] + f_row : nullptr;
        row.wb[c] = wbp[c] ? wbp[c] + f_row : nullptr;
      }
      row_kernel(row, L.extent(0));
      // Without boundary faces to overwrite, each cell row's divergence is
      // taken as soon as its two face rows exist, while they are in cache
      // (the same sums in the same order as the separate pass in rhs()).
      if (!any_boundary_) {
        if (d == 0) divergence_row(0, j, k);
        else if (d == 1 && j > 0) divergence_row(1, j - 1, k);
        else if (d == 2 && k > 0) divergence_row(2, j, k - 1);
      }
    }
  if (!any_boundary_) return;
  // Faces on the non-periodic domain faces along d (docs/theory.md §2.1).
  const double r2 = params_.wall_noise_correction ? std::sqrt(2.0) : 1.0;
  const core::Box& box = dec_->local_box();
  for (int side = 0; side < 2; ++side) {
    if (!dec_->on_domain_boundary(d, side)) continue;
    const FaceBoundary& b = params_.boundaries[d][side];
    // Noise factors: a stochastic flux whose deterministic counterpart is even
    // under the reflection gets √2, an odd one 0.
    double fm[3];
    for (int a = 0; a < 3; ++a) fm[a] = (a == d || b.no_slip()) ? r2 : 0.0;
    const double fq = b.isothermal() ? r2 : 0.0;
    // c: Dirichlet (odd ghosts, the compact gradient is 2(c_1 − c_w)/Δx) gets
    // √2, a no-flux wall nothing.
    const double fc = b.fixed_concentration() ? r2 : 0.0;
    const int fi = side == 0 ? 0 : box.n[d];
    std::array<int, 3> l0{0, 0, 0}, l1{L.extent(0), L.extent(1), L.extent(2)};
    l0[d] = fi;
    l1[d] = fi + 1;
    for (int k = l0[2]; k < l1[2]; ++k)
      for (int j = l0[1]; j < l1[1]; ++j)
        for (int i = l0[0]; i < l1[0]; ++i) {
          const std::ptrdiff_t cp = U.index(i, j, k), f = F.index(i, j, k), nd = node_.index(i, j, k);
          if (b.reservoir()) {
            open_face(cp, f, nd, fm, fq, fc);
            continue;
          }
          // A wall: no mass or advected flux through it by construction (the
          // interpolated normal momentum would be 0 only up to rounding), the
          // pressure and normal stress on it, the shear stress of a no-slip
          // wall (none on a slip wall), the heat flux of an isothermal wall
          // (none through an adiabatic one), and the work of the wall
          // velocity u_w against the shear stress.
          Parts o;
          parts(cp, f, nd, fm, fq, fc, o);
          double work = 0;
          for (int a = 0; a < 3; ++a) {
            if (a == d) continue;
            if (!b.no_slip()) o.tau[a] = 0.0;
            work += o.tau[a] * b.velocity[a];
          }
          // Isothermal: the heat flux of the wall-face gradient 2(T_1 − T_w)/Δx
          // (the ghosts are even in T, see fill_boundary_ghosts).
          const double Tin = side == 0 ? T[cp] : T[cp - sd];
          const double q = b.isothermal() ? (side == 0 ? 2.0 : -2.0) * o.kap_f * (Tin - b.temperature) * inv_dx + o.qn
                                          : 0.0;
          out[0][f] = 0.0;
          for (int a = 0; a < 3; ++a) out[1 + a][f] = (a == d ? o.Pf : 0.0) - o.tau[a];
          out[4][f] = -q - work;
          if (conc) out[5][f] = b.fixed_concentration() ? -o.qc : 0.0;
        }
  }
}

// dU += (F_low − F_high)/Δx_d for the owned cells of row (j, k), every component.
void CollocatedRK3::divergence_row(int d, int j, int k) {
  const core::Field& F = flux_[d];
  const std::ptrdiff_t sf = F.stride(d);
  const double inv_dx = 1.0 / dx_[d];
  const int n = dec_->local_box().n[0];
  for (int c = 0; c < ncomp_; ++c) {
    const double* f = F.component(c) + F.index(0, j, k);
    double* r = dU_.component(c) + dU_.index(0, j, k);
    for (int i = 0; i < n; ++i) r[i] += (f[i] - f[i + sf]) * inv_dx;
  }
}

void CollocatedRK3::rhs(const core::Field& U, double dt, double w, double register_weight) {
  primitives(U);
  const double amp_scale = params_.noise_scale / std::sqrt(dt);
  switch (dim_) {
    case 1: node_stress_d<1>(amp_scale, w); break;
    case 2: node_stress_d<2>(amp_scale, w); break;
    case 3: node_stress_d<3>(amp_scale, w); break;
    default: break;
  }
  const core::Box& box = dec_->local_box();
  for (int c = 0; c < ncomp_; ++c) std::fill_n(dU_.component(c), dU_.layout().volume(), 0.0);
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    if (dim_ == 1) face_fluxes_d<1>(d, U, amp_scale, w);
    if (dim_ == 2) face_fluxes_d<2>(d, U, amp_scale, w);
    if (dim_ == 3) face_fluxes_d<3>(d, U, amp_scale, w);
    const core::Field& F = flux_[d];
    if (any_boundary_)  // else face_fluxes_d took the divergence row by row
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j) divergence_row(d, j, k);
    // The flux register integrates exactly the fluxes the cells received.
    for (const FluxRegister::LocalFace& face : register_.local_faces(d)) {
      const std::ptrdiff_t fi = F.index(face.index[0], face.index[1], face.index[2]);
      for (int c = 0; c < ncomp_; ++c) register_.add(face.n, c, register_weight * F.component(c)[fi]);
    }
  }
}

void CollocatedRK3::advance(core::Field& U, double dt, std::int64_t step) {
  if (!(dt > 0)) throw Error("CollocatedRK3::advance: dt must be positive");
  const core::Box& box = dec_->local_box();
  register_.clear();
  auto t0 = Clock::now();
  if (params_.noise) draw_noise(step);
  seconds_[0] += seconds_since(t0);
  const RK3Weights& wt = params_.weights;

  // Owned-cell update: out = (1 − b) U + b (S + dt dU), written as
  // U + b (S + dt dU − U) so that the weights sum to one exactly (1/3 + 2/3
  // rounds to 1 − 2⁻⁵⁴, which would drain mass and energy by 6e-17 a step).
  auto combine = [&](core::Field& out, const core::Field& Un, double b, const core::Field& S) {
    for (int c = 0; c < ncomp_; ++c) {
      const double* un = Un.component(c);
      const double* s = S.component(c);
      const double* r = dU_.component(c);
      double* o = out.component(c);
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j) {
          const std::ptrdiff_t u0 = Un.index(0, j, k), r0 = dU_.index(0, j, k);
          for (int i = 0; i < box.n[0]; ++i) o[u0 + i] = un[u0 + i] + b * (s[u0 + i] + dt * r[r0 + i] - un[u0 + i]);
        }
    }
  };
  auto stage = [&](core::Field& S, double w, double reg) {
    auto th = Clock::now();
    dec_->exchange_halos(S);
    if (any_boundary_) fill_boundary_ghosts(S);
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
}

double CollocatedRK3::stable_dt(const core::Field& U, double cfl) const {
  const IdealGas& gas = params_.gas;
  const core::Box& box = dec_->local_box();
  double rate = 0, nu_max = 0;
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const double r = U(kRho, i, j, k);
        const double vx = U(kJx, i, j, k) / r, vy = U(kJy, i, j, k) / r, vz = U(kJz, i, j, k) / r;
        const double T = (U(kEnergy, i, j, k) / r - 0.5 * (vx * vx + vy * vy + vz * vz)) / gas.cv();
        const double cs = gas.sound_speed(std::max(T, 0.0));
        const double v[3] = {vx, vy, vz};
        double s = 0;
        for (int d = 0; d < 3; ++d)
          if (active_[d]) s += (std::abs(v[d]) + cs) / dx_[d];
        rate = std::max(rate, s);
        nu_max = std::max(nu_max, std::max(4.0 / 3.0 * gas.eta(T), gas.kappa(T) / gas.cv()) / r);
        if (params_.concentration) nu_max = std::max(nu_max, params_.chi);
      }
  const core::Comm comm = dec_->comm();
  rate = comm.max(rate);
  nu_max = comm.max(nu_max);
  double inv_dx2 = 0;
  for (int d = 0; d < 3; ++d)
    if (active_[d]) inv_dx2 += 1.0 / (dx_[d] * dx_[d]);
  const double dt_adv = rate > 0 ? cfl / rate : 1e300;
  // Explicit RK3 is stable for real negative ΔtL down to about −2.5; the
  // compact Laplacian's largest eigenvalue is 4 ν Σ 1/Δx².
  const double dt_diff = nu_max > 0 ? cfl * 2.5 / (4.0 * nu_max * inv_dx2) : 1e300;
  return std::min(dt_adv, dt_diff);
}

void CollocatedRK3::fill_ghosts(core::Field& U) const {
  dec_->exchange_halos(U);
  if (any_boundary_) fill_boundary_ghosts(U);
}

// The same arithmetic as the continuum's output always used (bitwise).
void CollocatedRK3::cell_fields(const core::Field& U, core::Field& out) const {
  const core::Box& box = dec_->local_box();
  const double cv = params_.gas.cv();
  const bool conc = params_.concentration;
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const double r = U(kRho, i, j, k);
        const double v[3] = {U(kJx, i, j, k) / r, U(kJy, i, j, k) / r, U(kJz, i, j, k) / r};
        out(0, i, j, k) = (U(kEnergy, i, j, k) / r - 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])) / cv;
        for (int a = 0; a < 3; ++a) out(1 + a, i, j, k) = v[a];
        if (conc) out(4, i, j, k) = U(kRhoC, i, j, k) / r;
      }
}

}  // namespace fluctus::llns
