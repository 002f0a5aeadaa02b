#include "fluctus/analysis/multi_tau_correlator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kFormat = "fluctus-multi-tau-correlator";
constexpr int kFormatVersion = 1;

std::size_t sz(std::int64_t n) { return static_cast<std::size_t>(n); }

std::int64_t ipow(std::int64_t b, int e) {
  std::int64_t r = 1;
  for (int i = 0; i < e; ++i) r *= b;
  return r;
}

[[noreturn]] void bad(const std::string& what) {
  throw Error(ErrorKind::kConfig, "MultiTauCorrelator", what);
}

// The top lag (p − 1) m^{S−1} of S levels.
std::int64_t top_lag(const MultiTauParams& p, int levels) { return (p.points - 1) * ipow(p.average, levels - 1); }

std::int64_t min_block_length(const MultiTauParams& p, int levels) {
  const std::int64_t w = ipow(p.average, levels - 1);
  return (2 * top_lag(p, levels) + w - 1) / w * w;
}

}  // namespace

int MultiTauCorrelator::levels_for(const MultiTauParams& p) {
  if (p.points < 2 || p.average < 2 || p.points % p.average != 0)
    bad("points (" + std::to_string(p.points) + ") must be a multiple of average (" + std::to_string(p.average) +
        "), both at least 2");
  if (p.max_lag < 1) bad("max_lag must be at least 1 sample");
  int s = 1;
  while (top_lag(p, s) < p.max_lag) {
    if (top_lag(p, s) > std::numeric_limits<std::int64_t>::max() / (4 * p.average)) bad("max_lag is too large");
    ++s;
  }
  return s;
}

std::int64_t MultiTauCorrelator::block_length_for(const MultiTauParams& p, std::int64_t expected_samples,
                                                  std::int64_t blocks) {
  const int s = levels_for(p);
  const std::int64_t w = ipow(p.average, s - 1);
  const std::int64_t b = blocks >= 1 ? expected_samples / blocks / w * w : 0;
  return std::max(b, min_block_length(p, s));
}

MultiTauCorrelator::MultiTauCorrelator(const MultiTauParams& params) : p_(params) {
  levels_ = levels_for(p_);
  if (p_.components < 1) bad("components must be at least 1");
  if (!(p_.sample_interval > 0) || !std::isfinite(p_.sample_interval)) bad("sample_interval must be positive");
  const std::int64_t w = ipow(p_.average, levels_ - 1);
  if (p_.block_length < min_block_length(p_, levels_) || p_.block_length % w != 0)
    bad("block_length " + std::to_string(p_.block_length) + " must be a multiple of " + std::to_string(w) +
        " (the coarsest block average) and at least " + std::to_string(min_block_length(p_, levels_)) +
        " (twice the top lag " + std::to_string(top_lag(p_, levels_)) + ")");
  const int P = p_.points, m = p_.average, d = p_.components;
  for (int j = 0; j < P; ++j) lag_.push_back(j);
  for (int l = 1; l < levels_; ++l)
    for (int j = P / m; j < P; ++j) lag_.push_back(j * ipow(m, l));
  const std::size_t K = lag_.size(), S = sz(levels_);
  val_.assign(S * sz(P) * sz(d), 0.0);
  pos_ = val_;
  head_.assign(S, 0);
  fill_.assign(S, 0);
  acc_val_.assign(S * sz(d), 0.0);
  acc_pos_ = acc_val_;
  acc_n_.assign(S, 0);
  x_.assign(sz(d), 0.0);
  last_v_ = x_;
  scratch_v_ = x_;
  scratch_x_ = x_;
  bc_.assign(K, 0.0);
  bm_ = tc_ = tm_ = bc_;
  bcount_.assign(K, 0);
  tcount_ = bcount_;
  bn_.assign(K, 0);
  s1_.assign(3 * K, 0.0);
  s2_ = s11_ = first_ = last_ = s1_;
  block_est_.assign(3 * K, 0.0);
}

std::size_t MultiTauCorrelator::first_lag_index(int level) const {
  const int P = p_.points, m = p_.average;
  return level == 0 ? 0 : sz(P) + sz(level - 1) * sz(P - P / m);
}

void MultiTauCorrelator::add(std::span<const double> v) {
  const int d = p_.components;
  if (static_cast<int>(v.size()) != d)
    throw Error(ErrorKind::kRuntime, "MultiTauCorrelator",
                "a sample has " + std::to_string(v.size()) + " values, the series " + std::to_string(d));
  // x(t_n) = x(t_{n−1}) + Δt (v_{n−1} + v_n)/2, x(t_0) = 0: the trapezoidal displacement.
  for (int c = 0; c < d; ++c) {
    if (samples_ > 0) x_[sz(c)] += 0.5 * p_.sample_interval * (last_v_[sz(c)] + v[sz(c)]);
    last_v_[sz(c)] = v[sz(c)];
  }
  push(0, v.data(), x_.data());
  ++samples_;
  if (samples_ % p_.block_length == 0) close_block();
}

