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
  for (std::size_t c = 0; c < n; ++c) {
    eta[c] = gas.eta(T[c]);
    kap[c] = gas.kappa(T[c]);
  }
}

// The node part of the stress (docs/theory.md §2): T_ba = η_n [G_a v_b − (2/3) δ_ab G·v]
// + ζ δ_ab G·v, plus the node noise on the diagonal. Nodes are the low corners
// of the cells, one more than the cells along every active direction.
void CollocatedRK3::node_stress(double amp_scale, double w) {
  const auto& L = node_.layout();
  std::array<std::ptrdiff_t, 3> s{};
  int ncell = 1;
  for (int d = 0; d < 3; ++d) {
    s[d] = active_[d] ? prim_.stride(d) : 0;
    if (active_[d]) ncell *= 2;
  }
  // The cells around a node: offsets {0, −s_x} × {0, −s_y} × {0, −s_z} over active directions.
  std::array<std::ptrdiff_t, 8> off{};
  std::array<std::array<int, 3>, 8> side{};  // +1 if the cell is on the high side along d
  for (int m = 0; m < ncell; ++m) {
    int bit = 0;
    std::ptrdiff_t o = 0;
    for (int d = 0; d < 3; ++d) {
      side[m][d] = 0;
      if (!active_[d]) continue;
      const int hi = (m >> bit++) & 1;
      side[m][d] = hi ? 1 : -1;
      if (!hi) o -= s[d];
    }
    off[m] = o;
  }
  const double inv_n = 1.0 / ncell, half_pairs = 2.0 / ncell;  // 1/2^(D-1): pairs per gradient
  const double zeta = params_.gas.zeta;
  const bool noisy = params_.noise;
  const double amp0 = amp_scale / std::sqrt(dV_);
  const double* v[3] = {prim_.component(kVx), prim_.component(kVy), prim_.component(kVz)};
  const double* T = prim_.component(kT);
  const double* eta = prim_.component(kEta);
  const double* pa = node_noise_a_.component(0);
  const double* pb = node_noise_b_.component(0);
  const bool two = params_.weights.two_noises;
  std::array<double*, 9> out{};
  for (int c = 0; c < 9; ++c) out[c] = node_.component(c);
  for (int k = 0; k < L.extent(2); ++k)
    for (int j = 0; j < L.extent(1); ++j)
      for (int i = 0; i < L.extent(0); ++i) {
        const std::ptrdiff_t c0 = prim_.index(i, j, k), n0 = node_.index(i, j, k);
        double eta_n = 0, T_n = 0;
        double G[3][3] = {};  // G[b][a] = ∂_b v_a
        for (int m = 0; m < ncell; ++m) {
          const std::ptrdiff_t c = c0 + off[m];
          eta_n += eta[c];
          T_n += T[c];
          for (int b = 0; b < 3; ++b) {
            if (!side[m][b]) continue;
            for (int a = 0; a < 3; ++a) G[b][a] += side[m][b] * v[a][c];
          }
        }
        eta_n *= inv_n;
        T_n *= inv_n;
        double div = 0;
        for (int b = 0; b < 3; ++b)
          if (active_[b]) {
            for (int a = 0; a < 3; ++a) G[b][a] *= half_pairs / dx_[b];
            div += G[b][b];
          }
        double phi = 0;
        if (noisy) {
          const double W = pa[n0] + (two ? w * pb[n0] : 0.0);
          phi = amp0 * std::sqrt(2.0 * (eta_n / 3.0 + zeta) * T_n) * W;
        }
        for (int b = 0; b < 3; ++b)
          for (int a = 0; a < 3; ++a) {
            double t = 0;
            if (active_[a] && active_[b]) {
              t = eta_n * G[a][b];
              if (a == b) t += (zeta - 2.0 / 3.0 * eta_n) * div + phi;
            }
            out[b * 3 + a][n0] = t;
          }
      }
}

