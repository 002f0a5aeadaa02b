/// \file sampling.cpp
/// \brief Cell sums of mass, momentum and energy.
#include "fluctus/particles/sampling.hpp"

#include <vector>

#include "fluctus/core/error.hpp"
#include "id_order.hpp"

namespace fluctus::particles {

using detail::IdOrder;

const std::vector<std::string>& hydro_component_names() {
  static const std::vector<std::string> kNames{"rho", "jx", "jy", "jz", "E"};
  return kNames;
}

core::Field make_hydro_field(const core::Grid& cells) {
  core::FieldLayout layout;
  layout.box = cells.box();
  layout.owned_extent = cells.cells();
  return core::Field(layout, hydro_component_names());
}

void sample_hydro(const ParticleStore& store, const core::Grid& cells, double mass, double n_eff,
                  core::Field& out) {
  if (!store.sorted()) throw Error("sample_hydro: the store is not sorted by cell");
  if (store.num_cells() != static_cast<std::size_t>(cells.num_cells()) ||
      out.num_components() != 5 || !(out.layout().box == cells.box()))
    throw Error("sample_hydro: the store, grid and field do not describe the same cells");
  const double w = n_eff * mass / cells.cell_volume();
  const double* vx = store.v(0);
  const double* vy = store.v(1);
  const double* vz = store.v(2);
  double* rho = out.origin(0);
  double* jx = out.origin(1);
  double* jy = out.origin(2);
  double* jz = out.origin(3);
  double* en = out.origin(4);
  IdOrder order;
  std::size_t c = 0;
  for (int k = 0; k < cells.cells(2); ++k)
    for (int j = 0; j < cells.cells(1); ++j)
      for (int i = 0; i < cells.cells(0); ++i, ++c) {
        double sx = 0, sy = 0, sz = 0, s2 = 0;
        const std::uint32_t* in = order.of(store, c);
        for (std::uint32_t q = 0; q < store.cell_count(c); ++q) {
          const std::uint32_t p = in[q];
          sx += vx[p];
          sy += vy[p];
          sz += vz[p];
          s2 += vx[p] * vx[p] + vy[p] * vy[p] + vz[p] * vz[p];
        }
        const std::ptrdiff_t o = out.index(i, j, k);
        rho[o] = w * store.cell_count(c);
        jx[o] = w * sx;
        jy[o] = w * sy;
        jz[o] = w * sz;
        en[o] = 0.5 * w * s2;
      }
}

const std::vector<std::string>& hydro_species_component_names() {
  static const std::vector<std::string> kNames{"rho", "jx", "jy", "jz", "E", "rho1"};
  return kNames;
}

void sample_onto_hydro(const ParticleStore& store, const core::Grid& cells, const std::array<int, 3>& f,
                       double mass, double n_eff, core::Field& out, const std::array<int, 3>& offset) {
  if (!store.sorted()) throw Error("sample_onto_hydro: the store is not sorted by cell");
  const core::Box& hb = out.layout().box;
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    if (cells.cells(d) % f[u] != 0 || offset[u] < 0 || offset[u] + cells.cells(d) / f[u] > hb.n[u])
      throw Error("sample_onto_hydro: the particle cells do not refine the field's cells");
  }
  if (store.num_cells() != static_cast<std::size_t>(cells.num_cells()) || out.num_components() != 6)
    throw Error("sample_onto_hydro: the store, grid and field do not describe the same cells");
  const double w = n_eff * mass / (cells.cell_volume() * f[0] * f[1] * f[2]);
  const double* vx = store.v(0);
  const double* vy = store.v(1);
  const double* vz = store.v(2);
  const std::uint8_t* sp = store.species();
  for (int c = 0; c < 6; ++c)
    for (int k = 0; k < hb.n[2]; ++k)
      for (int j = 0; j < hb.n[1]; ++j)
        for (int i = 0; i < hb.n[0]; ++i) out(c, i, j, k) = 0.0;
  IdOrder order;
  std::size_t c = 0;
  for (int k = 0; k < cells.cells(2); ++k)
    for (int j = 0; j < cells.cells(1); ++j)
      for (int i = 0; i < cells.cells(0); ++i, ++c) {
        double sx = 0, sy = 0, sz = 0, s2 = 0;
        std::uint32_t n1 = 0;
        const std::uint32_t* in = order.of(store, c);
        for (std::uint32_t q = 0; q < store.cell_count(c); ++q) {
          const std::uint32_t p = in[q];
          sx += vx[p];
          sy += vy[p];
          sz += vz[p];
          s2 += vx[p] * vx[p] + vy[p] * vy[p] + vz[p] * vz[p];
          n1 += sp[p] == 1 ? 1u : 0u;
        }
        const int I = offset[0] + i / f[0], J = offset[1] + j / f[1], K = offset[2] + k / f[2];
        out(0, I, J, K) += w * store.cell_count(c);
        out(1, I, J, K) += w * sx;
        out(2, I, J, K) += w * sy;
        out(3, I, J, K) += w * sz;
        out(4, I, J, K) += 0.5 * w * s2;
        out(5, I, J, K) += w * n1;
      }
}

HydroSampler::HydroSampler(const core::Grid& cells, double mass, double n_eff)
    : cells_(cells),
      mass_(mass),
      n_eff_(n_eff),
      sum_(make_hydro_field(cells)),
      scratch_(make_hydro_field(cells)) {}

void HydroSampler::accumulate(const ParticleStore& store) {
  sample_hydro(store, cells_, mass_, n_eff_, scratch_);
  for (int c = 0; c < 5; ++c) {
    double* s = sum_.component(c);
    const double* x = scratch_.component(c);
    for (std::size_t i = 0; i < sum_.component_stride(); ++i) s[i] += x[i];
  }
  ++samples_;
}

core::Field HydroSampler::average() const {
  core::Field out = sum_;
  if (samples_ == 0) return out;
  const double inv = 1.0 / static_cast<double>(samples_);
  for (int c = 0; c < 5; ++c) {
    double* s = out.component(c);
    for (std::size_t i = 0; i < out.component_stride(); ++i) s[i] *= inv;
  }
  return out;
}

double HydroSampler::mean_count(std::int64_t cell) const {
  if (samples_ == 0) return 0.0;
  const int nx = cells_.cells(0), ny = cells_.cells(1);
  const int i = static_cast<int>(cell % nx), j = static_cast<int>((cell / nx) % ny),
            k = static_cast<int>(cell / (static_cast<std::int64_t>(nx) * ny));
  return sum_(0, i, j, k) / static_cast<double>(samples_) * cells_.cell_volume() / (n_eff_ * mass_);
}

void HydroSampler::reset() {
  sum_.fill(0.0);
  samples_ = 0;
}

}  // namespace fluctus::particles