void MultiTauCorrelator::push(int level, const double* v, const double* x) {
  const int P = p_.points, m = p_.average, d = p_.components;
  const std::size_t base = sz(level) * sz(P) * sz(d);
  std::int64_t& head = head_[sz(level)];
  std::int64_t& fill = fill_[sz(level)];
  head = (head + 1) % P;
  double* nv = &val_[base + sz(head) * sz(d)];
  double* nx = &pos_[base + sz(head) * sz(d)];
  for (int c = 0; c < d; ++c) {
    nv[c] = v[c];
    nx[c] = x[c];
  }
  fill = std::min<std::int64_t>(fill + 1, P);
  // The newest value times those j before it: level 0 all j < p, the others
  // j ≥ p/m (shorter lags are the finer level's).
  const int j0 = level == 0 ? 0 : P / m;
  const std::size_t k0 = first_lag_index(level);
  for (int j = j0; j < fill; ++j) {
    const std::size_t slot = sz((head - j + P) % P);
    const double* ov = &val_[base + slot * sz(d)];
    const double* ox = &pos_[base + slot * sz(d)];
    double sc = 0, sm = 0;
    for (int c = 0; c < d; ++c) {
      sc += nv[c] * ov[c];
      const double dx = nx[c] - ox[c];
      sm += dx * dx;
    }
    const std::size_t k = k0 + sz(j - j0);
    bc_[k] += sc;
    bm_[k] += sm;
    ++bcount_[k];
  }
  if (level + 1 == levels_) return;
  double* av = &acc_val_[sz(level) * sz(d)];
  double* ax = &acc_pos_[sz(level) * sz(d)];
  for (int c = 0; c < d; ++c) {
    av[c] += nv[c];
    ax[c] += nx[c];
  }
  if (++acc_n_[sz(level)] < m) return;
  for (int c = 0; c < d; ++c) {
    scratch_v_[sz(c)] = av[c] / m * p_.block_scale;
    scratch_x_[sz(c)] = ax[c] / m * p_.block_scale;
    av[c] = 0;
    ax[c] = 0;
  }
  acc_n_[sz(level)] = 0;
  // push stores its inputs before it overwrites the scratch for the next level.
  push(level + 1, scratch_v_.data(), scratch_x_.data());
}

void MultiTauCorrelator::close_block() {
  const std::size_t K = lag_.size();
  const double inv_d = 1.0 / p_.components;
  // The block's own estimates; its lags are a prefix (a lag's first product
  // comes after every shorter lag's).
  double integral = 0;
  for (std::size_t k = 0; k < K && bcount_[k] > 0; ++k) {
    const double c = bc_[k] / double(bcount_[k]) * inv_d;
    const double msd = bm_[k] / double(bcount_[k]) * inv_d;
    if (k > 0) integral += 0.5 * double(lag_[k] - lag_[k - 1]) * p_.sample_interval * (block_est_[k - 1] + c);
    block_est_[k] = c;
    block_est_[K + k] = msd;
    block_est_[2 * K + k] = integral;
    const bool first = bn_[k] == 0;
    for (std::size_t q = 0; q < 3; ++q) {
      const std::size_t i = q * K + k;
      if (first) first_[i] = block_est_[i];
      const double y = block_est_[i] - first_[i];
      s1_[i] += y;
      s2_[i] += y * y;
      if (!first) s11_[i] += y * last_[i];
      last_[i] = y;
    }
    ++bn_[k];
  }
  for (std::size_t k = 0; k < K; ++k) {
    tc_[k] += bc_[k];
    tm_[k] += bm_[k];
    tcount_[k] += bcount_[k];
    bc_[k] = bm_[k] = 0;
    bcount_[k] = 0;
  }
  ++blocks_;
}

std::int64_t MultiTauCorrelator::count(std::int64_t k) const {
  return tcount_[sz(k)] + bcount_[sz(k)];
}

double MultiTauCorrelator::correlation(std::int64_t k) const {
  const std::int64_t n = count(k);
  return n > 0 ? (tc_[sz(k)] + bc_[sz(k)]) / double(n) / p_.components : kNaN;
}

double MultiTauCorrelator::msd(std::int64_t k) const {
  const std::int64_t n = count(k);
  return n > 0 ? (tm_[sz(k)] + bm_[sz(k)]) / double(n) / p_.components : kNaN;
}

double MultiTauCorrelator::integral(std::int64_t k) const {
  double s = 0, prev = correlation(0);
  for (std::int64_t i = 1; i <= k; ++i) {
    const double c = correlation(i);
    s += 0.5 * double(lag(i) - lag(i - 1)) * p_.sample_interval * (prev + c);
    prev = c;
  }
  return std::isfinite(prev) ? s : kNaN;
}

double MultiTauCorrelator::error(Quantity q, std::int64_t k) const {
  const std::int64_t n = bn_[sz(k)];
  if (n < 2) return kNaN;
  const std::size_t i = sz(q) * lag_.size() + sz(k);
  const double mean = s1_[i] / double(n);
  const double var = (s2_[i] - double(n) * mean * mean) / double(n - 1);
  return std::sqrt(std::max(var, 0.0) / double(n));
}