// Fluxes through every d-face of the owned cells (n_d + 1 faces along d).
void CollocatedRK3::face_fluxes(int d, const core::Field& U, double amp_scale, double w) {
  core::Field& F = flux_[d];
  const auto& L = F.layout();
  const std::ptrdiff_t sd = U.stride(d);
  const double inv_dx = 1.0 / dx_[d];
  const double gm1 = IdealGas::kGamma - 1.0;
  const bool noisy = params_.noise, two = params_.weights.two_noises;
  const double amp0 = amp_scale / std::sqrt(dV_);
  const double* u[5] = {U.component(0), U.component(1), U.component(2), U.component(3), U.component(4)};
  const double* v[3] = {prim_.component(kVx), prim_.component(kVy), prim_.component(kVz)};
  const double* T = prim_.component(kT);
  const double* eta = prim_.component(kEta);
  const double* kap = prim_.component(kKappa);
  double* out[5] = {F.component(0), F.component(1), F.component(2), F.component(3), F.component(4)};
  const core::Field& na = noise_a_[d];
  const core::Field& nb = noise_b_[d];
  // Nodes of a d-face: node (i, j, k) and its neighbours along the other active directions.
  std::array<std::ptrdiff_t, 4> noff{};
  int nnode = 1;
  noff[0] = 0;
  for (int e = 0; e < 3; ++e) {
    if (e == d || !active_[e]) continue;
    for (int m = 0; m < nnode; ++m) noff[nnode + m] = noff[m] + node_.stride(e);
    nnode *= 2;
  }
  const double inv_nn = 1.0 / nnode;
  const double* Tn[3] = {node_.component(d * 3 + 0), node_.component(d * 3 + 1), node_.component(d * 3 + 2)};
  for (int k = 0; k < L.extent(2); ++k)
    for (int j = 0; j < L.extent(1); ++j)
      for (int i = 0; i < L.extent(0); ++i) {
        const std::ptrdiff_t cp = U.index(i, j, k), cm = cp - sd, f = F.index(i, j, k);
        const std::ptrdiff_t nd = node_.index(i, j, k);
        // Hyperbolic flux of the fourth-order interpolated state.
        double uf[5];
        for (int c = 0; c < 5; ++c)
          uf[c] = (7.0 / 12.0) * (u[c][cm] + u[c][cp]) - (1.0 / 12.0) * (u[c][cm - sd] + u[c][cp + sd]);
        const double ir = 1.0 / uf[0];
        const double vf[3] = {uf[1] * ir, uf[2] * ir, uf[3] * ir};
        const double Pf = gm1 * (uf[4] - 0.5 * uf[0] * (vf[0] * vf[0] + vf[1] * vf[1] + vf[2] * vf[2]));
        const double vn = vf[d];
        double flux[5] = {uf[1 + d], uf[1] * vn, uf[2] * vn, uf[3] * vn, (uf[4] + Pf) * vn};
        flux[1 + d] += Pf;
        // Dissipative and stochastic fluxes τ (entering with a minus sign).
        const double eta_f = 0.5 * (eta[cm] + eta[cp]), kap_f = 0.5 * (kap[cm] + kap[cp]);
        const double T_f = 0.5 * (T[cm] + T[cp]);
        double tau[3], q = kap_f * (T[cp] - T[cm]) * inv_dx;
        for (int a = 0; a < 3; ++a) {
          double node_part = 0;
          for (int m = 0; m < nnode; ++m) node_part += Tn[a][nd + noff[m]];
          tau[a] = eta_f * (v[a][cp] - v[a][cm]) * inv_dx + node_part * inv_nn;
        }
        if (noisy) {
          const double am = amp0 * std::sqrt(2.0 * eta_f * T_f), aq = amp0 * std::sqrt(2.0 * kap_f) * T_f;
          for (int a = 0; a < 3; ++a)
            tau[a] += am * (na.component(a)[f] + (two ? w * nb.component(a)[f] : 0.0));
          q += aq * (na.component(3)[f] + (two ? w * nb.component(3)[f] : 0.0));
        }
        double work = 0;
        for (int a = 0; a < 3; ++a) work += tau[a] * 0.5 * (v[a][cm] + v[a][cp]);
        out[0][f] = flux[0];
        for (int a = 0; a < 3; ++a) out[1 + a][f] = flux[1 + a] - tau[a];
        out[4][f] = flux[4] - q - work;
      }
}

void CollocatedRK3::rhs(const core::Field& U, double dt, double w, double register_weight) {
  primitives(U);
  const double amp_scale = params_.noise_scale / std::sqrt(dt);
  node_stress(amp_scale, w);
  const core::Box& box = dec_->local_box();
  for (int c = 0; c < 5; ++c) std::fill_n(dU_.component(c), dU_.layout().volume(), 0.0);
  for (int d = 0; d < 3; ++d) {
    if (!active_[d]) continue;
    face_fluxes(d, U, amp_scale, w);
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

  // Owned-cell update helper: out = a*U + b*(S + dt*dU).
  auto combine = [&](core::Field& out, double a, const core::Field& Un, double b, const core::Field& S) {
    for (int c = 0; c < 5; ++c) {
      const double* un = Un.component(c);
      const double* s = S.component(c);
      const double* r = dU_.component(c);
      double* o = out.component(c);
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j) {
          const std::ptrdiff_t u0 = Un.index(0, j, k), r0 = dU_.index(0, j, k);
          for (int i = 0; i < box.n[0]; ++i) o[u0 + i] = a * un[u0 + i] + b * (s[u0 + i] + dt * r[r0 + i]);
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
  combine(stage_, 0.0, U, 1.0, U);
  stage(stage_, wt.w2, 1.0 / 6.0);
  combine(stage_, 0.75, U, 0.25, stage_);
  stage(stage_, wt.w3, 2.0 / 3.0);
  combine(U, 1.0 / 3.0, U, 2.0 / 3.0, stage_);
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
