/// \file stress_sampler.cpp
/// \brief Velocity moments per hydro cell, the flight average, and the
/// kinetic and collisional stress and heat flux.
#include "fluctus/particles/stress_sampler.hpp"

#include <algorithm>

#include "fluctus/core/error.hpp"
#include "id_order.hpp"

namespace fluctus::particles {

namespace {

// Moments per volume (× N_ef m): ρ, j (3), M_ab (6: xx xy xz yy yz zz), E, Q (3).
enum : int { kR = 0, kJ = 1, kM = 4, kE = 10, kQ = 11, kMoments = 14 };
constexpr int kColl = 9;  // P^c (6), q^c (3)
constexpr int kPair[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};

const std::vector<std::string>& moment_names() {
  static const std::vector<std::string> kNames{"rho", "jx",  "jy",  "jz", "Mxx", "Mxy", "Mxz",
                                               "Myy", "Myz", "Mzz", "E",  "Qx",  "Qy",  "Qz"};
  return kNames;
}

std::vector<std::string> sum_names() {
  std::vector<std::string> n;
  for (const char* kind : {"flight_", "snapshot_"})
    for (const std::string& m : moment_names()) n.push_back(kind + m);
  for (const char* c : {"Pxx", "Pxy", "Pxz", "Pyy", "Pyz", "Pzz", "qx", "qy", "qz"})
    n.push_back(std::string("collisional_") + c);
  return n;
}

// P_ab, q_a, p of cell moments m[0..13] (component stride s) plus the collisional c[0..8].
void stress_of(const double* m, std::size_t s, const double* c, std::size_t cs, double scale, double* out,
               std::size_t os) {
  const double rho = m[kR * s];
  double P[6] = {}, q[3] = {};
  if (rho > 0.0) {
    const double u[3] = {m[kJ * s] / rho, m[(kJ + 1) * s] / rho, m[(kJ + 2) * s] / rho};
    double M[3][3];
    for (int p = 0; p < 6; ++p) {
      const int a = kPair[p][0], b = kPair[p][1];
      M[a][b] = M[b][a] = scale * m[static_cast<std::size_t>(kM + p) * s];
      P[p] = M[a][b] - scale * m[static_cast<std::size_t>(kJ + a) * s] * u[b];
    }
    const double E = scale * m[kE * s], u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    for (int a = 0; a < 3; ++a)
      q[a] = scale * m[static_cast<std::size_t>(kQ + a) * s] - E * u[a] -
             (u[0] * M[0][a] + u[1] * M[1][a] + u[2] * M[2][a]) + scale * rho * u2 * u[a];
  }
  for (int p = 0; p < 6; ++p) out[static_cast<std::size_t>(p) * os] = P[p] + c[static_cast<std::size_t>(p) * cs];
  for (int a = 0; a < 3; ++a) out[static_cast<std::size_t>(6 + a) * os] = q[a] + c[static_cast<std::size_t>(6 + a) * cs];
  out[9 * os] = (out[0] + out[3 * os] + out[5 * os]) / 3.0;
}

}  // namespace

CellVirial::CellVirial(const core::Grid& hydro, const core::Box& box)
    : box_(box), w_(static_cast<std::size_t>(kValues) * static_cast<std::size_t>(box.count()), 0.0) {
  for (int d = 0; d < 3; ++d) {
    lo_[d] = hydro.origin(d);
    inv_dx_[d] = 1.0 / hydro.dx(d);
    n_[d] = hydro.cells(d);
  }
}

void CellVirial::clear() { std::fill(w_.begin(), w_.end(), 0.0); }

const std::vector<std::string>& stress_component_names() {
  static const std::vector<std::string> kNames{"Pxx", "Pxy", "Pxz", "Pyy", "Pyz", "Pzz", "qx", "qy", "qz", "p"};
  return kNames;
}

StressSampler::StressSampler(const core::Decomposition& dec, const core::Grid& particle_cells,
                             const std::array<int, 3>& refinement, double mass, double n_eff)
    : dec_(&dec),
      cells_(particle_cells),
      f_(refinement),
      mass_(mass),
      n_eff_(n_eff),
      virial_(dec.grid(), dec.local_box()),
      pre_(dec.make_field(moment_names(), 0)),
      post_(dec.make_field(moment_names(), 0)),
      coll_(dec.make_field({"Pxx", "Pxy", "Pxz", "Pyy", "Pyz", "Pzz", "qx", "qy", "qz"}, 0)),
      now_(dec.make_field(stress_component_names(), 0)),
      sum_(dec.make_field(sum_names(), 0)) {
  for (std::size_t d = 0; d < 3; ++d)
    if (dec.local_box().n[d] * refinement[d] != particle_cells.cells(static_cast<int>(d)))
      throw Error("StressSampler: the particle cells do not refine the hydro block");
}

void StressSampler::moments(const ParticleStore& store, core::Field& out) const {
  if (!store.sorted()) throw Error("StressSampler: the store is not sorted by cell");
  const core::Box& hb = out.layout().box;
  // Raw sums in simulation units; × N_ef / V_hydro at the end (the mass is in the moments).
  for (int c = 0; c < kMoments; ++c)
    for (int k = 0; k < hb.n[2]; ++k)
      for (int j = 0; j < hb.n[1]; ++j)
        for (int i = 0; i < hb.n[0]; ++i) out(c, i, j, k) = 0.0;
  const double* vx = store.v(0);
  const double* vy = store.v(1);
  const double* vz = store.v(2);
  detail::IdOrder order;
  std::size_t c = 0;
  for (int k = 0; k < cells_.cells(2); ++k)
    for (int j = 0; j < cells_.cells(1); ++j)
      for (int i = 0; i < cells_.cells(0); ++i, ++c) {
        double s[kMoments] = {};
        const std::uint32_t* in = order.of(store, c);
        for (std::uint32_t n = 0; n < store.cell_count(c); ++n) {
          const std::uint32_t p = in[n];
          const double v[3] = {vx[p], vy[p], vz[p]};
          const double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
          s[kR] += 1.0;
          for (int a = 0; a < 3; ++a) s[kJ + a] += v[a];
          for (int q = 0; q < 6; ++q) s[kM + q] += v[kPair[q][0]] * v[kPair[q][1]];
          s[kE] += 0.5 * v2;
          for (int a = 0; a < 3; ++a) s[kQ + a] += 0.5 * v2 * v[a];
        }
        const int I = i / f_[0], J = j / f_[1], K = k / f_[2];
        for (int q = 0; q < kMoments; ++q) out(q, I, J, K) += s[q];
      }
  const double w = n_eff_ * mass_ / (cells_.cell_volume() * f_[0] * f_[1] * f_[2]);
  for (int q = 0; q < kMoments; ++q)
    for (int k = 0; k < hb.n[2]; ++k)
      for (int j = 0; j < hb.n[1]; ++j)
        for (int i = 0; i < hb.n[0]; ++i) out(q, i, j, k) *= w;
}

void StressSampler::pre_collision(const ParticleStore& store) { moments(store, pre_); }

void StressSampler::post_collision(const ParticleStore& store, double dt, bool collisional) {
  moments(store, post_);
  const core::Box& hb = now_.layout().box;
  const double cw = collisional ? n_eff_ / (dec_->grid().cell_volume() * dt) : 0.0;
  for (int k = 0; k < hb.n[2]; ++k)
    for (int j = 0; j < hb.n[1]; ++j)
      for (int i = 0; i < hb.n[0]; ++i) {
        const double* W = virial_.cell(i, j, k);
        for (int p = 0; p < 6; ++p) {
          const int a = kPair[p][0], b = kPair[p][1];
          coll_(p, i, j, k) = cw * 0.5 * (W[3 * a + b] + W[3 * b + a]);
        }
        for (int b = 0; b < 3; ++b) coll_(6 + b, i, j, k) = cw * W[9 + b];
        // The flight average of the moments, then its stress.
        double m[kMoments];
        for (int q = 0; q < kMoments; ++q) m[q] = 0.5 * (pre_(q, i, j, k) + post_(q, i, j, k));
        double c[kColl];
        for (int q = 0; q < kColl; ++q) c[q] = coll_(q, i, j, k);
        double out[10];
        stress_of(m, 1, c, 1, 1.0, out, 1);
        for (int q = 0; q < 10; ++q) now_(q, i, j, k) = out[q];
      }
  if (collisional) virial_.clear();
}

void StressSampler::accumulate() {
  const core::Box& hb = now_.layout().box;
  for (int k = 0; k < hb.n[2]; ++k)
    for (int j = 0; j < hb.n[1]; ++j)
      for (int i = 0; i < hb.n[0]; ++i) {
        for (int q = 0; q < kMoments; ++q) {
          sum_(q, i, j, k) += 0.5 * (pre_(q, i, j, k) + post_(q, i, j, k));
          sum_(kMoments + q, i, j, k) += post_(q, i, j, k);
        }
        for (int q = 0; q < kColl; ++q) sum_(2 * kMoments + q, i, j, k) += coll_(q, i, j, k);
      }
  ++samples_;
}

core::Field StressSampler::averages(bool snapshot) const {
  core::Field zero = dec_->make_field(sum_.names(), 0);
  return averages_since(zero, 0, snapshot);
}

core::Field StressSampler::averages_since(const core::Field& then, std::int64_t samples_then, bool snapshot) const {
  core::Field out = dec_->make_field(stress_component_names(), 0);
  if (then.num_components() != sum_.num_components() || samples_then > samples_)
    throw Error("StressSampler::averages_since: not an earlier copy of sums()");
  if (samples_ == samples_then) return out;
  const double inv = 1.0 / static_cast<double>(samples_ - samples_then);
  const core::Box& hb = out.layout().box;
  const int first = snapshot ? kMoments : 0;
  for (int k = 0; k < hb.n[2]; ++k)
    for (int j = 0; j < hb.n[1]; ++j)
      for (int i = 0; i < hb.n[0]; ++i) {
        double m[kMoments], c[kColl], o[10];
        for (int q = 0; q < kMoments; ++q) m[q] = sum_(first + q, i, j, k) - then(first + q, i, j, k);
        for (int q = 0; q < kColl; ++q)
          c[q] = inv * (sum_(2 * kMoments + q, i, j, k) - then(2 * kMoments + q, i, j, k));
        stress_of(m, 1, c, 1, inv, o, 1);
        for (int q = 0; q < 10; ++q) out(q, i, j, k) = o[q];
      }
  return out;
}

}  // namespace fluctus::particles