double MultiTauCorrelator::block_correlation(std::int64_t k) const {
  const std::int64_t n = bn_[sz(k)];
  if (n < 3) return kNaN;
  const std::size_t i = sz(k);  // quantity C
  // Shifted by the first block's estimate, y_0 = 0: Σ_{b≥1} y_b = s1 and Σ_{b≥1} y_{b−1} = s1 − y_{n−1}.
  const double mean = s1_[i] / double(n);
  const double num = s11_[i] - mean * (2 * s1_[i] - last_[i]) + double(n - 1) * mean * mean;
  const double den = s2_[i] - double(n) * mean * mean;
  return den > 0 ? num / den : kNaN;
}

void MultiTauCorrelator::write(io::H5File& file, const std::string& group) const {
  const std::int64_t K = num_lags();
  std::vector<double> t(sz(K)), c(sz(K)), ce(sz(K)), m(sz(K)), me(sz(K)), in(sz(K)), ie(sz(K)), r1(sz(K));
  std::vector<std::int64_t> n(sz(K));
  double s = 0;
  for (std::int64_t k = 0; k < K; ++k) {
    const std::size_t i = sz(k);
    t[i] = time(k);
    c[i] = correlation(k);
    if (k > 0) s += 0.5 * (t[i] - t[i - 1]) * (c[i - 1] + c[i]);
    in[i] = s;
    ce[i] = correlation_error(k);
    m[i] = msd(k);
    me[i] = msd_error(k);
    ie[i] = integral_error(k);
    r1[i] = block_correlation(k);
    n[i] = count(k);
  }
  file.create_group(group);
  file.write_attribute(group, "components", p_.components);
  file.write_attribute(group, "points", p_.points);
  file.write_attribute(group, "average", p_.average);
  file.write_attribute(group, "levels", levels_);
  file.write_attribute(group, "max_lag", p_.max_lag);
  file.write_attribute(group, "samples", samples_);
  file.write_attribute(group, "blocks", blocks_);
  file.write_attribute(group, "block_length", p_.block_length);
  file.write_attribute(group, "sample_interval", p_.sample_interval);
  file.write_attribute(group, "convention",
                       "C(t) = (1/d) sum_i <v_i(t0) v_i(t0+t)>; msd per component of the trapezoidal integral "
                       "of the series; integral = trapezoidal int_0^t C dt on the lags; errors: standard error "
                       "of the means of independent blocks of block_length samples");
  file.write_vector(group + "/lag", lag_);
  file.write_vector(group + "/time", t);
  file.write_vector(group + "/count", n);
  file.write_vector(group + "/correlation", c);
  file.write_vector(group + "/correlation_error", ce);
  file.write_vector(group + "/msd", m);
  file.write_vector(group + "/msd_error", me);
  file.write_vector(group + "/integral", in);
  file.write_vector(group + "/integral_error", ie);
  file.write_vector(group + "/block_correlation", r1);
}

void MultiTauCorrelator::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  file.write_attribute(group, "format", kFormat);
  file.write_attribute(group, "formatVersion", kFormatVersion);
  file.write_attribute(group, "params",
                       std::vector<std::int64_t>{p_.components, p_.points, p_.average, p_.max_lag, p_.block_length});
  file.write_attribute(group, "doubles", std::vector<double>{p_.sample_interval, p_.block_scale});
  file.write_attribute(group, "samples", samples_);
  file.write_attribute(group, "blocks", blocks_);
  state_arrays(*this, [&](const char* name, const auto& v) { file.write_vector(group + "/" + name, v); });
}

void MultiTauCorrelator::restore(const io::H5File& file, const std::string& group) {
  auto fail = [&](const std::string& what) {
    throw Error(ErrorKind::kIo, file.path(), "cannot restore the correlator " + group + ": " + what);
  };
  if (!file.exists(group) || !file.has_attribute(group, "format") ||
      file.read_attribute_string(group, "format") != kFormat)
    fail("no saved correlator there");
  if (file.read_attribute_int(group, "formatVersion") != kFormatVersion) fail("unknown format version");
  if (file.read_attribute_ints(group, "params") !=
      std::vector<std::int64_t>{p_.components, p_.points, p_.average, p_.max_lag, p_.block_length})
    fail("it was saved with other components, points, average, max_lag or block_length");
  if (file.read_attribute_doubles(group, "doubles") != std::vector<double>{p_.sample_interval, p_.block_scale})
    fail("it was saved with another sample interval or block scale");
  state_arrays(*this, [&](const char* name, auto& v) {
    using T = typename std::remove_reference_t<decltype(v)>::value_type;
    std::vector<T> r;
    if constexpr (std::is_same_v<T, double>)
      r = file.read_vector_double(group + "/" + name);
    else
      r = file.read_vector_int(group + "/" + name);
    if (r.size() != v.size()) fail(std::string(name) + " has the wrong length");
    v = std::move(r);
  });
  samples_ = file.read_attribute_int(group, "samples");
  blocks_ = file.read_attribute_int(group, "blocks");
}

}  // namespace fluctus::analysis
