// Unit tests of analysis::MultiTauCorrelator: its lags, C(t), MSD and block
// errors equal a brute-force computation of the same estimators on a short
// series (every level), a checkpoint round trip continues bit for bit, the
// HDF5 output holds the accessors' values, and bad parameters are rejected.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/analysis/multi_tau_correlator.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/io/h5_file.hpp"
#include "support/ou_series.hpp"
#include "support/temp_dir.hpp"

using fluctus::Error;
using fluctus::ErrorKind;
using fluctus::analysis::MultiTauCorrelator;
using fluctus::analysis::MultiTauParams;
using fluctus::core::Comm;
using fluctus::core::Rng;

namespace {

MultiTauParams small_params() {
  MultiTauParams p;
  p.components = 2;
  p.points = 8;
  p.average = 2;
  p.max_lag = 40;  // levels 0..3: lags up to 7·8 = 56
  p.sample_interval = 0.25;
  p.block_length = 128;
  return p;
}

std::vector<std::vector<double>> ou(int d, std::int64_t n, std::uint32_t seed) {
  fluctus::test::OuSeries s(Rng(seed), d, 1.5, 0.8);
  std::vector<std::vector<double>> out;
  s.generate(n, [&](const double* v) { out.emplace_back(v, v + d); });
  return out;
}

// The estimators of the file comment, computed directly: block averages of
// width w of the samples and of their trapezoidal integral, every product of
// two block averages j apart whose later block ends in [from, to).
struct Direct {
  double c = 0, msd = 0;
  std::int64_t n = 0;
};

Direct direct(const std::vector<std::vector<double>>& v, double dt, std::int64_t w, std::int64_t j,
              std::int64_t from, std::int64_t to) {
  const std::size_t d = v[0].size();
  std::vector<std::vector<double>> x(v.size(), std::vector<double>(d, 0.0));
  for (std::size_t i = 1; i < v.size(); ++i)
    for (std::size_t c = 0; c < d; ++c) x[i][c] = x[i - 1][c] + 0.5 * dt * (v[i - 1][c] + v[i][c]);
  const std::int64_t blocks = static_cast<std::int64_t>(v.size()) / w;
  auto avg = [&](const std::vector<std::vector<double>>& s, std::int64_t b, std::size_t c) {
    double a = 0;
    for (std::int64_t i = b * w; i < (b + 1) * w; ++i) a += s[static_cast<std::size_t>(i)][c];
    return a / double(w);
  };
  Direct r;
  for (std::int64_t b = j; b < blocks; ++b) {
    const std::int64_t end = (b + 1) * w;  // samples seen when block b completes
    if (end <= from || end > to) continue;
    for (std::size_t c = 0; c < d; ++c) {
      r.c += avg(v, b, c) * avg(v, b - j, c);
      const double dx = avg(x, b, c) - avg(x, b - j, c);
      r.msd += dx * dx;
    }
    ++r.n;
  }
  r.c /= double(r.n) * double(d);
  r.msd /= double(r.n) * double(d);
  return r;
}

}  // namespace

TEST(MultiTauCorrelator, LagsAndLevels) {
  const MultiTauParams p = small_params();
  EXPECT_EQ(MultiTauCorrelator::levels_for(p), 4);
  MultiTauCorrelator mt(p);
  ASSERT_EQ(mt.num_lags(), 8 + 3 * 4);
  const std::vector<std::int64_t> expect{0,  1,  2,  3,  4,  5,  6,  7,  8,  10,
                                         12, 14, 16, 20, 24, 28, 32, 40, 48, 56};
  for (std::int64_t k = 0; k < mt.num_lags(); ++k) {
    EXPECT_EQ(mt.lag(k), expect[static_cast<std::size_t>(k)]);
    EXPECT_EQ(mt.time(k), 0.25 * double(expect[static_cast<std::size_t>(k)]));
  }
  // The smallest valid block: 2 × 56 rounded up to a multiple of 8; a long run gets its blocks.
  EXPECT_EQ(MultiTauCorrelator::block_length_for(p, 1000, 20), 112);
  EXPECT_EQ(MultiTauCorrelator::block_length_for(p, 100000, 20), 5000);
}

