// Unit tests of the static and dynamic structure factors on one rank:
// white noise is flat at σ² at every k, a single Fourier mode is exact, flat
// (2D) and 1D grids in every orientation, the staggered phase correction
// (cell × face-average cross-correlation = cos(kΔx/2) σ², real), batch-means
// errors against the scatter of correlated snapshots, checkpoint round
// trips, HDF5 output, and the dynamic S(k, t) of Ornstein–Uhlenbeck fields.
#include <gtest/gtest.h>

#include "support/temp_dir.hpp"
#include <unistd.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "fluctus/analysis/dynamic_structure_factor.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fs = std::filesystem;
using fluctus::Error;
using fluctus::ErrorKind;
using namespace fluctus::analysis;
using fluctus::core::Centering;
using fluctus::core::Comm;
using fluctus::core::Decomposition;
using fluctus::core::Field;
using fluctus::core::Grid;
using fluctus::core::Rng;
using fluctus::core::RngPurpose;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::array<bool, 3> kPeriodic{true, true, true};

using fluctus::test::TempDir;


// Grid with cell size h in every direction (inactive ones too: ΔV = h³).
Grid make_grid(std::array<int, 3> cells, double h) {
  return Grid(cells, {cells[0] * h, cells[1] * h, cells[2] * h});
}

// Fills component c with N(0, var) white noise keyed by global cell id, stream `step`.
void fill_noise(Field& f, int c, const Grid& g, const Rng& rng, std::uint32_t step, std::uint32_t stage,
                double var) {
  const auto& b = f.layout().box;
  const double s = std::sqrt(var);
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j) {
      double* row = &f(c, 0, j, k);
      rng.fill_normal(RngPurpose::kTest, static_cast<std::uint64_t>(g.cell_id(b.lo[0], b.lo[1] + j, b.lo[2] + k)),
                      static_cast<std::size_t>(b.n[0]), 1, step, stage, row, 1);
      for (int i = 0; i < b.n[0]; ++i) row[i] *= s;
    }
}

// True if mode m equals −m on the grid (Û(k) is real there).
bool self_conjugate(const std::array<int, 3>& m, const Grid& g) {
  for (int d = 0; d < 3; ++d)
    if (m[d] != 0 && 2 * m[d] != g.cells(d)) return false;
  return true;
}

// Every mode number array (m_x, m_y, m_z) ≠ 0 of the full spectrum.
std::vector<std::array<int, 3>> all_modes(const Grid& g) {
  std::vector<std::array<int, 3>> out;
  auto range = [&](int d) {
    std::vector<int> r;
    for (int i = 0; i < g.cells(d); ++i) r.push_back(i <= g.cells(d) / 2 ? i : i - g.cells(d));
    return r;
  };
  for (int mz : range(2))
    for (int my : range(1))
      for (int mx : range(0))
        if (mx || my || mz) out.push_back({mx, my, mz});
  return out;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

// White noise of per-cell variance σ²/ΔV: S = σ² at every k within 4σ_stat,
// with σ_stat = σ²/√N for complex modes and √2 σ²/√N for the real
// (self-conjugate) ones; cross S of independent fields is 0 within 4σ_stat.
// N = 2000 snapshots, 20 batches of 100. Checks every mode of the full
// spectrum through the accessor (conjugate half included), and the shells.
TEST(StructureFactor, WhiteNoiseIsFlatAtEveryK) {
  const Grid g = make_grid({8, 8, 4}, 0.5);
  Decomposition dec(g, Comm::world(), kPeriodic);
  const double sigma2 = 2.5;
  const int N = 2000;
  StructureFactor sf(dec, {.pairs = {{"a", "a"}, {"a", "b"}, {"b", "b"}}, .batch_size = 100});
  EXPECT_EQ(sf.variables(), (std::vector<std::string>{"a", "b"}));
  Field f = dec.make_field({"a", "b"}, 1);
  const Rng rng(2024);
  for (int s = 0; s < N; ++s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, sigma2 / g.cell_volume());
    fill_noise(f, 1, g, rng, static_cast<std::uint32_t>(s), 1, sigma2 / g.cell_volume());
    sf.add_snapshot({{"a", f, 0}, {"b", f, 1}});
  }
  EXPECT_EQ(sf.snapshots(), N);
  EXPECT_EQ(sf.batches(), 20);
  const StructureFactorEstimate e = sf.estimate();
  const int aa = e.pair_index("a", "a"), ab = e.pair_index("a", "b");
  EXPECT_EQ(e.num_modes(), static_cast<std::size_t>(4 * 8 * 5 - 1));  // half spectrum along x
  int checked = 0;
  for (const auto& m : all_modes(g)) {
    const double sd = sigma2 / std::sqrt(double(N)) * (self_conjugate(m, g) ? std::sqrt(2.0) : 1.0);
    EXPECT_NEAR(e.mean(aa, m), sigma2, 4 * sd) << m[0] << " " << m[1] << " " << m[2];
    EXPECT_NEAR(e.mean_imag(aa, m), 0.0, 1e-12 * sigma2);
    const double sd_ab = sigma2 / std::sqrt(double(N)) * (self_conjugate(m, g) ? 1.0 : std::sqrt(0.5));
    EXPECT_NEAR(e.mean(ab, m), 0.0, 4 * sd_ab);
    EXPECT_NEAR(e.mean_imag(ab, m), 0.0, 4 * sd_ab);
    ++checked;
  }
  EXPECT_EQ(checked, 8 * 8 * 4 - 1);
  // The collective accessors of the accumulator agree with the estimate.
  EXPECT_DOUBLE_EQ(sf.mean(aa, {1, 2, -1}), e.mean(aa, {1, 2, -1}));
  EXPECT_DOUBLE_EQ(sf.mean_imag(ab, {-3, 2, 1}), e.mean_imag(ab, {-3, 2, 1}));
  EXPECT_DOUBLE_EQ(sf.standard_error(aa, {1, 2, -1}), e.standard_error(aa, {1, 2, -1}));
  // Shells cover the full spectrum once; each shell average is σ² within 4 of its errors.
  std::int64_t total = 0;
  for (std::size_t s = 0; s < e.shells().size(); ++s) {
    total += e.shells()[s].count;
    EXPECT_NEAR(e.shell_mean(aa, s), sigma2, 4 * e.shell_standard_error(aa, s)) << "shell " << s;
    EXPECT_GT(e.shell_standard_error(aa, s), 0.0);
    EXPECT_GE(e.shells()[s].k_mean, e.shells()[s].k_lo);
    EXPECT_LT(e.shells()[s].k_mean, e.shells()[s].k_hi);
  }
  EXPECT_EQ(total, g.num_cells() - 1);
}

