/// \file dynamic_structure_factor.cpp
/// \brief Amplitudes of chosen modes by direct sums, on-the-fly time
/// correlations from a ring buffer, batch means, and the FFT to S(k, ω).
#include "fluctus/analysis/dynamic_structure_factor.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

namespace {

constexpr double kPi = 3.14159265358979323846264338327950288;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kWhere = "DynamicStructureFactor";
constexpr const char* kFormat = "fluctus-dynamic-structure-factor";
constexpr int kFormatVersion = 1;

using cplx = std::complex<double>;

std::size_t sz(std::int64_t v) { return static_cast<std::size_t>(v); }
std::size_t sz(int v) { return static_cast<std::size_t>(v); }

inline void welford(double x, double n, double& mean, double& m2) {
  const double d = x - mean;
  mean += d / n;
  m2 += d * (x - mean);
}
inline double welford_se(double m2, std::int64_t n) {
  return n >= 2 ? std::sqrt(m2 / static_cast<double>(n - 1) / static_cast<double>(n)) : kNaN;
}

// Complex vectors travel through H5File as interleaved (re, im) doubles.
std::vector<double> flatten(const std::vector<cplx>& v) {
  std::vector<double> out(2 * v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    out[2 * i] = v[i].real();
    out[2 * i + 1] = v[i].imag();
  }
  return out;
}
std::vector<cplx> unflatten(const std::vector<double>& v) {
  std::vector<cplx> out(v.size() / 2);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {v[2 * i], v[2 * i + 1]};
  return out;
}

}  // namespace

struct DynamicStructureFactor::Impl {
  core::Grid grid;
  core::Comm comm;
  int size = 1;
  core::Box box;
  std::vector<std::array<int, 3>> modes;
  std::vector<VariablePair> pairs;
  std::vector<std::string> variables;
  std::vector<std::array<std::size_t, 2>> pair_vars;
  int L = 0;
  double dt = 1.0;
  std::int64_t batch_size = 1;
  SpectralWindow window = SpectralWindow::kHann;
  bool keep_series = false;

  // Phase tables e^{−i2π m_d (g − s/2)/n_d}: per mode, stagger s and direction
  // d, one entry per local index along d.
  std::size_t table_stride = 0;  // box.n[0] + box.n[1] + box.n[2]
  std::vector<cplx> table;

  std::size_t nv = 0, nm = 0, nlag = 1;  // variables, modes, 2L + 1
  std::vector<double> means, reduce;
  std::vector<const ScalarVariable*> resolved;
  std::vector<cplx> hist;  // (L + 1) slots × variables × modes
  std::vector<cplx> sum, batch, batch_mean;
  std::vector<double> batch_m2;  // 2 per entry
  std::vector<std::int64_t> count, batch_count, batches_per_lag;  // per |lag|
  std::int64_t samples = 0, fill = 0, batches = 0;
  std::vector<cplx> series;  // samples × variables × modes

  fftw_complex* fin = nullptr;
  fftw_complex* fout = nullptr;
  fftw_plan plan = nullptr;

  Impl(const core::Decomposition& dec, DynamicStructureFactorParams params);
  ~Impl();
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  [[nodiscard]] std::size_t entry(std::size_t p, std::size_t m, int lag) const {
    return (p * nm + m) * nlag + sz(lag + L);
  }
  [[nodiscard]] const cplx* tab(std::size_t m, int s, int d) const {
    std::size_t off = 0;
    for (int e = 0; e < d; ++e) off += sz(box.n[e]);
    return table.data() + (m * 2 + sz(s)) * table_stride + off;
  }
  void check(int pair, int mode, int lag) const {
    if (pair < 0 || sz(pair) >= pairs.size() || mode < 0 || sz(mode) >= nm || lag < -L || lag > L)
      throw Error(ErrorKind::kRuntime, kWhere,
                  "no pair " + std::to_string(pair) + ", mode " + std::to_string(mode) + " or lag " +
                      std::to_string(lag));
  }
  void release() noexcept;
  void resolve(std::span<const ScalarVariable> views);
  void amplitudes(cplx* out);
  void correlate();
  void close_batch();
};