TEST(MultiTauCorrelator, EqualsTheDirectEstimatorsOnEveryLevel) {
  const MultiTauParams p = small_params();
  const auto v = ou(2, 1000, 3);
  MultiTauCorrelator mt(p);
  for (const auto& s : v) mt.add(s);
  EXPECT_EQ(mt.samples(), 1000);
  EXPECT_EQ(mt.blocks(), 7);  // 1000 / 128
  double integral = 0;
  for (std::int64_t k = 0; k < mt.num_lags(); ++k) {
    const std::int64_t w = fluctus::test::OuExpectation::width(mt, k), j = mt.lag(k) / w;
    const Direct all = direct(v, p.sample_interval, w, j, 0, 1000);
    EXPECT_EQ(mt.count(k), all.n) << "lag " << mt.lag(k);
    EXPECT_NEAR(mt.correlation(k), all.c, 1e-13) << "lag " << mt.lag(k);
    EXPECT_NEAR(mt.msd(k), all.msd, 1e-13 * (1 + all.msd)) << "lag " << mt.lag(k);
    if (k > 0) integral += 0.5 * (mt.time(k) - mt.time(k - 1)) * (mt.correlation(k - 1) + mt.correlation(k));
    EXPECT_NEAR(mt.integral(k), integral, 1e-13);
    // Block errors: the standard error of the 7 complete blocks' own estimates.
    std::vector<double> bc, bm;
    for (std::int64_t b = 0; b < 7; ++b) {
      const Direct one = direct(v, p.sample_interval, w, j, b * 128, (b + 1) * 128);
      if (one.n == 0) continue;
      bc.push_back(one.c);
      bm.push_back(one.msd);
    }
    ASSERT_EQ(static_cast<std::int64_t>(bc.size()), mt.blocks_with(k));
    auto stderr_of = [](const std::vector<double>& x) {
      double m = 0, s = 0;
      for (double y : x) m += y;
      m /= double(x.size());
      for (double y : x) s += (y - m) * (y - m);
      return std::sqrt(s / double(x.size() - 1) / double(x.size()));
    };
    EXPECT_NEAR(mt.correlation_error(k), stderr_of(bc), 1e-12) << "lag " << mt.lag(k);
    EXPECT_NEAR(mt.msd_error(k), stderr_of(bm), 1e-12 * (1 + stderr_of(bm))) << "lag " << mt.lag(k);
  }
  EXPECT_TRUE(std::isfinite(mt.block_correlation(0)));
  EXPECT_TRUE(std::isfinite(mt.integral_error(mt.num_lags() - 1)));
}

TEST(MultiTauCorrelator, ScalarSeriesAndEmptyLags) {
  MultiTauParams p = small_params();
  p.components = 1;
  MultiTauCorrelator mt(p);
  EXPECT_TRUE(std::isnan(mt.correlation(0)));
  for (int i = 0; i < 10; ++i) mt.add(double(i % 3));
  EXPECT_EQ(mt.count(0), 10);
  EXPECT_NEAR(mt.correlation(0), (0.0 + 1 + 4 + 0 + 1 + 4 + 0 + 1 + 4 + 0) / 10, 1e-15);
  EXPECT_EQ(mt.count(19), 0);  // lag 56: not yet
  EXPECT_TRUE(std::isnan(mt.correlation(19)));
  EXPECT_TRUE(std::isnan(mt.integral(19)));
  EXPECT_TRUE(std::isnan(mt.correlation_error(0)));  // no complete block
  const double two[2] = {1, 2};
  EXPECT_THROW(mt.add(std::span<const double>(two, 2)), Error);
}

