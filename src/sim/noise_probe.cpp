#include "fluctus/sim/noise_probe.hpp"

#include <cmath>
#include <sstream>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fluctus::sim {

namespace {

// Zero-fills the ghosts on non-periodic domain faces (the probe's "wall" rule).
void zero_wall_ghosts(core::Field& f, const core::Decomposition& dec) {
  const core::FieldLayout& L = f.layout();
  for (int d = 0; d < 3; ++d) {
    if (L.ghost[d] == 0) continue;
    for (int side = 0; side < 2; ++side) {
      if (!dec.on_domain_boundary(d, side)) continue;
      std::array<int, 3> lo{}, hi{};
      for (int e = 0; e < 3; ++e) {
        lo[e] = -L.ghost[e];
        hi[e] = L.box.n[e] + L.ghost[e];
      }
      lo[d] = side == 0 ? -L.ghost[d] : L.box.n[d];
      hi[d] = side == 0 ? 0 : L.box.n[d] + L.ghost[d];
      for (int c = 0; c < f.num_components(); ++c)
        for (int k = lo[2]; k < hi[2]; ++k)
          for (int j = lo[1]; j < hi[1]; ++j)
            for (int i = lo[0]; i < hi[0]; ++i) f(c, i, j, k) = 0.0;
    }
  }
}

}  // namespace

NoiseProbe::NoiseProbe(const ComponentContext& ctx, const NoiseProbeParams& params)
    : decomposition_(&ctx.decomposition),
      rng_(&ctx.rng),
      timers_(&ctx.timers),
      phase_rng_(ctx.timers.phase("noise_probe.rng")),
      phase_smooth_(ctx.timers.phase("noise_probe.smooth")),
      params_(params),
      field_(ctx.decomposition.make_field({"noise"}, 1)),
      scratch_(ctx.decomposition.make_field({"noise"}, 1)),
      stats_(ctx.decomposition.make_field({"noise_mean", "noise_var"}, 0)),
      sums_(ctx.decomposition.make_field({"sum", "sum_sq"}, 0)) {}

ComponentType NoiseProbe::type() {
  ComponentType t;
  t.name = "noise_probe";
  t.doc = "smoothed white noise from the counter-based RNG: a reproducibility and decomposition check with an exact variance";
  t.declare = [](core::Schema& s) {
    s.section("noise_probe", "smoothed white-noise diagnostic (no physics): checks RNG, decomposition, halo exchange and output");
    s.add({.path = "noise_probe.amplitude", .type = core::ValueType::kDouble, .default_value = 1.0,
           .min = 0.0, .min_exclusive = true, .units = "1",
           .doc = "standard deviation of the white noise drawn in each cell each step"});
    s.add({.path = "noise_probe.passes", .type = core::ValueType::kInt,
           .default_value = std::int64_t{1}, .min = 0.0, .max = 8.0, .units = "1",
           .doc = "smoothing passes of the nearest-neighbour average (each needs a halo exchange)"});
  };
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    NoiseProbeParams p;
    p.amplitude = ctx.config.get_double("noise_probe.amplitude");
    p.passes = static_cast<int>(ctx.config.get_int("noise_probe.passes"));
    return std::make_unique<NoiseProbe>(ctx, p);
  };
  return t;
}

double NoiseProbe::exact_variance(int dimension, int passes, double amplitude) {
  // The smoothing kernel is the passes-fold convolution of the (2D+1)-point
  // average; its squared weights sum to the variance of unit white noise.
  // Directions are independent only through the shared centre weight, so the
  // kernel is built on a full D-dimensional stencil.
  const int r = passes, w = 2 * r + 1;
  const int nx = w, ny = dimension >= 2 ? w : 1, nz = dimension >= 3 ? w : 1;
  std::vector<double> k(static_cast<std::size_t>(nx * ny * nz), 0.0), t(k.size());
  auto at = [&](std::vector<double>& v, int i, int j, int l) -> double& {
    return v[static_cast<std::size_t>((l * ny + j) * nx + i)];
  };
  at(k, r, ny / 2, nz / 2) = 1.0;
  const double norm = 1.0 / (2 * dimension + 1);
  for (int p = 0; p < passes; ++p) {
    for (int l = 0; l < nz; ++l)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          double s = at(k, i, j, l);
          if (i > 0) s += at(k, i - 1, j, l);
          if (i < nx - 1) s += at(k, i + 1, j, l);
          if (dimension >= 2) {
            if (j > 0) s += at(k, i, j - 1, l);
            if (j < ny - 1) s += at(k, i, j + 1, l);
          }
          if (dimension >= 3) {
            if (l > 0) s += at(k, i, j, l - 1);
            if (l < nz - 1) s += at(k, i, j, l + 1);
          }
          at(t, i, j, l) = s * norm;
        }
    k.swap(t);
  }
  double var = 0;
  for (double x : k) var += x * x;
  return var * amplitude * amplitude;
}