DynamicStructureFactor::Impl::Impl(const core::Decomposition& dec, DynamicStructureFactorParams params)
    : grid(dec.grid()), comm(dec.comm()), size(dec.size()), box(dec.local_box()), pairs(std::move(params.pairs)),
      L(params.max_lag), dt(params.sample_interval), window(params.window), keep_series(params.keep_series) {
  if (params.modes.empty()) throw Error(ErrorKind::kConfig, kWhere, "no modes to follow");
  if (pairs.empty()) throw Error(ErrorKind::kConfig, kWhere, "no pairs of variables to correlate");
  if (L < 0) throw Error(ErrorKind::kConfig, kWhere, "max_lag must be >= 0");
  if (!(dt > 0.0)) throw Error(ErrorKind::kConfig, kWhere, "sample_interval must be > 0");
  if (params.batch_size < 0 || params.expected_samples < 0)
    throw Error(ErrorKind::kConfig, kWhere, "batch_size and expected_samples must be >= 0");
  batch_size = params.batch_size > 0 ? params.batch_size : std::max<std::int64_t>(1, params.expected_samples / 20);
  for (std::array<int, 3> m : params.modes) {
    bool zero = true;
    for (int d = 0; d < 3; ++d) {
      const int n = grid.cells(d);
      if (!grid.active(d) && m[sz(d)] != 0)
        throw Error(ErrorKind::kConfig, kWhere,
                    std::string("mode numbers along the inactive direction ") + "xyz"[d] + " must be 0");
      const int i = ((m[sz(d)] % n) + n) % n;
      m[sz(d)] = i <= n / 2 ? i : i - n;
      if (m[sz(d)] != 0) zero = false;
    }
    if (zero) throw Error(ErrorKind::kConfig, kWhere, "k = 0 is excluded (it is the fluctuation of the mean)");
    modes.push_back(m);
  }
  for (const VariablePair& p : pairs) {
    std::array<std::size_t, 2> idx{0, 0};
    for (std::size_t s = 0; s < 2; ++s) {
      const std::string& name = s == 0 ? p.a : p.b;
      if (name.empty() || name.find_first_of(",/") != std::string::npos)
        throw Error(ErrorKind::kConfig, kWhere,
                    "variable name '" + name + "' must be non-empty and contain no ',' or '/'");
      auto it = std::find(variables.begin(), variables.end(), name);
      if (it == variables.end()) it = variables.insert(variables.end(), name);
      idx[s] = static_cast<std::size_t>(it - variables.begin());
    }
    pair_vars.push_back(idx);
  }
#if FLUCTUS_HAVE_MPI
  MPI_Comm dup = MPI_COMM_NULL;
  if (MPI_Comm_dup(dec.comm().native(), &dup) != MPI_SUCCESS)
    throw Error(ErrorKind::kRuntime, kWhere, "MPI_Comm_dup failed");
  comm = core::Comm(dup);
#endif
  nv = variables.size();
  nm = modes.size();
  nlag = sz(2 * L + 1);

  table_stride = sz(box.n[0]) + sz(box.n[1]) + sz(box.n[2]);
  table.resize(nm * 2 * table_stride);
  for (std::size_t m = 0; m < nm; ++m)
    for (int s = 0; s < 2; ++s) {
      cplx* t = table.data() + (m * 2 + sz(s)) * table_stride;
      for (int d = 0; d < 3; ++d)
        for (int j = 0; j < box.n[d]; ++j)
          *t++ = std::polar(1.0, -2.0 * kPi * modes[m][sz(d)] * (box.lo[d] + j - 0.5 * s) / grid.cells(d));
    }

  means.assign(nv, 0.0);
  reduce.assign(2 * nv * nm, 0.0);
  resolved.assign(nv, nullptr);
  hist.assign(sz(L + 1) * nv * nm, cplx{});
  sum.assign(pairs.size() * nm * nlag, cplx{});
  batch = sum;
  batch_mean = sum;
  batch_m2.assign(2 * sum.size(), 0.0);
  count.assign(sz(L + 1), 0);
  batch_count = count;
  batches_per_lag = count;

  fin = fftw_alloc_complex(nlag);
  fout = fftw_alloc_complex(nlag);
  // e^{+iωt}: FFTW's backward sign. ESTIMATE: a 2L+1 point plan is instant.
  if (fin && fout) plan = fftw_plan_dft_1d(static_cast<int>(nlag), fin, fout, FFTW_BACKWARD, FFTW_ESTIMATE);
  if (!plan) {
    release();
    throw Error(ErrorKind::kRuntime, kWhere, "cannot allocate the FFT buffers or make a plan");
  }
}