// The same test with the noise scaled by 1.1 fails it: the check can fail.
TEST(StructureFactor, WhiteNoiseWrongVarianceIsDetected) {
  const Grid g = make_grid({8, 8, 4}, 0.5);
  Decomposition dec(g, Comm::world(), kPeriodic);
  const double sigma2 = 2.5;
  const int N = 2000;
  StructureFactor sf(dec, {.pairs = {{"a", "a"}}, .batch_size = 100});
  Field f = dec.make_field({"a"}, 0);
  const Rng rng(2024);
  for (int s = 0; s < N; ++s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, 1.1 * sigma2 / g.cell_volume());
    sf.add_snapshot({{"a", f, 0}});
  }
  const StructureFactorEstimate e = sf.estimate();
  int outside = 0;
  for (std::size_t i = 0; i < e.num_modes(); ++i)
    if (std::abs(e.mean(0, i).real() - sigma2) > 4 * sigma2 / std::sqrt(double(N))) ++outside;
  EXPECT_GT(outside, static_cast<int>(e.num_modes()) / 2);
}

namespace {

// U_j = (√V/(ΔV N)) 2 Re(â e^{ik·x_j}) so that δÛ(k) = â exactly (k ≠ −k);
// x_j = the position of value j measured from the centre of cell 0, shifted
// by −Δx_d/2 along staggered d.
void fill_mode(Field& f, int c, const Grid& g, const std::array<int, 3>& m, std::complex<double> amp,
               const Centering& cen) {
  const auto& b = f.layout().box;
  const double scale = std::sqrt(g.volume()) / (g.cell_volume() * double(g.num_cells()));
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j)
      for (int i = 0; i < b.n[0]; ++i) {
        const std::array<int, 3> I{b.lo[0] + i, b.lo[1] + j, b.lo[2] + k};
        double phase = 0.0;
        for (int d = 0; d < 3; ++d)
          phase += 2 * kPi * m[d] * (I[d] - 0.5 * cen.stagger[d]) / g.cells(d);
        f(c, i, j, k) = scale * 2.0 * (amp * std::polar(1.0, phase)).real() + 3.0;  // + a mean
      }
}

}  // namespace

class SingleMode : public testing::TestWithParam<std::array<int, 3>> {};