TEST(MultiTauCorrelator, RestartContinuesBitwise) {
  const fluctus::test::TempDir dir("multi_tau");
  const MultiTauParams p = small_params();
  const auto v = ou(2, 2000, 11);
  MultiTauCorrelator whole(p), first(p), second(p);
  for (const auto& s : v) whole.add(s);
  for (std::size_t i = 0; i < 733; ++i) first.add(v[i]);  // mid-block, mid-average on every level
  const std::string path = dir.path() + "/mt.h5";
  {
    auto f = fluctus::io::H5File::create(path, Comm::world());
    first.save(f, "/state");
    f.commit();
  }
  {
    const auto f = fluctus::io::H5File::open(path, Comm::world());
    second.restore(f, "/state");
  }
  for (std::size_t i = 733; i < v.size(); ++i) second.add(v[i]);
  ASSERT_EQ(second.samples(), whole.samples());
  ASSERT_EQ(second.blocks(), whole.blocks());
  for (std::int64_t k = 0; k < whole.num_lags(); ++k) {
    EXPECT_EQ(second.count(k), whole.count(k));
    EXPECT_EQ(second.correlation(k), whole.correlation(k));
    EXPECT_EQ(second.msd(k), whole.msd(k));
    EXPECT_EQ(second.integral(k), whole.integral(k));
    EXPECT_EQ(second.correlation_error(k), whole.correlation_error(k));
    EXPECT_EQ(second.msd_error(k), whole.msd_error(k));
    EXPECT_EQ(second.integral_error(k), whole.integral_error(k));
    EXPECT_EQ(second.block_correlation(k), whole.block_correlation(k));
  }
  // A correlator with other parameters refuses the state.
  MultiTauParams other = p;
  other.points = 16;
  other.block_length = 256;
  MultiTauCorrelator wrong(other);
  const auto f = fluctus::io::H5File::open(path, Comm::world());
  EXPECT_THROW(wrong.restore(f, "/state"), Error);
  EXPECT_THROW(wrong.restore(f, "/nothing"), Error);
}

TEST(MultiTauCorrelator, WritesItsResults) {
  const fluctus::test::TempDir dir("multi_tau");
  MultiTauCorrelator mt(small_params());
  for (const auto& s : ou(2, 600, 5)) mt.add(s);
  const std::string path = dir.path() + "/out.h5";
  {
    auto f = fluctus::io::H5File::create(path, Comm::world());
    mt.write(f, "/c");
    f.commit();
  }
  const auto f = fluctus::io::H5File::open(path, Comm::world());
  const auto lag = f.read_vector_int("/c/lag");
  const auto c = f.read_vector_double("/c/correlation");
  const auto e = f.read_vector_double("/c/correlation_error");
  const auto in = f.read_vector_double("/c/integral");
  const auto n = f.read_vector_int("/c/count");
  ASSERT_EQ(static_cast<std::int64_t>(lag.size()), mt.num_lags());
  for (std::int64_t k = 0; k < mt.num_lags(); ++k) {
    const auto i = static_cast<std::size_t>(k);
    EXPECT_EQ(lag[i], mt.lag(k));
    EXPECT_EQ(n[i], mt.count(k));
    EXPECT_EQ(c[i], mt.correlation(k));
    EXPECT_EQ(e[i], mt.correlation_error(k));
    EXPECT_EQ(in[i], mt.integral(k));
  }
  EXPECT_EQ(f.read_attribute_int("/c", "samples"), 600);
  EXPECT_EQ(f.read_attribute_double("/c", "sample_interval"), 0.25);
}

TEST(MultiTauCorrelator, RejectsBadParameters) {
  auto expect_config = [](MultiTauParams p) {
    try {
      MultiTauCorrelator mt(p);
      ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kConfig) << e.what();
    }
  };
  using Edit = void (*)(MultiTauParams&);
  const Edit edits[] = {
      [](MultiTauParams& p) { p.points = 9; },           // not a multiple of average
      [](MultiTauParams& p) { p.average = 1; },
      [](MultiTauParams& p) { p.max_lag = 0; },
      [](MultiTauParams& p) { p.block_length = 100; },   // not a multiple of 8
      [](MultiTauParams& p) { p.block_length = 104; },   // below 2 × 56
      [](MultiTauParams& p) { p.sample_interval = 0; },
      [](MultiTauParams& p) { p.components = 0; },
  };
  for (Edit edit : edits) {
    MultiTauParams p = small_params();
    edit(p);
    expect_config(p);
  }
}