DynamicStructureFactor::Impl::~Impl() { release(); }

void DynamicStructureFactor::Impl::release() noexcept {
  if (plan) fftw_destroy_plan(plan);
  plan = nullptr;
  fftw_free(fin);
  fftw_free(fout);
  fin = fout = nullptr;
#if FLUCTUS_HAVE_MPI
  int finalised = 0;
  MPI_Finalized(&finalised);
  MPI_Comm c = comm.native();
  if (!finalised && c != MPI_COMM_NULL && c != MPI_COMM_WORLD) MPI_Comm_free(&c);
  comm = core::Comm(MPI_COMM_NULL);
#endif
}

void DynamicStructureFactor::Impl::resolve(std::span<const ScalarVariable> views) {
  for (std::size_t v = 0; v < nv; ++v) {
    const ScalarVariable* found = nullptr;
    for (const ScalarVariable& view : views)
      if (view.name == variables[v]) {
        found = &view;
        break;
      }
    if (!found) throw Error(ErrorKind::kRuntime, kWhere, "the sample has no variable '" + variables[v] + "'");
    if (!found->field || found->field->layout().box != box)
      throw Error(ErrorKind::kRuntime, kWhere,
                  "variable '" + variables[v] + "': its field is not on this rank's block of the decomposition");
    if (found->component < 0 || found->component >= found->field->num_components())
      throw Error(ErrorKind::kRuntime, kWhere,
                  "variable '" + variables[v] + "': no component " + std::to_string(found->component));
    for (int s : found->centering.stagger)
      if (s != 0 && s != 1)
        throw Error(ErrorKind::kRuntime, kWhere, "variable '" + variables[v] + "': stagger must be 0 or 1");
    resolved[v] = found;
  }
}

void DynamicStructureFactor::Impl::amplitudes(cplx* out) {
  // Means first (one reduction), so that the sums see only the fluctuations.
  for (std::size_t v = 0; v < nv; ++v) {
    const core::Field& f = *resolved[v]->field;
    const int c = resolved[v]->component;
    double s = 0.0;
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j) {
        const double* row = f.component(c) + f.index(0, j, k);
        for (int i = 0; i < box.n[0]; ++i) s += row[i];
      }
    means[v] = s;
  }
  if (size > 1) comm.sum_in_place(means);
  for (double& m : means) m /= static_cast<double>(grid.num_cells());

  // Σ_k e_z Σ_j e_y Σ_i e_x (U − mean): one complex multiply-add per cell and mode.
  std::fill(reduce.begin(), reduce.end(), 0.0);
  for (std::size_t v = 0; v < nv; ++v) {
    const core::Field& f = *resolved[v]->field;
    const int c = resolved[v]->component;
    const auto& st = resolved[v]->centering.stagger;
    const double mean = means[v];
    for (std::size_t m = 0; m < nm; ++m) {
      const cplx* ex = tab(m, st[0], 0);
      const cplx* ey = tab(m, st[1], 1);
      const cplx* ez = tab(m, st[2], 2);
      cplx total = 0.0;
      for (int k = 0; k < box.n[2]; ++k)
        for (int j = 0; j < box.n[1]; ++j) {
          const double* row = f.component(c) + f.index(0, j, k);
          double re = 0.0, im = 0.0;
          for (int i = 0; i < box.n[0]; ++i) {
            const double u = row[i] - mean;
            re += ex[i].real() * u;
            im += ex[i].imag() * u;
          }
          total += ez[k] * ey[j] * cplx(re, im);
        }
      reduce[2 * (v * nm + m)] = total.real();
      reduce[2 * (v * nm + m) + 1] = total.imag();
    }
  }
  if (size > 1) comm.sum_in_place(reduce);
  const double norm = grid.cell_volume() / std::sqrt(grid.volume());
  for (std::size_t e = 0; e < nv * nm; ++e) out[e] = norm * cplx(reduce[2 * e], reduce[2 * e + 1]);
}