// A single Fourier mode: S_aa = |â|² at ±k to 1e-12 and below 1e-20 |â|²
// elsewhere; with a second field b of amplitude b̂ on x-faces (or on the
// faces of the fastest active direction), S_ab = â b̂* exactly, which checks
// the sign of the staggered phase correction; k is picked with both signs of
// m along x so that the conjugate half is exercised.
TEST_P(SingleMode, IsExact) {
  const std::array<int, 3> cells = GetParam();
  const Grid g = make_grid(cells, 0.7);
  Decomposition dec(g, Comm::world(), kPeriodic);
  std::array<int, 3> m{0, 0, 0};
  int fast = 0;
  for (int d = 2; d >= 0; --d)
    if (g.active(d)) {
      m[d] = (d % 2 == 0 ? 1 : -1) * std::max(1, g.cells(d) / 3);
      fast = d;
    }
  const std::complex<double> a(0.3, -1.1), bh(-0.7, 0.4);
  Field fa = dec.make_field({"a"}, 1);
  Field fb = dec.make_field({"b"}, 1, Centering::face(fast));
  fill_mode(fa, 0, g, m, a, Centering::cell());
  fill_mode(fb, 0, g, m, bh, Centering::face(fast));
  StructureFactor sf(dec, {.pairs = {{"a", "a"}, {"a", "b"}, {"b", "a"}}});
  for (int s = 0; s < 3; ++s) sf.add_snapshot({{"b", fb, 0}, {"a", fa, 0}});
  const StructureFactorEstimate e = sf.estimate();
  const std::complex<double> sab = a * std::conj(bh);
  const std::array<int, 3> minus{-m[0], -m[1], -m[2]};
  EXPECT_NEAR(e.mean(0, m), std::norm(a), 1e-12 * std::norm(a));
  EXPECT_NEAR(e.mean(0, minus), std::norm(a), 1e-12 * std::norm(a));
  EXPECT_NEAR(e.mean(1, m), sab.real(), 1e-12 * std::abs(sab));
  EXPECT_NEAR(e.mean_imag(1, m), sab.imag(), 1e-12 * std::abs(sab));
  EXPECT_NEAR(e.mean_imag(1, minus), -sab.imag(), 1e-12 * std::abs(sab));
  EXPECT_NEAR(e.mean_imag(2, m), -sab.imag(), 1e-12 * std::abs(sab));  // S_ba = S_ab*
  EXPECT_EQ(e.batches(), 3);                    // batches of 1 snapshot (no expected count)
  EXPECT_EQ(e.standard_error(0, m), 0.0);       // identical batches
  int others = 0;
  for (std::size_t i = 0; i < e.num_modes(); ++i) {
    const auto& mi = e.mode(i);
    if (mi == m || mi == minus) continue;
    for (int p = 0; p < 3; ++p) EXPECT_LT(std::abs(e.mean(p, i)), 1e-20 * std::norm(a)) << i;
    ++others;
  }
  EXPECT_GT(others, 0);
}

INSTANTIATE_TEST_SUITE_P(Grids, SingleMode,
                         testing::Values(std::array<int, 3>{8, 5, 4}, std::array<int, 3>{16, 12, 1},
                                         std::array<int, 3>{6, 1, 8}, std::array<int, 3>{1, 8, 6},
                                         std::array<int, 3>{32, 1, 1}, std::array<int, 3>{1, 1, 16},
                                         std::array<int, 3>{1, 9, 1}, std::array<int, 3>{7, 9, 5}));

// Flat (nz = 1) and 1D white noise: S = σ² at every k within 4σ_stat
// (N = 1000 snapshots); inactive directions have k = 0 only.
TEST(StructureFactor, FlatAnd1DWhiteNoise) {
  for (const auto& cells : {std::array<int, 3>{16, 8, 1}, std::array<int, 3>{1, 12, 6}, std::array<int, 3>{64, 1, 1}}) {
    const Grid g = make_grid(cells, 0.25);
    Decomposition dec(g, Comm::world(), kPeriodic);
    const double sigma2 = 0.8;
    const int N = 1000;
    StructureFactor sf(dec, {.pairs = {{"u", "u"}}, .expected_snapshots = N});
    EXPECT_EQ(sf.batch_size(), 50);
    Field f = dec.make_field({"u"}, 2);
    const Rng rng(7);
    for (int s = 0; s < N; ++s) {
      fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, sigma2 / g.cell_volume());
      sf.add_snapshot({{"u", f, 0}});
    }
    EXPECT_EQ(sf.batches(), 20);
    const StructureFactorEstimate e = sf.estimate();
    std::size_t full = 0;
    for (const auto& m : all_modes(g)) {
      const double sd = sigma2 / std::sqrt(double(N)) * (self_conjugate(m, g) ? std::sqrt(2.0) : 1.0);
      EXPECT_NEAR(e.mean(0, m), sigma2, 4 * sd);
      ++full;
    }
    EXPECT_EQ(full, static_cast<std::size_t>(g.num_cells() - 1));
    std::int64_t in_shells = 0;
    for (std::size_t s = 0; s < e.shells().size(); ++s) {
      in_shells += e.shells()[s].count;
      EXPECT_NEAR(e.shell_mean(0, s), sigma2, 4 * e.shell_standard_error(0, s));
    }
    EXPECT_EQ(in_shells, g.num_cells() - 1);
    for (int d = 0; d < 3; ++d)
      if (!g.active(d)) {
        std::array<int, 3> bad{0, 0, 0};
        bad[d] = 1;
        EXPECT_THROW((void)e.mean(0, bad), Error);
      }
    EXPECT_THROW((void)e.mean(0, {0, 0, 0}), Error);
  }
}

