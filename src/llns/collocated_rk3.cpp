#include "fluctus/llns/collocated_rk3.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fluctus/core/error.hpp"

namespace fluctus::llns {

namespace {

using Clock = std::chrono::steady_clock;

// Components of the primitive scratch field.
enum : int { kVx = 0, kVy = 1, kVz = 2, kT = 3, kP = 4, kEta = 5, kKappa = 6 };

// Slot of a random-number id: faces along x, y, z, and nodes.
constexpr int kNodeSlot = 3;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

RK3Weights RK3Weights::donev() {
  const double s2 = std::sqrt(2.0), s3 = std::sqrt(3.0);
  return {(2 * s2 + s3) / 5, (-4 * s2 + 3 * s3) / 5, (s2 - 2 * s3) / 10, true};
}
RK3Weights RK3Weights::balboa() {
  const double s3 = std::sqrt(3.0);
  return {-s3, s3, 0.0, true};
}
RK3Weights RK3Weights::single_noise() { return {0.0, 0.0, 0.0, false}; }

CollocatedRK3::CollocatedRK3(const core::Decomposition& dec, const LlnsParams& params)
    : dec_(&dec), params_(params), rng_(0) {
  const core::Grid& g = dec.grid();
  for (int d = 0; d < 3; ++d) {
    active_[d] = g.active(d);
    dx_[d] = g.dx(d);
    if (active_[d] && !dec.periodic(d))
      throw Error(ErrorKind::kConfig, "continuum",
                  std::string("the collocated solver supports periodic directions only so far; direction ") +
                      "xyz"[d] + " is not periodic");
  }
  dV_ = g.cell_volume();
  for (int d = 0; d < 3; ++d)
    if (active_[d]) act_[dim_++] = d;
  if (dim_ == 0) throw Error(ErrorKind::kConfig, "continuum", "the grid has no active direction (every cell count is 1)");
  prim_ = dec.make_field({"vx", "vy", "vz", "T", "P", "eta", "kappa"}, kGhost);
  stage_ = make_state();
  dU_ = dec.make_field({"rho", "jx", "jy", "jz", "E"}, 0);
  core::Centering node;
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    node.stagger[d] = 1;
    flux_[d] = dec.make_field({"rho", "jx", "jy", "jz", "E"}, 0, core::Centering::face(d));
    noise_a_[d] = dec.make_field({"wx", "wy", "wz", "wE"}, 0, core::Centering::face(d));
    noise_b_[d] = dec.make_field({"wx", "wy", "wz", "wE"}, 0, core::Centering::face(d));
  }
  node_noise_a_ = dec.make_field({"phi"}, 0, node);
  node_noise_b_ = dec.make_field({"phi"}, 0, node);
  node_ = dec.make_field({"Txx", "Txy", "Txz", "Tyx", "Tyy", "Tyz", "Tzx", "Tzy", "Tzz"}, 0, node);
}

void CollocatedRK3::set_seed(std::uint32_t seed) { rng_ = core::Rng(seed); }

core::Field CollocatedRK3::make_state() const {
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
  auto fill = [&](core::Field& f, int slot, std::uint32_t per_id, std::uint32_t set) {
    const auto& L = f.layout();
    const int nx = L.extent(0);  // faces/nodes along x, ghost-free layouts
    for (int k = 0; k < L.extent(2); ++k)
      for (int j = 0; j < L.extent(1); ++j) {
        double* out = f.component(0) + f.index(0, j, k);
        const std::array<int, 3> I0{box.lo[0], box.lo[1] + j, box.lo[2] + k};
        // The row's ids are contiguous except where a periodic x wraps (last entry).
        int n_contig = nx;
        if (L.centering.stagger[0] == 1 && active_[0] && dec_->periodic(0) && box.lo[0] + nx - 1 >= g.cells(0))
          n_contig = nx - 1;
        rng_.fill_normal(core::RngPurpose::kContinuumNoise, id_of(slot, I0), static_cast<std::size_t>(n_contig),
                         per_id, st, set, out, f.component_stride());
        for (int i = n_contig; i < nx; ++i) {
          const std::uint64_t id = id_of(slot, {box.lo[0] + i, I0[1], I0[2]});
          for (std::uint32_t m = 0; m < per_id; ++m)
            out[m * f.component_stride() + static_cast<std::size_t>(i)] =
                rng_.normal(core::RngPurpose::kContinuumNoise, id, st, set, m);
        }
      }
  };
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    fill(noise_a_[d], d, 4, 0);
    if (params_.weights.two_noises) fill(noise_b_[d], d, 4, 1);
  }
  fill(node_noise_a_, kNodeSlot, 1, 0);
  if (params_.weights.two_noises) fill(node_noise_b_, kNodeSlot, 1, 1);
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
  const double* pa = node_noise_a_.component(0);
  const double* pb = two ? node_noise_b_.component(0) : pa;
  double* out[D][D];
  for (int p = 0; p < D; ++p)
    for (int q = 0; q < D; ++q) out[p][q] = node_.component(act_[p] * 3 + act_[q]);
  for (int k = 0; k < L.extent(2); ++k)
    for (int j = 0; j < L.extent(1); ++j) {
      const std::ptrdiff_t c_row = prim_.index(0, j, k), n_row = node_.index(0, j, k);
      for (int i = 0; i < L.extent(0); ++i) {
        const std::ptrdiff_t c0 = c_row + i, n0 = n_row + i;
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
            out[p][q][n0] = eta_n * G[q][p] + (p == q ? (zeta - 2.0 / 3.0 * eta_n) * div + phi : 0.0);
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
  const double* u[5] = {U.component(0), U.component(1), U.component(2), U.component(3), U.component(4)};
  const double* v[3] = {prim_.component(kVx), prim_.component(kVy), prim_.component(kVz)};
  const double* T = prim_.component(kT);
  const double* eta = prim_.component(kEta);
  const double* kap = prim_.component(kKappa);
  double* out[5] = {F.component(0), F.component(1), F.component(2), F.component(3), F.component(4)};
  const core::Field& na = noise_a_[d];
  const core::Field& nb = two ? noise_b_[d] : noise_a_[d];
  const double* wa[4] = {na.component(0), na.component(1), na.component(2), na.component(3)};
  const double* wbp[4] = {nb.component(0), nb.component(1), nb.component(2), nb.component(3)};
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
  for (int k = 0; k < L.extent(2); ++k)
    for (int j = 0; j < L.extent(1); ++j) {
      const std::ptrdiff_t c_row = U.index(0, j, k), f_row = F.index(0, j, k), n_row = node_.index(0, j, k);
      for (int i = 0; i < L.extent(0); ++i) {
        const std::ptrdiff_t cp = c_row + i, cm = cp - sd, f = f_row + i, nd = n_row + i;
        // Hyperbolic flux of the fourth-order interpolated state.
        double uf[5];
        for (int c = 0; c < 5; ++c)
          uf[c] = (7.0 / 12.0) * (u[c][cm] + u[c][cp]) - (1.0 / 12.0) * (u[c][cm - sd] + u[c][cp + sd]);
        const double ir = 1.0 / uf[0];
        const double vf[3] = {uf[1] * ir, uf[2] * ir, uf[3] * ir};
        const double Pf = gm1 * (uf[4] - 0.5 * uf[0] * (vf[0] * vf[0] + vf[1] * vf[1] + vf[2] * vf[2]));
        const double vn = vf[d];
        // Dissipative and stochastic fluxes τ (entering with a minus sign).
        const double eta_f = 0.5 * (eta[cm] + eta[cp]), kap_f = 0.5 * (kap[cm] + kap[cp]);
        const double T_f = 0.5 * (T[cm] + T[cp]);
        double q = kap_f * (T[cp] - T[cm]) * inv_dx;
        double tau[3];
        for (int a = 0; a < 3; ++a) {
          double node_part = 0;
          for (int m = 0; m < kNodes; ++m) node_part += Tn[a][nd + noff[m]];
          tau[a] = eta_f * (v[a][cp] - v[a][cm]) * inv_dx + node_part * inv_nn;
        }
        if (noisy) {
          const double am = amp0 * std::sqrt(2.0 * eta_f * T_f), aq = amp0 * std::sqrt(2.0 * kap_f) * T_f;
          for (int a = 0; a < 3; ++a) tau[a] += am * (wa[a][f] + wb * wbp[a][f]);
          q += aq * (wa[3][f] + wb * wbp[3][f]);
        }
        double work = 0;
        for (int a = 0; a < 3; ++a) work += tau[a] * 0.5 * (v[a][cm] + v[a][cp]);
        out[0][f] = uf[1 + d];
        for (int a = 0; a < 3; ++a) out[1 + a][f] = uf[1 + a] * vn + (a == d ? Pf : 0.0) - tau[a];
        out[4][f] = (uf[4] + Pf) * vn - q - work;
      }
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
  for (int c = 0; c < 5; ++c) std::fill_n(dU_.component(c), dU_.layout().volume(), 0.0);
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    if (dim_ == 1) face_fluxes_d<1>(d, U, amp_scale, w);
    if (dim_ == 2) face_fluxes_d<2>(d, U, amp_scale, w);
    if (dim_ == 3) face_fluxes_d<3>(d, U, amp_scale, w);
    const core::Field& F = flux_[d];
    const std::ptrdiff_t sf = F.stride(d);
    const double inv_dx = 1.0 / dx_[d];
    for (int c = 0; c < 5; ++c) {
      const double* f = F.component(c);
      double* r = dU_.component(c);
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j) {
          const std::ptrdiff_t f0 = F.index(0, j, k), r0 = dU_.index(0, j, k);
          for (int i = 0; i < box.n[0]; ++i) {
            r[r0 + i] += (f[f0 + i] - f[f0 + i + sf]) * inv_dx;
          }
        }
    }
    // The flux register integrates exactly the fluxes the cells received.
    if (!register_.faces_.empty()) {
      for (std::size_t n = 0; n < register_.faces_.size(); ++n) {
        const FluxRegister::Face& face = register_.faces_[n];
        if (face.dir != d) continue;
        std::array<int, 3> l{};
        bool mine = true;
        for (int e = 0; e < 3; ++e) {
          l[e] = face.cell[e] - box.lo[e];
          if (l[e] < 0 || l[e] >= box.n[e]) mine = false;
        }
        if (!mine) continue;
        const std::ptrdiff_t fi = F.index(l[0], l[1], l[2]);
        for (int c = 0; c < 5; ++c) register_.values_[n * FluxRegister::kMaxComp + c] += register_weight * F.component(c)[fi];
      }
    }
  }
}

void CollocatedRK3::advance(core::Field& U, double dt, std::int64_t step) {
  if (!(dt > 0)) throw Error("CollocatedRK3::advance: dt must be positive");
  const core::Box& box = dec_->local_box();
  register_.values_.assign(register_.faces_.size() * FluxRegister::kMaxComp, 0.0);
  auto t0 = Clock::now();
  if (params_.noise) draw_noise(step);
  seconds_[0] += seconds_since(t0);
  const RK3Weights& wt = params_.weights;

  // Owned-cell update: out = (1 − b) U + b (S + dt dU), written as
  // U + b (S + dt dU − U) so that the weights sum to one exactly (1/3 + 2/3
  // rounds to 1 − 2⁻⁵⁴, which would drain mass and energy by 6e-17 a step).
  auto combine = [&](core::Field& out, const core::Field& Un, double b, const core::Field& S) {
    for (int c = 0; c < 5; ++c) {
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

}  // namespace fluctus::llns