void DynamicStructureFactor::Impl::correlate() {
  const std::int64_t t = samples;
  const std::size_t slots = sz(L + 1);
  const cplx* now = hist.data() + sz(t % static_cast<std::int64_t>(slots)) * nv * nm;
  const int max_tau = static_cast<int>(std::min<std::int64_t>(L, t));
  for (int tau = 0; tau <= max_tau; ++tau) {
    ++count[sz(tau)];
    ++batch_count[sz(tau)];
    const cplx* past = hist.data() + sz((t - tau) % static_cast<std::int64_t>(slots)) * nv * nm;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const std::size_t a = pair_vars[p][0], b = pair_vars[p][1];
      for (std::size_t m = 0; m < nm; ++m) {
        // C_ab(τ) pairs a now with b τ earlier; C_ab(−τ) a τ earlier with b now.
        const cplx pos = now[a * nm + m] * std::conj(past[b * nm + m]);
        sum[entry(p, m, tau)] += pos;
        batch[entry(p, m, tau)] += pos;
        if (tau > 0) {
          const cplx neg = past[a * nm + m] * std::conj(now[b * nm + m]);
          sum[entry(p, m, -tau)] += neg;
          batch[entry(p, m, -tau)] += neg;
        }
      }
    }
  }
}

void DynamicStructureFactor::Impl::close_batch() {
  for (int tau = 0; tau <= L; ++tau) {
    const std::int64_t n = batch_count[sz(tau)];
    if (n == 0) continue;
    const double nb = static_cast<double>(++batches_per_lag[sz(tau)]);
    for (std::size_t p = 0; p < pairs.size(); ++p)
      for (std::size_t m = 0; m < nm; ++m)
        for (int sign = 1; sign >= (tau > 0 ? -1 : 1); sign -= 2) {
          const int lag = sign * tau;
          const std::size_t e = entry(p, m, lag);
          const cplx x = batch[e] / static_cast<double>(n);
          double mr = batch_mean[e].real(), mi = batch_mean[e].imag();
          welford(x.real(), nb, mr, batch_m2[2 * e]);
          welford(x.imag(), nb, mi, batch_m2[2 * e + 1]);
          batch_mean[e] = {mr, mi};
          batch[e] = 0.0;
        }
    batch_count[sz(tau)] = 0;
  }
  ++batches;
  fill = 0;
}

// ------------------------------------------------------------- public --

DynamicStructureFactor::DynamicStructureFactor(const core::Decomposition& decomposition,
                                               DynamicStructureFactorParams params)
    : impl_(std::make_unique<Impl>(decomposition, std::move(params))) {}
DynamicStructureFactor::~DynamicStructureFactor() = default;
DynamicStructureFactor::DynamicStructureFactor(DynamicStructureFactor&&) noexcept = default;
DynamicStructureFactor& DynamicStructureFactor::operator=(DynamicStructureFactor&&) noexcept = default;

void DynamicStructureFactor::add_sample(std::span<const ScalarVariable> variables) {
  Impl& m = *impl_;
  m.resolve(variables);
  const std::size_t slot = sz(m.samples % (m.L + 1));
  cplx* now = m.hist.data() + slot * m.nv * m.nm;
  m.amplitudes(now);
  if (m.keep_series) m.series.insert(m.series.end(), now, now + m.nv * m.nm);
  m.correlate();
  ++m.samples;
  if (++m.fill == m.batch_size) m.close_batch();
}

const std::vector<std::array<int, 3>>& DynamicStructureFactor::modes() const { return impl_->modes; }
std::array<double, 3> DynamicStructureFactor::wavevector(int mode) const {
  impl_->check(0, mode, 0);
  std::array<double, 3> k{0, 0, 0};
  for (int d = 0; d < 3; ++d) k[sz(d)] = 2.0 * kPi * impl_->modes[sz(mode)][sz(d)] / impl_->grid.length(d);
  return k;
}
const std::vector<VariablePair>& DynamicStructureFactor::pairs() const { return impl_->pairs; }
const std::vector<std::string>& DynamicStructureFactor::variables() const { return impl_->variables; }
int DynamicStructureFactor::pair_index(std::string_view a, std::string_view b) const {
  for (std::size_t p = 0; p < impl_->pairs.size(); ++p)
    if (impl_->pairs[p].a == a && impl_->pairs[p].b == b) return static_cast<int>(p);
  throw Error(ErrorKind::kRuntime, kWhere, "pair (" + std::string(a) + ", " + std::string(b) + ") is not recorded");
}
int DynamicStructureFactor::max_lag() const { return impl_->L; }
double DynamicStructureFactor::sample_interval() const { return impl_->dt; }
std::int64_t DynamicStructureFactor::samples() const { return impl_->samples; }
std::int64_t DynamicStructureFactor::batch_size() const { return impl_->batch_size; }
std::int64_t DynamicStructureFactor::batches() const { return impl_->batches; }