// A face variable f_i = (c_{i−1} + c_i)/2, on x-faces (and y-faces) of white
// noise c: δf̂(k) = cos(k_dΔx_d/2) δĉ(k) exactly once the transform uses the
// face positions, so S_cf = cos(k_dΔx_d/2) S_cc, real, to round-off in every
// snapshot, and S_cf = cos(k_dΔx_d/2) σ² within 4σ_stat (N = 1000). With the
// wrong sign of the phase S_cf would carry e^{∓ik_dΔx_d}.
TEST(StructureFactor, StaggeredPhaseCorrection) {
  const Grid g = make_grid({16, 8, 1}, 0.5);
  Decomposition dec(g, Comm::world(), kPeriodic);
  const double sigma2 = 1.3;
  const int N = 1000;
  Field c = dec.make_field({"c"}, 1);
  Field fx = dec.make_field({"fx"}, 1, Centering::face(0));
  Field fy = dec.make_field({"fy"}, 1, Centering::face(1));
  StructureFactor sf(dec, {.pairs = {{"c", "c"}, {"c", "fx"}, {"fx", "fx"}, {"fy", "c"}}, .batch_size = 50});
  const Rng rng(99);
  for (int s = 0; s < N; ++s) {
    fill_noise(c, 0, g, rng, static_cast<std::uint32_t>(s), 0, sigma2 / g.cell_volume());
    dec.exchange_halos(c);
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 16; ++i) {
        fx(0, i, j, 0) = 0.5 * (c(0, i - 1, j, 0) + c(0, i, j, 0));
        fy(0, i, j, 0) = 0.5 * (c(0, i, j - 1, 0) + c(0, i, j, 0));
      }
    sf.add_snapshot({{"c", c, 0}, {"fx", fx, 0}, {"fy", fy, 0}});
  }
  const StructureFactorEstimate e = sf.estimate();
  for (std::size_t i = 0; i < e.num_modes(); ++i) {
    const auto& m = e.mode(i);
    const double cx = std::cos(kPi * m[0] / 16.0), cy = std::cos(kPi * m[1] / 8.0);
    const double scc = e.mean(0, i).real();
    EXPECT_NEAR(e.mean(1, i).real(), cx * scc, 1e-12 * scc) << m[0] << " " << m[1];
    EXPECT_NEAR(e.mean(1, i).imag(), 0.0, 1e-12 * scc);
    EXPECT_NEAR(e.mean(2, i).real(), cx * cx * scc, 1e-12 * scc);
    EXPECT_NEAR(e.mean(3, i).real(), cy * scc, 1e-12 * scc);
    EXPECT_NEAR(e.mean(3, i).imag(), 0.0, 1e-12 * scc);
    const double sd = sigma2 / std::sqrt(double(N)) * (self_conjugate(m, g) ? std::sqrt(2.0) : 1.0);
    EXPECT_NEAR(e.mean(1, i).real(), cx * sigma2, 4 * std::abs(cx) * sd + 1e-12);
  }
}

// Batch means on correlated snapshots: every cell an OU process in snapshot
// time (x ← a x + √(1−a²) ξ, a = 0.8), N = 4000 snapshots in 40 batches of
// 100. For complex Gaussian modes the variance of the mean of |Û|² is
// σ⁴(1 + a²)/((1 − a²) N) (×2 for real modes): the reported errors match it
// within 12% on average, the scatter of S about σ² matches the reported
// errors (RMS z in [0.8, 1.25] over 39 modes), and batches of 1 (ignoring the
// correlation) underestimate the error by a factor ≈ 2.1, which the check catches.
TEST(StructureFactor, BatchErrorsMatchTheScatter) {
  const Grid g = make_grid({8, 8, 1}, 1.0);
  Decomposition dec(g, Comm::world(), kPeriodic);
  const double sigma2 = 1.0, a = 0.8;
  const int N = 4000;
  StructureFactor sf(dec, {.pairs = {{"u", "u"}}, .batch_size = 100});
  StructureFactor naive(dec, {.pairs = {{"u", "u"}}, .batch_size = 1});
  Field f = dec.make_field({"u"}, 0), xi = dec.make_field({"xi"}, 0);
  const Rng rng(5);
  fill_noise(f, 0, g, rng, 0, 0, sigma2 / g.cell_volume());
  for (int s = 0; s < N; ++s) {
    fill_noise(xi, 0, g, rng, static_cast<std::uint32_t>(s + 1), 0, sigma2 / g.cell_volume());
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) f(0, i, j, 0) = a * f(0, i, j, 0) + std::sqrt(1 - a * a) * xi(0, i, j, 0);
    sf.add_snapshot({{"u", f, 0}});
    naive.add_snapshot({{"u", f, 0}});
  }
  const StructureFactorEstimate e = sf.estimate(), en = naive.estimate();
  EXPECT_EQ(e.batches(), 40);
  double z2 = 0, ratio = 0, ratio_naive = 0;
  for (std::size_t i = 0; i < e.num_modes(); ++i) {
    const double theory =
        sigma2 * std::sqrt((1 + a * a) / (1 - a * a) / N * (self_conjugate(e.mode(i), g) ? 2.0 : 1.0));
    const double z = (e.mean(0, i).real() - sigma2) / e.standard_error(0, i);
    z2 += z * z;
    ratio += e.standard_error(0, i) / theory;
    ratio_naive += en.standard_error(0, i) / theory;
  }
  const double n = double(e.num_modes());
  EXPECT_GT(std::sqrt(z2 / n), 0.8);
  EXPECT_LT(std::sqrt(z2 / n), 1.25);
  EXPECT_NEAR(ratio / n, 1.0, 0.12);
  EXPECT_LT(ratio_naive / n, 0.6);  // the broken variant: correlation ignored
}

