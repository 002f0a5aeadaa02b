/// \file face_source.cpp
/// \brief One-sided Maxwellian and Chapman–Enskog fluxes and the face source.
#include "fluctus/particles/face_source.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/core/poisson.hpp"

namespace fluctus::particles {

namespace {

constexpr std::array<std::array<int, 2>, 3> kTransverse{{{1, 2}, {0, 2}, {0, 1}}};

// W_k = ∫_{−s}^∞ (s + C) C^k e^{−C²} dC for k = 0..3, from
// I_k = ∫_{−s}^∞ C^k e^{−C²} dC: I_0 = (√π/2)(1 + erf s), I_1 = e^{−s²}/2,
// I_k = ((k − 1)/2) I_{k−2} + (−s)^{k−1} e^{−s²}/2 (by parts).
std::array<double, 4> half_range_moments(double s) {
  const double e = std::exp(-s * s);
  std::array<double, 5> I{};
  I[0] = 0.5 * std::sqrt(std::numbers::pi) * (1.0 + std::erf(s));
  I[1] = 0.5 * e;
  for (int k = 2; k <= 4; ++k)
    I[static_cast<std::size_t>(k)] =
        0.5 * (k - 1) * I[static_cast<std::size_t>(k - 2)] + 0.5 * std::pow(-s, k - 1) * e;
  std::array<double, 4> W{};
  for (std::size_t k = 0; k < 4; ++k) W[k] = s * I[k] + I[k + 1];
  return W;
}

void check_face(int axis, int side) {
  if (axis < 0 || axis > 2 || side < 0 || side > 1)
    throw Error(ErrorKind::kConfig, "particles.source",
                "axis must be 0..2 and side 0 or 1, got " + std::to_string(axis) + ", " +
                    std::to_string(side));
}

}  // namespace

HalfRangeFlux maxwellian_influx(double n, double k_B_T, double mass, const std::array<double, 3>& u,
                                int axis, int side) {
  check_face(axis, side);
  if (!(n >= 0.0) || !(k_B_T > 0.0) || !(mass > 0.0))
    throw Error(ErrorKind::kConfig, "particles.source", "n >= 0, k_B_T > 0 and mass > 0 required");
  const auto ax = static_cast<std::size_t>(axis);
  const double in = side == 0 ? 1.0 : -1.0;  // the inward direction along axis
  const double beta = std::sqrt(2.0 * k_B_T / mass);
  const double s = in * u[ax] / beta;
  const std::array<double, 4> W = half_range_moments(s);
  const double rsqpi = 1.0 / std::sqrt(std::numbers::pi);
  double ut2 = 0.0;
  for (std::size_t d = 0; d < 3; ++d)
    if (d != ax) ut2 += u[d] * u[d];
  HalfRangeFlux f;
  f.number = n * beta * W[0] * rsqpi;
  for (std::size_t d = 0; d < 3; ++d) f.momentum[d] = mass * u[d] * f.number;
  f.momentum[ax] = in * mass * n * beta * beta * (s * W[0] + W[1]) * rsqpi;
  f.energy = 0.5 * mass * n * beta * rsqpi *
             (beta * beta * (s * s * W[0] + 2.0 * s * W[1] + W[2]) + (ut2 + beta * beta) * W[0]);
  return f;
}

double chapman_enskog_influx_number(double n, double mass, const ChapmanEnskogState& state,
                                    int axis, int side) {
  const HalfRangeFlux m = maxwellian_influx(n, state.k_B_T, mass, state.velocity, axis, side);
  const auto ax = static_cast<std::size_t>(axis);
  const double in = side == 0 ? 1.0 : -1.0;
  const double beta = std::sqrt(2.0 * state.k_B_T / mass);
  const std::array<double, 4> W = half_range_moments(in * state.velocity[ax] / beta);
  const double M1 = W[1] / W[0], M2 = W[2] / W[0], M3 = W[3] / W[0];
  const double tr = state.tau[0][0] + state.tau[1][1] + state.tau[2][2];
  const double tnn = state.tau[ax][ax];
  // Tangential odd moments vanish; ⟨C_t1² + C_t2²⟩ = 1 (derivation in docs/theory.md).
  const double mean_gamma =
      1.0 + in * state.q[ax] * (0.4 * M3 - 0.6 * M1) - tnn * M2 - 0.5 * (tr - tnn);
  return m.number * mean_gamma;
}

FaceSourceParams FaceSourceParams::whole_face(const core::Grid& cells, int axis, int side) {
  check_face(axis, side);
  FaceSourceParams p;
  p.faces = core::FaceSet::plane(cells, axis, side == 0 ? 0 : cells.cells(axis));
  return p;
}

namespace {

// The one rectangle of faces a source enters through, on a domain face of `cells`.
const core::FaceRect& source_rect(const core::Grid& cells, const core::FaceSet& faces) {
  if (faces.rects().size() != 1)
    throw Error(ErrorKind::kConfig, "particles.source",
                "a source enters through one rectangle of faces, got " + std::to_string(faces.rects().size()));
  const core::FaceRect& r = faces.rects()[0];
  const auto a = static_cast<std::size_t>(r.axis);
  if (r.plane() != 0 && r.plane() != cells.cells(r.axis))
    throw Error(ErrorKind::kConfig, "particles.source",
                "the source's faces lie on plane " + std::to_string(r.plane()) + " of " + "xyz"[a] +
                    ", not on a domain face (plane 0 or " + std::to_string(cells.cells(r.axis)) + ")");
  for (std::size_t d = 0; d < 3; ++d)
    if (d != a && (r.cells.lo[d] < 0 || r.cells.lo[d] + r.cells.n[d] > cells.cells(static_cast<int>(d))))
      throw Error(ErrorKind::kConfig, "particles.source", "the face rectangle leaves the box");
  return r;
}

}  // namespace

FaceSource::FaceSource(const core::Grid& cells, const FaceSourceParams& params, const DsmcParams& gas)
    : cells_(cells),
      params_(params),
      axis_(source_rect(cells, params.faces).axis),
      side_(params.faces.rects()[0].plane() == 0 ? 0 : 1),
      gas_(gas),
      ce_(params.gas, gas.mass),
      maxwellian_only_(ce_.bound() == 1.0),
      maxwellian_(maxwellian_influx(params.number_density, params.gas.k_B_T, gas.mass,
                                    params.gas.velocity, axis_, side_)) {
  if (!(gas.n_eff > 0.0))
    throw Error(ErrorKind::kConfig, "particles.source", "n_eff must be positive");
  if (params.key >= (std::uint64_t{1} << 40))
    throw Error(ErrorKind::kConfig, "particles.source", "the source key must be < 2^40");
  const auto [a, b] = kTransverse[static_cast<std::size_t>(axis_)];
  const core::Box& r = params.faces.rects()[0].cells;
  const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
  lo_ = {core::FaceSet::plane_position(cells, a, r.lo[ua]), core::FaceSet::plane_position(cells, b, r.lo[ub])};
  hi_ = {core::FaceSet::plane_position(cells, a, r.lo[ua] + r.n[ua]),
         core::FaceSet::plane_position(cells, b, r.lo[ub] + r.n[ub])};
  const double area = (hi_[0] - lo_[0]) * (hi_[1] - lo_[1]);
  const double number = maxwellian_only_
                            ? maxwellian_.number
                            : chapman_enskog_influx_number(params.number_density, gas.mass,
                                                           params.gas, axis_, side_);
  rate_ = number * area / gas.n_eff;
}

std::size_t FaceSource::inject(ParticleStore& store, double dt, std::uint32_t step,
                               std::uint64_t& next_id, const core::Rng& rng,
                               const DomainBoundaries& bc, FaceTally* tally) const {
  constexpr core::RngPurpose kP = core::RngPurpose::kReservoir;
  const std::uint64_t key = params_.key;
  if (bc.face[static_cast<std::size_t>(axis_)][static_cast<std::size_t>(side_)].kind ==
      BoundaryKind::kPeriodic)
    throw Error(ErrorKind::kConfig, "particles.source",
                std::string("a source on the ") + (side_ == 0 ? "low" : "high") + " face of " +
                    "xyz"[axis_] + ", which is periodic: particles would enter the box twice "
                    "(make the face open or a wall)");
  const std::uint64_t count = core::poisson(rng, kP, key, step, 0, rate_ * dt);
  if (count >= (std::uint64_t{1} << 24))
    throw Error(ErrorKind::kRuntime, "particles.source", "more than 2^24 particles in one step through one source");

  const auto ax = static_cast<std::size_t>(axis_);
  const auto [a, b] = kTransverse[ax];
  const double in = side_ == 0 ? 1.0 : -1.0;
  const double beta = ce_.scale();
  const double s = in * params_.gas.velocity[ax] / beta;
  const double face = side_ == 0 ? cells_.origin(axis_)
                                        : cells_.origin(axis_) + cells_.length(axis_);
  constexpr double kHalfSd = 0.70710678118654752440;
  const double sqrt_pi = std::sqrt(std::numbers::pi);
  const double p_gauss = s > 0.0 ? s * sqrt_pi / (s * sqrt_pi + 1.0) : 0.0;

  const std::size_t first = store.size();
  store.reserve(first + count);
  times_.resize(count);  // keeps its capacity: no allocation per step once large enough
  double* times = times_.data();
  const int plane = side_ == 0 ? 0 : (tally != nullptr ? tally->grid().cells(axis_) : 0);
  for (std::uint64_t k = 0; k < count; ++k) {
    const std::uint64_t sid = (key << 24) | k;
    std::uint32_t iu = 0, ig = 0;
    const auto uni = [&] { return rng.uniform(kP, sid, step, 1, iu++); };
    const auto gau = [&] { return rng.normal(kP, sid, step, 2, ig++); };
    std::array<double, 3> C{};
    for (int attempt = 0;; ++attempt) {
      if (attempt == 10000)
        throw Error(ErrorKind::kNumerical, "particles.source", "10000 rejected draws of an inflow velocity");
      // x = v_in/β > 0 with density ∝ x e^{−(x−s)²} (flux-weighted), or the
      // broken variant: ∝ e^{−(x−s)²}.
      double x;
      if (!params_.flux_weighted) {
        do x = s + kHalfSd * gau();
        while (!(x > 0.0));
      } else if (s <= 0.0) {
        // Rayleigh proposal ∝ x e^{−x²}; the ratio e^{2xs − s²} ∝ e^{2xs} ≤ 1.
        for (;;) {
          x = std::sqrt(-std::log(uni()));
          if (uni() <= std::exp(2.0 * x * s)) break;
        }
      } else {
        // Envelope (s + |y|) e^{−y²} in y = x − s: weights s√π (Gaussian) and 1
        // (|y| e^{−y²}); accept with (s + y)/(s + |y|).
        for (;;) {
          double y;
          if (uni() < p_gauss) {
            y = kHalfSd * gau();
          } else {
            y = std::sqrt(-std::log(uni()));
            if (uni() < 0.5) y = -y;
          }
          x = s + y;
          if (!(x > 0.0)) continue;
          if (uni() * (s + std::fabs(y)) <= x) break;
        }
      }
      C[ax] = in * (x - s);
      C[static_cast<std::size_t>(a)] = kHalfSd * gau();
      C[static_cast<std::size_t>(b)] = kHalfSd * gau();
      if (maxwellian_only_ || ce_.gamma(C) >= ce_.bound() * uni()) break;
    }
    std::array<double, 3> v{}, pos{};
    for (std::size_t d = 0; d < 3; ++d) v[d] = params_.gas.velocity[d] + beta * C[d];
    pos[ax] = face;
    const double ua = uni(), ub = uni();
    pos[static_cast<std::size_t>(a)] =
        std::min(lo_[0] + (hi_[0] - lo_[0]) * ua, std::nextafter(hi_[0], lo_[0]));
    pos[static_cast<std::size_t>(b)] =
        std::min(lo_[1] + (hi_[1] - lo_[1]) * ub, std::nextafter(hi_[1], lo_[1]));
    times[k] = dt * uni();
    if (tally != nullptr) tally->record_crossing(axis_, plane, pos.data(), v.data(), in);
    store.add(pos, v, next_id++);
  }
  if (count > 0)
    stream_partial(store, first, times, cells_, bc, gas_.mass, rng, step, tally);
  return count;
}

}  // namespace fluctus::particles