std::complex<double> DynamicStructureFactor::amplitude(int variable, int mode) const {
  const Impl& m = *impl_;
  if (variable < 0 || sz(variable) >= m.nv || mode < 0 || sz(mode) >= m.nm)
    throw Error(ErrorKind::kRuntime, kWhere, "no variable " + std::to_string(variable) + " or mode " + std::to_string(mode));
  if (m.samples == 0) return {kNaN, kNaN};
  const std::size_t slot = sz((m.samples - 1) % (m.L + 1));
  return m.hist[(slot * m.nv + sz(variable)) * m.nm + sz(mode)];
}

std::vector<std::complex<double>> DynamicStructureFactor::series(int variable, int mode) const {
  const Impl& m = *impl_;
  if (!m.keep_series) throw Error(ErrorKind::kRuntime, kWhere, "the series is not kept (keep_series = false)");
  (void)amplitude(variable, mode);  // checks the indices
  std::vector<cplx> out(sz(m.samples));
  for (std::size_t t = 0; t < out.size(); ++t) out[t] = m.series[(t * m.nv + sz(variable)) * m.nm + sz(mode)];
  return out;
}

std::complex<double> DynamicStructureFactor::correlation(int pair, int mode, int lag) const {
  const Impl& m = *impl_;
  m.check(pair, mode, lag);
  const std::int64_t n = m.count[sz(std::abs(lag))];
  if (n == 0) return {kNaN, kNaN};
  return m.sum[m.entry(sz(pair), sz(mode), lag)] / static_cast<double>(n);
}

double DynamicStructureFactor::correlation_standard_error(int pair, int mode, int lag) const {
  const Impl& m = *impl_;
  m.check(pair, mode, lag);
  return welford_se(m.batch_m2[2 * m.entry(sz(pair), sz(mode), lag)], m.batches_per_lag[sz(std::abs(lag))]);
}

double DynamicStructureFactor::correlation_standard_error_imag(int pair, int mode, int lag) const {
  const Impl& m = *impl_;
  m.check(pair, mode, lag);
  return welford_se(m.batch_m2[2 * m.entry(sz(pair), sz(mode), lag) + 1], m.batches_per_lag[sz(std::abs(lag))]);
}

std::vector<double> DynamicStructureFactor::times() const {
  std::vector<double> t;
  for (int lag = -impl_->L; lag <= impl_->L; ++lag) t.push_back(lag * impl_->dt);
  return t;
}

std::vector<double> DynamicStructureFactor::frequencies() const {
  const Impl& m = *impl_;
  std::vector<double> w;
  for (int j = -m.L; j <= m.L; ++j) w.push_back(2.0 * kPi * j / (static_cast<double>(m.nlag) * m.dt));
  return w;
}

std::vector<std::complex<double>> DynamicStructureFactor::spectrum(int pair, int mode) const {
  Impl& m = *impl_;
  m.check(pair, mode, 0);
  const auto M = static_cast<int>(m.nlag);
  for (int lag = -m.L; lag <= m.L; ++lag) {
    const double w = m.window == SpectralWindow::kHann ? 0.5 * (1.0 + std::cos(kPi * lag / (m.L + 1))) : 1.0;
    const cplx c = w * correlation(pair, mode, lag);
    const int j = (lag + M) % M;
    m.fin[j][0] = c.real();
    m.fin[j][1] = c.imag();
  }
  fftw_execute(m.plan);
  std::vector<cplx> S(m.nlag);
  for (int j = -m.L; j <= m.L; ++j) {
    const int i = (j + M) % M;
    S[sz(j + m.L)] = m.dt * cplx(m.fout[i][0], m.fout[i][1]);
  }
  return S;
}