// Checkpoint round trip: save after 23 snapshots, restore into a new
// accumulator, continue to 37; every estimate is bitwise that of the
// uninterrupted run. Restoring into other pairs or another batch size fails.
TEST(StructureFactor, CheckpointRoundTripIsBitwise) {
  TempDir dir;
  const Grid g = make_grid({6, 4, 5}, 0.5);
  Decomposition dec(g, Comm::world(), kPeriodic);
  const StructureFactorParams params{.pairs = {{"a", "a"}, {"a", "f"}}, .batch_size = 5};
  StructureFactor whole(dec, params), first(dec, params);
  Field f = dec.make_field({"a", "f"}, 0);
  const Rng rng(3);
  auto snapshot = [&](int s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, 1.0);
    fill_noise(f, 1, g, rng, static_cast<std::uint32_t>(s), 1, 1.0);
  };
  const std::string path = dir.file("ck.h5");
  for (int s = 0; s < 23; ++s) {
    snapshot(s);
    whole.add_snapshot({{"a", f, 0}, {"f", f, 1, Centering::face(2)}});
    first.add_snapshot({{"a", f, 0}, {"f", f, 1, Centering::face(2)}});
  }
  {
    auto file = fluctus::io::H5File::create(path, Comm::world());
    first.save(file, "/checkpoint/sk");
    file.commit();
  }
  StructureFactor second(dec, params);
  {
    const auto file = fluctus::io::H5File::open(path, Comm::world());
    second.restore(file, "/checkpoint/sk");
    StructureFactor other_pairs(dec, {.pairs = {{"a", "a"}}, .batch_size = 5});
    EXPECT_THROW(other_pairs.restore(file, "/checkpoint/sk"), Error);
    StructureFactor other_batch(dec, {.pairs = params.pairs, .batch_size = 4});
    EXPECT_THROW(other_batch.restore(file, "/checkpoint/sk"), Error);
  }
  EXPECT_EQ(second.snapshots(), 23);
  for (int s = 23; s < 37; ++s) {
    snapshot(s);
    whole.add_snapshot({{"a", f, 0}, {"f", f, 1, Centering::face(2)}});
    second.add_snapshot({{"a", f, 0}, {"f", f, 1, Centering::face(2)}});
  }
  const StructureFactorEstimate ew = whole.estimate(), es = second.estimate();
  ASSERT_EQ(ew.num_modes(), es.num_modes());
  EXPECT_EQ(es.batches(), 7);
  int diff = 0;
  for (int p = 0; p < 2; ++p) {
    for (std::size_t i = 0; i < ew.num_modes(); ++i) {
      diff += !same_bits(ew.mean(p, i).real(), es.mean(p, i).real());
      diff += !same_bits(ew.mean(p, i).imag(), es.mean(p, i).imag());
      diff += !same_bits(ew.standard_error(p, i), es.standard_error(p, i));
      diff += !same_bits(ew.standard_error_imag(p, i), es.standard_error_imag(p, i));
    }
    for (std::size_t s = 0; s < ew.shells().size(); ++s) {
      diff += !same_bits(ew.shell_mean(p, s), es.shell_mean(p, s));
      diff += !same_bits(ew.shell_standard_error(p, s), es.shell_standard_error(p, s));
    }
  }
  EXPECT_EQ(diff, 0);
}