void NoiseProbe::advance(std::int64_t step, double /*time*/, double /*dt*/) {
  const core::Box& box = decomposition_->local_box();
  const core::Grid& grid = decomposition_->grid();
  {
    core::Timers::Scope t(*timers_, phase_rng_);
    // One x-row at a time: the ids of a row are contiguous (x fastest).
    double* f = field_.component(0);
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j) {
        const auto id0 = static_cast<std::uint64_t>(grid.cell_id(box.lo[0], box.lo[1] + j, box.lo[2] + k));
        rng_->fill_normal(core::RngPurpose::kNoiseProbe, id0, static_cast<std::size_t>(box.n[0]), 1,
                          static_cast<std::uint32_t>(step), 0, f + field_.index(0, j, k), 0);
      }
    const double a = params_.amplitude;
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j) {
        double* row = f + field_.index(0, j, k);
        for (int i = 0; i < box.n[0]; ++i) row[i] *= a;
      }
  }
  {
    core::Timers::Scope t(*timers_, phase_smooth_);
    const int dim_count = grid.dimension();
    const double norm = 1.0 / (2 * dim_count + 1);
    std::array<std::ptrdiff_t, 3> s{};
    for (int d = 0; d < 3; ++d) s[d] = grid.active(d) ? field_.stride(d) : 0;
    for (int p = 0; p < params_.passes; ++p) {
      decomposition_->exchange_halos(field_);
      zero_wall_ghosts(field_, *decomposition_);
      const double* in = field_.component(0);
      double* out = scratch_.component(0);
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j) {
          const std::ptrdiff_t base = field_.index(0, j, k);
          for (int i = 0; i < box.n[0]; ++i) {
            const std::ptrdiff_t c = base + i;
            double v = in[c];
            // Inactive directions have stride 0 and contribute nothing.
            if (s[0]) v += in[c - s[0]] + in[c + s[0]];
            if (s[1]) v += in[c - s[1]] + in[c + s[1]];
            if (s[2]) v += in[c - s[2]] + in[c + s[2]];
            out[c] = v * norm;
          }
        }
      std::swap(field_, scratch_);
    }
  }
  // Running statistics per cell.
  ++samples_;
  const double inv_n = 1.0 / double(samples_);
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const double v = field_(0, i, j, k);
        const double s1 = (sums_(0, i, j, k) += v);
        const double s2 = (sums_(1, i, j, k) += v * v);
        const double mean = s1 * inv_n;
        stats_(0, i, j, k) = mean;
        stats_(1, i, j, k) = samples_ > 1 ? (s2 - s1 * mean) / double(samples_ - 1) : 0.0;
      }
}

void NoiseProbe::observables(std::vector<std::pair<std::string, double>>& out) const {
  const core::Box& box = decomposition_->local_box();
  double s1 = 0, s2 = 0;
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const double v = field_(0, i, j, k);
        s1 += v;
        s2 += v * v;
      }
  const core::Comm comm = decomposition_->comm();
  const double n = double(decomposition_->grid().num_cells());
  const double mean = comm.sum(s1) / n;
  out.emplace_back("noise_probe.mean", mean);
  out.emplace_back("noise_probe.variance", comm.sum(s2) / n - mean * mean);
}

std::vector<OutputField> NoiseProbe::output_fields() const {
  return {{"noise", &field_, 0, core::dimension::kNone},
          {"noise_mean", &stats_, 0, core::dimension::kNone},
          {"noise_var", &stats_, 1, core::dimension::kNone}};
}

void NoiseProbe::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  file.write_attribute(group, "samples", samples_);
  file.write_field(group + "/noise", field_, 0, *decomposition_);
  file.write_field(group + "/sum", sums_, 0, *decomposition_);
  file.write_field(group + "/sum_sq", sums_, 1, *decomposition_);
}

void NoiseProbe::restore(const io::H5File& file, const std::string& group) {
  samples_ = file.read_attribute_int(group, "samples");
  file.read_field(group + "/noise", field_, 0, *decomposition_);
  file.read_field(group + "/sum", sums_, 0, *decomposition_);
  file.read_field(group + "/sum_sq", sums_, 1, *decomposition_);
  const core::Box& box = decomposition_->local_box();
  const double inv_n = samples_ > 0 ? 1.0 / double(samples_) : 0.0;
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i) {
        const double s1 = sums_(0, i, j, k), s2 = sums_(1, i, j, k), mean = s1 * inv_n;
        stats_(0, i, j, k) = mean;
        stats_(1, i, j, k) = samples_ > 1 ? (s2 - s1 * mean) / double(samples_ - 1) : 0.0;
      }
}

std::optional<Fault> NoiseProbe::check(std::int64_t step) const {
  const core::Box& box = decomposition_->local_box();
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j)
      for (int i = 0; i < box.n[0]; ++i)
        if (!std::isfinite(field_(0, i, j, k))) {
          std::ostringstream w;
          w << "step " << step << ", cell (" << box.lo[0] + i << ", " << box.lo[1] + j << ", " << box.lo[2] + k << ")";
          return Fault{w.str(), "noise value is not finite"};
        }
  return std::nullopt;
}

}  // namespace fluctus::sim