void DynamicStructureFactor::write(io::H5File& file, const std::string& group) const {
  const Impl& m = *impl_;
  file.create_group(group);
  file.write_attribute(group, "samples", m.samples);
  file.write_attribute(group, "batches", m.batches);
  file.write_attribute(group, "batch_size", m.batch_size);
  file.write_attribute(group, "max_lag", m.L);
  file.write_attribute(group, "sample_interval", m.dt);
  file.write_attribute(group, "cell_volume", m.grid.cell_volume());
  file.write_attribute(group, "volume", m.grid.volume());
  file.write_attribute(group, "window", m.window == SpectralWindow::kHann ? "hann" : "rectangular");
  std::vector<std::string> names;
  for (const VariablePair& p : m.pairs) names.push_back(p.name());
  file.write_attribute(group, "pairs", names);
  file.write_attribute(group, "variables", m.variables);
  file.write_attribute(group, "convention",
                       "C_ab(k,t) = <dU_a(k,t0+t) dU_b(k,t0)*>, dU(k) = (dV/sqrt(V)) sum_j (U_j - mean) "
                       "exp(-i k.x_j); S_ab(k,w) = dt sum_{t=-L..L} w(t) C_ab(k,t) exp(+i w t dt), "
                       "w_m = 2 pi m/((2L+1) dt); sum_m S dw/(2 pi) = C(k,0)");
  std::array<std::vector<std::int64_t>, 3> mode_col;
  std::array<std::vector<double>, 3> k_col;
  for (std::size_t i = 0; i < m.nm; ++i) {
    const std::array<double, 3> k = wavevector(static_cast<int>(i));
    for (std::size_t d = 0; d < 3; ++d) {
      mode_col[d].push_back(m.modes[i][d]);
      k_col[d].push_back(k[d]);
    }
  }
  const char* axes[3] = {"x", "y", "z"};
  for (std::size_t d = 0; d < 3; ++d) {
    file.write_vector(group + "/mode_" + axes[d], mode_col[d]);
    file.write_vector(group + "/k_" + axes[d], k_col[d]);
  }
  std::vector<std::int64_t> lags;
  for (int lag = -m.L; lag <= m.L; ++lag) lags.push_back(lag);
  file.write_vector(group + "/lag", lags);
  file.write_vector(group + "/time", times());
  file.write_vector(group + "/omega", frequencies());

  const std::vector<std::int64_t> shape{static_cast<std::int64_t>(m.nm), static_cast<std::int64_t>(m.nlag)};
  auto put = [&](const std::string& ds, const std::vector<double>& v, const std::vector<std::int64_t>& shp) {
    file.write_vector(ds, v);
    file.write_attribute(ds, "shape", shp);
  };
  for (std::size_t p = 0; p < m.pairs.size(); ++p) {
    std::array<std::vector<double>, 6> col;
    for (std::size_t i = 0; i < m.nm; ++i) {
      const std::vector<cplx> S = spectrum(static_cast<int>(p), static_cast<int>(i));
      for (int lag = -m.L; lag <= m.L; ++lag) {
        const cplx c = correlation(static_cast<int>(p), static_cast<int>(i), lag);
        col[0].push_back(c.real());
        col[1].push_back(c.imag());
        col[2].push_back(correlation_standard_error(static_cast<int>(p), static_cast<int>(i), lag));
        col[3].push_back(correlation_standard_error_imag(static_cast<int>(p), static_cast<int>(i), lag));
        col[4].push_back(S[sz(lag + m.L)].real());
        col[5].push_back(S[sz(lag + m.L)].imag());
      }
    }
    const std::string g = group + "/" + m.pairs[p].name();
    file.create_group(g);
    put(g + "/correlation_re", col[0], shape);
    put(g + "/correlation_im", col[1], shape);
    put(g + "/correlation_stderr_re", col[2], shape);
    put(g + "/correlation_stderr_im", col[3], shape);
    put(g + "/spectrum_re", col[4], shape);
    put(g + "/spectrum_im", col[5], shape);
  }
  if (m.keep_series) {
    file.create_group(group + "/series");
    const std::vector<std::int64_t> sshape{m.samples, static_cast<std::int64_t>(m.nm)};
    for (std::size_t v = 0; v < m.nv; ++v) {
      std::vector<double> re, im;
      for (std::int64_t t = 0; t < m.samples; ++t)
        for (std::size_t i = 0; i < m.nm; ++i) {
          const cplx z = m.series[(sz(t) * m.nv + v) * m.nm + i];
          re.push_back(z.real());
          im.push_back(z.imag());
        }
      put(group + "/series/" + m.variables[v] + "_re", re, sshape);
      put(group + "/series/" + m.variables[v] + "_im", im, sshape);
    }
  }
}