// write(): the datasets hold the estimate (modes, k, means, errors, shells)
// with the documented attributes.
TEST(StructureFactor, WritesEstimatesToHdf5) {
  TempDir dir;
  const Grid g = make_grid({8, 6, 1}, 0.5);
  Decomposition dec(g, Comm::world(), kPeriodic);
  StructureFactor sf(dec, {.pairs = {{"rho", "rho"}, {"rho", "vx"}}, .batch_size = 4});
  Field f = dec.make_field({"rho", "vx"}, 0);
  const Rng rng(11);
  for (int s = 0; s < 12; ++s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, 1.0);
    fill_noise(f, 1, g, rng, static_cast<std::uint32_t>(s), 1, 1.0);
    sf.add_snapshot({{"rho", f, 0}, {"vx", f, 1}});
  }
  const StructureFactorEstimate e = sf.estimate();
  const std::string path = dir.file("sk.h5");
  {
    auto file = fluctus::io::H5File::create(path, Comm::world());
    sf.write(file, "/sk");
    file.commit();
  }
  const auto file = fluctus::io::H5File::open(path, Comm::world());
  EXPECT_EQ(file.read_attribute_int("/sk", "snapshots"), 12);
  EXPECT_EQ(file.read_attribute_int("/sk", "batches"), 3);
  EXPECT_DOUBLE_EQ(file.read_attribute_double("/sk", "cell_volume"), g.cell_volume());
  EXPECT_DOUBLE_EQ(file.read_attribute_double("/sk", "volume"), g.volume());
  EXPECT_EQ(file.read_attribute_strings("/sk", "pairs"), (std::vector<std::string>{"rho,rho", "rho,vx"}));
  const auto mx = file.read_vector_int("/sk/mode_x"), my = file.read_vector_int("/sk/mode_y");
  const auto kx = file.read_vector_double("/sk/k_x");
  const auto re = file.read_vector_double("/sk/rho,vx/mean_re"), im = file.read_vector_double("/sk/rho,vx/mean_im");
  const auto se = file.read_vector_double("/sk/rho,rho/stderr_re");
  ASSERT_EQ(mx.size(), e.num_modes());
  ASSERT_EQ(re.size(), e.num_modes());
  for (std::size_t i = 0; i < e.num_modes(); ++i) {
    EXPECT_EQ(mx[i], e.mode(i)[0]);
    EXPECT_EQ(my[i], e.mode(i)[1]);
    EXPECT_DOUBLE_EQ(kx[i], e.wavevector(i)[0]);
    EXPECT_EQ(re[i], e.mean(1, i).real());
    EXPECT_EQ(im[i], e.mean(1, i).imag());
    EXPECT_EQ(se[i], e.standard_error(0, i));
  }
  const auto shell = file.read_vector_double("/sk/rho,rho/shell_mean");
  ASSERT_EQ(shell.size(), e.shells().size());
  for (std::size_t s = 0; s < shell.size(); ++s) EXPECT_DOUBLE_EQ(shell[s], e.shell_mean(0, s));
  EXPECT_EQ(file.read_vector_int("/sk/shell_count").size(), e.shells().size());
}

// Errors: a missing variable, a field of another shape, bad names and pairs.
TEST(StructureFactor, ReportsErrors) {
  const Grid g = make_grid({8, 4, 1}, 1.0);
  Decomposition dec(g, Comm::world(), kPeriodic);
  EXPECT_THROW(StructureFactor(dec, {}), Error);
  EXPECT_THROW(StructureFactor(dec, {.pairs = {{"a,b", "a"}}}), Error);
  const Grid single = make_grid({1, 1, 1}, 1.0);
  Decomposition dec1(single, Comm::world(), kPeriodic);
  EXPECT_THROW(StructureFactor(dec1, {.pairs = {{"a", "a"}}}), Error);
  StructureFactor sf(dec, {.pairs = {{"a", "b"}}});
  Field f = dec.make_field({"a", "b"}, 1);
  EXPECT_THROW(sf.add_snapshot({{"a", f, 0}}), Error);
  EXPECT_THROW(sf.add_snapshot({{"a", f, 0}, {"b", f, 2}}), Error);
  const Grid other = make_grid({4, 4, 1}, 1.0);
  Decomposition dec2(other, Comm::world(), kPeriodic);
  Field wrong = dec2.make_field({"b"}, 1);
  EXPECT_THROW(sf.add_snapshot({{"a", f, 0}, {"b", wrong, 0}}), Error);
  EXPECT_THROW((void)sf.pair_index("b", "a"), Error);
  EXPECT_THROW((void)sf.mean(3, {1, 0, 0}), Error);
  EXPECT_TRUE(std::isnan(sf.mean(0, {1, 0, 0})));  // no snapshot yet
}

// ---------------------------------------------------------------- dynamic --

// Every cell an independent OU process in sample time, x ← a x + √(1−a²) ξ
// (a = 0.8) with per-cell variance σ²/ΔV: δÛ_k(t) is OU with S(k, t) =
// σ² a^|t| at every k ≠ 0. N = 8000 samples, lags up to 12, 20 batches of
// 400: each lag within 4 of its batch errors for three modes (one of them in
// the conjugate half); the spectrum obeys ∫ S dω/2π = S(k, 0) to round-off
// and equals the windowed transform of the correlation.
TEST(DynamicStructureFactor, OrnsteinUhlenbeckModes) {
  const Grid g = make_grid({8, 4, 1}, 0.5);
  Decomposition dec(g, Comm::world(), kPeriodic);
  const double sigma2 = 1.7, a = 0.8, dt = 0.05;
  const int N = 8000, L = 12;
  DynamicStructureFactorParams params;
  params.modes = {{1, 0, 0}, {2, -1, 0}, {-3, 1, 0}};
  params.pairs = {{"u", "u"}, {"u", "w"}};
  params.max_lag = L;
  params.sample_interval = dt;
  params.expected_samples = N;
  DynamicStructureFactor dsf(dec, params);
  EXPECT_EQ(dsf.batch_size(), 400);
  Field f = dec.make_field({"u", "w"}, 1), xi = dec.make_field({"xi"}, 0);
  const Rng rng(17);
  fill_noise(f, 0, g, rng, 0, 0, sigma2 / g.cell_volume());
  for (int s = 0; s < N; ++s) {
    fill_noise(xi, 0, g, rng, static_cast<std::uint32_t>(s + 1), 0, sigma2 / g.cell_volume());
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 8; ++i) {
        f(0, i, j, 0) = a * f(0, i, j, 0) + std::sqrt(1 - a * a) * xi(0, i, j, 0);
        f(1, i, j, 0) = 0.5 * f(0, i, j, 0) + 10.0;  // w = u/2 + const: S_uw = S_uu/2
      }
    dsf.add_sample({{"u", f, 0}, {"w", f, 1}});
  }
  EXPECT_EQ(dsf.samples(), N);
  const std::vector<double> omega = dsf.frequencies();
  ASSERT_EQ(omega.size(), static_cast<std::size_t>(2 * L + 1));
  const double domega = omega[1] - omega[0];
  EXPECT_NEAR(domega, 2 * kPi / ((2 * L + 1) * dt), 1e-12);
  for (int mode = 0; mode < 3; ++mode) {
    for (int lag = -L; lag <= L; ++lag) {
      const std::complex<double> c = dsf.correlation(0, mode, lag);
      const double expect = sigma2 * std::pow(a, std::abs(lag));
      EXPECT_NEAR(c.real(), expect, 4 * dsf.correlation_standard_error(0, mode, lag)) << mode << " " << lag;
      EXPECT_NEAR(c.imag(), 0.0, 4 * dsf.correlation_standard_error_imag(0, mode, lag) + 1e-12);
      EXPECT_NEAR(dsf.correlation(1, mode, lag).real(), 0.5 * c.real(), 1e-12 * sigma2);
    }
    // The error bars are the right size: σ_stat of the lag-0 estimate for a
    // complex OU mode is σ² √((1+a²)/((1−a²) N)).
    EXPECT_NEAR(dsf.correlation_standard_error(0, mode, 0) / (sigma2 * std::sqrt((1 + a * a) / (1 - a * a) / N)),
                1.0, 0.35);
    const std::vector<std::complex<double>> S = dsf.spectrum(0, mode);
    ASSERT_EQ(S.size(), omega.size());
    std::complex<double> integral = 0;
    for (const auto& s : S) integral += s * domega / (2 * kPi);
    EXPECT_NEAR(integral.real(), dsf.correlation(0, mode, 0).real(), 1e-12 * sigma2);
    EXPECT_NEAR(integral.imag(), dsf.correlation(0, mode, 0).imag(), 1e-12 * sigma2);
    // Direct windowed transform: S(ω) = Δt Σ_t w(t) C(t) e^{iωt}, Hann window.
    for (std::size_t w = 0; w < omega.size(); w += 5) {
      std::complex<double> direct = 0;
      for (int lag = -L; lag <= L; ++lag) {
        const double hann = 0.5 * (1 + std::cos(kPi * lag / (L + 1)));
        direct += dt * hann * dsf.correlation(0, mode, lag) * std::polar(1.0, omega[w] * lag * dt);
      }
      EXPECT_NEAR(S[w].real(), direct.real(), 1e-12 * sigma2 * dt * L);
      EXPECT_NEAR(S[w].imag(), direct.imag(), 1e-12 * sigma2 * dt * L);
    }
  }
  // A broken variant fails: the same data read as a = 0.9 misses at lag 6.
  EXPECT_GT(std::abs(dsf.correlation(0, 0, 6).real() - sigma2 * std::pow(0.9, 6)),
            4 * dsf.correlation_standard_error(0, 0, 6));
}