namespace {
std::vector<std::int64_t> flat_modes(const std::vector<std::array<int, 3>>& modes) {
  std::vector<std::int64_t> out;
  for (const auto& m : modes) out.insert(out.end(), {m[0], m[1], m[2]});
  return out;
}
}  // namespace

void DynamicStructureFactor::save(io::H5File& file, const std::string& group) const {
  const Impl& m = *impl_;
  file.create_group(group);
  file.write_attribute(group, "format", kFormat);
  file.write_attribute(group, "formatVersion", kFormatVersion);
  file.write_attribute(group, "cells", std::vector<std::int64_t>{m.grid.cells(0), m.grid.cells(1), m.grid.cells(2)});
  file.write_attribute(group, "modes", flat_modes(m.modes));
  write_pair_attributes(file, group, m.pairs);
  file.write_attribute(group, "max_lag", m.L);
  file.write_attribute(group, "batch_size", m.batch_size);
  file.write_attribute(group, "samples", m.samples);
  file.write_attribute(group, "batch_fill", m.fill);
  file.write_attribute(group, "batches", m.batches);
  file.write_attribute(group, "keep_series", m.keep_series ? 1 : 0);
  file.write_vector(group + "/history", flatten(m.hist));
  file.write_vector(group + "/sum", flatten(m.sum));
  file.write_vector(group + "/batch", flatten(m.batch));
  file.write_vector(group + "/batch_mean", flatten(m.batch_mean));
  file.write_vector(group + "/batch_m2", m.batch_m2);
  file.write_vector(group + "/count", m.count);
  file.write_vector(group + "/batch_count", m.batch_count);
  file.write_vector(group + "/batches_per_lag", m.batches_per_lag);
  if (m.keep_series) file.write_vector(group + "/series", flatten(m.series));
}

void DynamicStructureFactor::restore(const io::H5File& file, const std::string& group) {
  Impl& m = *impl_;
  auto fail = [&](const std::string& what) {
    throw Error(ErrorKind::kIo, file.path(), "cannot restore the dynamic structure factor " + group + ": " + what);
  };
  if (!file.exists(group) || !file.has_attribute(group, "format") ||
      file.read_attribute_string(group, "format") != kFormat)
    fail("no saved dynamic structure factor there");
  if (file.read_attribute_int(group, "formatVersion") != kFormatVersion) fail("unknown format version");
  if (file.read_attribute_ints(group, "cells") !=
      std::vector<std::int64_t>{m.grid.cells(0), m.grid.cells(1), m.grid.cells(2)})
    fail("it was saved on another grid");
  if (file.read_attribute_ints(group, "modes") != flat_modes(m.modes)) fail("it follows other modes");
  if (!same_pair_attributes(file, group, m.pairs))
    fail("it holds other pairs of variables");
  if (file.read_attribute_int(group, "max_lag") != m.L) fail("it has another max_lag");
  if (file.read_attribute_int(group, "batch_size") != m.batch_size) fail("it has another batch_size");
  if ((file.read_attribute_int(group, "keep_series") != 0) != m.keep_series) fail("keep_series differs");
  m.samples = file.read_attribute_int(group, "samples");
  m.fill = file.read_attribute_int(group, "batch_fill");
  m.batches = file.read_attribute_int(group, "batches");
  auto take = [&](std::vector<cplx>& dst, const std::string& name) {
    std::vector<cplx> v = unflatten(file.read_vector_double(group + "/" + name));
    if (v.size() != dst.size()) fail(name + " has the wrong length");
    dst = std::move(v);
  };
  take(m.hist, "history");
  take(m.sum, "sum");
  take(m.batch, "batch");
  take(m.batch_mean, "batch_mean");
  m.batch_m2 = file.read_vector_double(group + "/batch_m2");
  m.count = file.read_vector_int(group + "/count");
  m.batch_count = file.read_vector_int(group + "/batch_count");
  m.batches_per_lag = file.read_vector_int(group + "/batches_per_lag");
  if (m.batch_m2.size() != 2 * m.sum.size() || m.count.size() != sz(m.L + 1) ||
      m.batch_count.size() != sz(m.L + 1) || m.batches_per_lag.size() != sz(m.L + 1))
    fail("the accumulators have the wrong length");
  if (m.keep_series) {
    m.series = unflatten(file.read_vector_double(group + "/series"));
    if (m.series.size() != sz(m.samples) * m.nv * m.nm) fail("the series has the wrong length");
  }
}

}  // namespace fluctus::analysis