// The dynamic structure factor's amplitudes follow the static normalisation:
// a single Fourier mode gives δÛ = â exactly, and S(k, 0) agrees with the
// static S(k) of the same snapshots; checkpoint round trip is bitwise; the
// HDF5 output holds the correlation and spectrum.
TEST(DynamicStructureFactor, MatchesStaticAndRoundTrips) {
  TempDir dir;
  const Grid g = make_grid({6, 5, 4}, 0.3);
  Decomposition dec(g, Comm::world(), kPeriodic);
  DynamicStructureFactorParams params;
  params.modes = {{1, 2, 0}, {-2, 0, 1}};
  params.pairs = {{"a", "a"}, {"a", "b"}};
  params.max_lag = 4;
  params.batch_size = 3;
  params.keep_series = true;
  DynamicStructureFactor first(dec, params);
  StructureFactor sf(dec, {.pairs = {{"a", "a"}, {"a", "b"}}});
  Field f = dec.make_field({"a", "b"}, 0);
  fill_mode(f, 0, g, {1, 2, 0}, {0.5, 0.25}, Centering::cell());
  fill_mode(f, 1, g, {1, 2, 0}, {-0.1, 0.3}, Centering::face(1));
  first.add_sample({{"a", f, 0}, {"b", f, 1, Centering::face(1)}});
  EXPECT_NEAR(first.amplitude(0, 0).real(), 0.5, 1e-12);
  EXPECT_NEAR(first.amplitude(0, 0).imag(), 0.25, 1e-12);
  EXPECT_NEAR(first.amplitude(1, 0).real(), -0.1, 1e-12);
  EXPECT_NEAR(first.amplitude(1, 0).imag(), 0.3, 1e-12);
  EXPECT_NEAR(std::abs(first.amplitude(0, 1)), 0.0, 1e-12);

  const Rng rng(23);
  const std::string path = dir.file("dsf.h5");
  for (int s = 0; s < 20; ++s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, 1.0);
    fill_noise(f, 1, g, rng, static_cast<std::uint32_t>(s), 1, 1.0);
    first.add_sample({{"a", f, 0}, {"b", f, 1, Centering::face(1)}});
    sf.add_snapshot({{"a", f, 0}, {"b", f, 1, Centering::face(1)}});
    if (s == 9) {
      auto file = fluctus::io::H5File::create(path, Comm::world());
      first.save(file, "/checkpoint/dsf");
      file.commit();
    }
  }
  DynamicStructureFactor second(dec, params);
  {
    const auto file = fluctus::io::H5File::open(path, Comm::world());
    second.restore(file, "/checkpoint/dsf");
  }
  EXPECT_EQ(second.samples(), 11);
  for (int s = 10; s < 20; ++s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, 1.0);
    fill_noise(f, 1, g, rng, static_cast<std::uint32_t>(s), 1, 1.0);
    second.add_sample({{"a", f, 0}, {"b", f, 1, Centering::face(1)}});
  }
  int diff = 0;
  for (int p = 0; p < 2; ++p)
    for (int m = 0; m < 2; ++m)
      for (int lag = -4; lag <= 4; ++lag) {
        diff += !same_bits(first.correlation(p, m, lag).real(), second.correlation(p, m, lag).real());
        diff += !same_bits(first.correlation(p, m, lag).imag(), second.correlation(p, m, lag).imag());
        diff += !same_bits(first.correlation_standard_error(p, m, lag),
                           second.correlation_standard_error(p, m, lag));
      }
  EXPECT_EQ(diff, 0);
  EXPECT_EQ(second.series(0, 1), first.series(0, 1));

  // S(k, t = 0) over the 20 noise samples equals the static S(k) of the same
  // snapshots (the static one is plain FFT, the dynamic one a direct sum).
  DynamicStructureFactor noise_only(dec, params);
  for (int s = 0; s < 20; ++s) {
    fill_noise(f, 0, g, rng, static_cast<std::uint32_t>(s), 0, 1.0);
    fill_noise(f, 1, g, rng, static_cast<std::uint32_t>(s), 1, 1.0);
    noise_only.add_sample({{"a", f, 0}, {"b", f, 1, Centering::face(1)}});
  }
  for (int m = 0; m < 2; ++m)
    for (int p = 0; p < 2; ++p) {
      EXPECT_NEAR(noise_only.correlation(p, m, 0).real(), sf.mean(p, params.modes[m]), 1e-12);
      EXPECT_NEAR(noise_only.correlation(p, m, 0).imag(), sf.mean_imag(p, params.modes[m]), 1e-12);
    }

  const std::string out = dir.file("dsf_out.h5");
  {
    auto file = fluctus::io::H5File::create(out, Comm::world());
    second.write(file, "/dsf");
    file.commit();
  }
  const auto file = fluctus::io::H5File::open(out, Comm::world());
  EXPECT_EQ(file.read_attribute_int("/dsf", "samples"), 21);
  EXPECT_EQ(file.read_vector_int("/dsf/lag").size(), 9u);
  const auto re = file.read_vector_double("/dsf/a,b/correlation_re");
  ASSERT_EQ(re.size(), 2u * 9u);
  EXPECT_EQ(re[9 + 4 + 2], second.correlation(1, 1, 2).real());  // [mode][lag], lag from −4
  const auto sre = file.read_vector_double("/dsf/a,a/spectrum_re");
  ASSERT_EQ(sre.size(), 2u * 9u);
  EXPECT_EQ(sre[3], second.spectrum(0, 0)[3].real());
  EXPECT_EQ(file.read_vector_double("/dsf/series/a_re").size(), 21u * 2u);
}

// Errors: k = 0, a mode out of an inactive direction, no lag, a missing variable.
TEST(DynamicStructureFactor, ReportsErrors) {
  const Grid g = make_grid({8, 4, 1}, 1.0);
  Decomposition dec(g, Comm::world(), kPeriodic);
  DynamicStructureFactorParams p;
  p.pairs = {{"a", "a"}};
  p.max_lag = 3;
  p.modes = {{0, 0, 0}};
  EXPECT_THROW(DynamicStructureFactor(dec, p), Error);
  p.modes = {{1, 0, 1}};
  EXPECT_THROW(DynamicStructureFactor(dec, p), Error);
  p.modes = {{1, 0, 0}};
  p.max_lag = -1;
  EXPECT_THROW(DynamicStructureFactor(dec, p), Error);
  p.max_lag = 2;
  DynamicStructureFactor dsf(dec, p);
  Field f = dec.make_field({"b"}, 0);
  EXPECT_THROW(dsf.add_sample({{"b", f, 0}}), Error);
  EXPECT_TRUE(std::isnan(dsf.correlation(0, 0, 0).real()));
}
