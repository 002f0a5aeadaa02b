#include "fluctus/sim/structure_factor_probe.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/landau_placzek.hpp"
#include "fluctus/analysis/staggered_theory.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/sim/continuum.hpp"
#include "probe_support.hpp"

namespace fluctus::sim {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr const char* kSection = "structure_factor";
// Variable order of CollocatedTheory's primitive and conserved covariances.
constexpr const char* kPrimitive[5] = {"rho", "vx", "vy", "vz", "T"};
constexpr const char* kConserved[5] = {"rho", "jx", "jy", "jz", "E"};

int index_in(const char* const (&set)[5], const std::string& name) {
  for (int i = 0; i < 5; ++i)
    if (name == set[i]) return i;
  return -1;
}

std::vector<analysis::VariablePair> parse_pairs(const core::Config& c, const std::string& key) {
  std::vector<analysis::VariablePair> out;
  for (const std::string& s : c.get_strings(key)) {
    const auto parts = detail::split_list(s);
    if (parts.size() != 2 || parts[0].empty() || parts[1].empty())
      c.fail(key, "\"" + s + "\" is not a pair \"a,b\" of variable names (e.g. \"rho,T\")");
    out.push_back({parts[0], parts[1]});
  }
  if (out.empty()) c.fail(key, "needs at least one pair");
  return out;
}

std::vector<std::array<int, 3>> parse_modes(const core::Config& c, const std::string& key) {
  std::vector<std::array<int, 3>> out;
  for (const std::string& s : c.get_strings(key)) {
    const auto parts = detail::split_list(s);
    std::array<int, 3> m{};
    bool ok = parts.size() == 3;
    for (std::size_t d = 0; ok && d < 3; ++d) {
      std::size_t used = 0;
      try {
        m[d] = std::stoi(parts[d], &used);
      } catch (const std::exception&) {
        ok = false;
      }
      ok = ok && used == parts[d].size();
    }
    if (!ok) c.fail(key, "\"" + s + "\" is not three mode numbers \"mx,my,mz\" (e.g. \"1,0,0\")");
    out.push_back(m);
  }
  return out;
}

// The theory covariance entry of (a, b): from the primitive covariance if both
// are primitive variables, else from the conserved one if both are conserved.
// Which of the two a pair needs: 1 primitive, 2 conserved, 0 neither.
int family(const analysis::VariablePair& p) {
  if (index_in(kPrimitive, p.a) >= 0 && index_in(kPrimitive, p.b) >= 0) return 1;
  if (index_in(kConserved, p.a) >= 0 && index_in(kConserved, p.b) >= 0) return 2;
  return 0;
}

std::complex<double> entry(const analysis::Matrix5c& m, const char* const (&set)[5], const analysis::VariablePair& p) {
  return m(index_in(set, p.a), index_in(set, p.b));
}

// The probe's view of a scheme's exact theory (CollocatedTheory, StaggeredTheory).
struct TheoryModel {
  virtual ~TheoryModel() = default;
  [[nodiscard]] virtual analysis::ModeKind mode_kind(const analysis::Wavevector& k) const = 0;
  [[nodiscard]] virtual analysis::Matrix5c primitive_covariance(const analysis::Wavevector& k) const = 0;
  [[nodiscard]] virtual analysis::Matrix5c conserved_covariance(const analysis::Wavevector& k) const = 0;
  [[nodiscard]] virtual analysis::Matrix5c step_matrix(const analysis::Wavevector& k) const = 0;
  [[nodiscard]] virtual analysis::Matrix5c continuum_primitive_covariance() const = 0;
  [[nodiscard]] virtual analysis::Matrix5c continuum_conserved_covariance() const = 0;
};

template <class T>
struct TheoryModelOf final : TheoryModel {
  TheoryModelOf(const analysis::LinearizedGas& gas, const analysis::SchemeParams& p) : t(gas, p) {}
  analysis::ModeKind mode_kind(const analysis::Wavevector& k) const override { return t.mode_kind(k); }
  analysis::Matrix5c primitive_covariance(const analysis::Wavevector& k) const override {
    return t.primitive_covariance(k);
  }
  analysis::Matrix5c conserved_covariance(const analysis::Wavevector& k) const override {
    return t.conserved_covariance(k);
  }
  analysis::Matrix5c step_matrix(const analysis::Wavevector& k) const override { return t.step_matrix(k); }
  analysis::Matrix5c continuum_primitive_covariance() const override { return t.continuum_primitive_covariance(); }
  analysis::Matrix5c continuum_conserved_covariance() const override { return t.continuum_conserved_covariance(); }
  T t;
};

}  // namespace

/// The discrete theory of the run's scheme and its cached predictions.
struct StructureFactorProbe::Theory {
  std::string status;  // "collocated_rk3", "staggered_rk3", or why there is no theory
  analysis::LinearizedGas gas;
  std::unique_ptr<TheoryModel> model;
  std::vector<std::vector<double>> re, im;  // per static pair, per stored mode
  std::vector<std::vector<double>> shell;   // per static pair, per shell
  std::vector<double> continuum;            // per static pair
  std::int64_t modes = -1;                  // stored modes the static values are for
};

StructureFactorProbe::StructureFactorProbe(const ComponentContext& ctx, const StructureFactorProbeParams& params)
    : dec_(&ctx.decomposition),
      config_(&ctx.config),
      units_(&ctx.units),
      timers_(&ctx.timers),
      phase_(ctx.timers.phase("structure_factor")),
      source_(nullptr),
      params_(params) {
  const core::Config& c = ctx.config;
  if (ctx.components != nullptr)
    for (const auto& comp : *ctx.components)
      if (comp->name() == "continuum") source_ = comp.get();
  if (source_ == nullptr)
    c.fail("structure_factor.every",
           "[structure_factor] samples the continuum state: the deck needs a [continuum] section before it");
  std::vector<std::string> known;
  for (const OutputField& f : source_->output_fields()) known.push_back(f.name);
  auto check_names = [&](const std::vector<analysis::VariablePair>& pairs, const std::string& key) {
    for (const auto& p : pairs)
      for (const std::string& v : {p.a, p.b})
        if (std::find(known.begin(), known.end(), v) == known.end()) {
          std::string list;
          for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
          c.fail(key, "unknown variable \"" + v + "\" (the continuum has " + list + ")");
        }
  };
  check_names(params_.pairs, "structure_factor.pairs");
  check_names(params_.dynamic_pairs, "structure_factor.dynamic_pairs");
  if (!params_.dynamic_modes.empty() && params_.max_lag < 1)
    c.fail("structure_factor.max_lag", "must be at least 1 with dynamic_modes");

  const std::int64_t steps = c.get_int("run.steps");
  const std::int64_t first = params_.start >= 1 ? params_.start : params_.every;
  expected_snapshots_ = steps >= first ? (steps - first) / params_.every + 1 : 0;
  path_ = c.get_string("output.dir") + "/" + c.get_string("run.name") + "_structure_factor.h5";
  make_static(std::max<std::int64_t>(1, expected_snapshots_ / params_.batches));
}

StructureFactorProbe::~StructureFactorProbe() = default;

void StructureFactorProbe::make_static(std::int64_t batch_size) {
  analysis::StructureFactorParams sp;
  sp.pairs = params_.pairs;
  sp.batch_size = batch_size;
  static_ = std::make_unique<analysis::StructureFactor>(*dec_, sp);
}

void StructureFactorProbe::make_dynamic(double sample_interval, std::int64_t batch_size) {
  analysis::DynamicStructureFactorParams dp;
  dp.modes = params_.dynamic_modes;
  dp.pairs = params_.dynamic_pairs;
  dp.max_lag = params_.max_lag;
  dp.sample_interval = sample_interval;
  dp.batch_size = batch_size;
  dp.window = params_.window;
  try {
    dynamic_ = std::make_unique<analysis::DynamicStructureFactor>(*dec_, dp);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::kConfig) config_->fail("structure_factor.dynamic_modes", e.message());
    throw;
  }
}

ComponentType StructureFactorProbe::type() {
  using core::ValueType;
  ComponentType t;
  t.name = kSection;
  t.doc = "static and dynamic structure factors of the continuum state, with the exact discrete theory";
  t.declare = [](core::Schema& s) {
    s.section(kSection,
              "structure factors S_ab(k) (and S_ab(k, ω)) of the [continuum] state, written to "
              "<run.name>_structure_factor.h5 at every output with the exact discrete theory per mode; "
              "must come after [continuum]");
    s.add({.path = "structure_factor.every", .type = ValueType::kInt, .default_value = std::int64_t{10},
           .min = 1.0, .units = "steps", .doc = "steps between snapshots (sampled states: step n ≥ max(start, 1) with n − start a multiple of every)"});
    s.add({.path = "structure_factor.start", .type = ValueType::kInt, .default_value = std::int64_t{0},
           .min = 0.0, .units = "steps", .doc = "first step whose state is sampled (leave time to equilibrate)"});
    s.add({.path = "structure_factor.pairs", .type = ValueType::kStringArray,
           .default_value = std::vector<std::string>{"rho,rho", "vx,vx", "vy,vy", "vz,vz", "T,T"}, .units = "",
           .doc = "pairs \"a,b\" of S_ab = <dU_a dU_b*>; variables rho, jx, jy, jz, E, T, vx, vy, vz"});
    s.add({.path = "structure_factor.batches", .type = ValueType::kInt, .default_value = std::int64_t{20},
           .min = 2.0, .units = "1",
           .doc = "batches of the batch-means standard errors (batch = expected snapshots / batches, at least 1)"});
    s.add({.path = "structure_factor.dynamic_modes", .type = ValueType::kStringArray,
           .default_value = std::vector<std::string>{}, .units = "1",
           .doc = "modes \"mx,my,mz\" (k = 2π m/L) of the dynamic structure factor S(k, ω); empty: none"});
    s.add({.path = "structure_factor.dynamic_pairs", .type = ValueType::kStringArray,
           .default_value = std::vector<std::string>{"rho,rho"}, .units = "",
           .doc = "pairs of the dynamic structure factor"});
    s.add({.path = "structure_factor.max_lag", .type = ValueType::kInt, .default_value = std::int64_t{0},
           .min = 0.0, .max = 100000.0, .units = "snapshots",
           .doc = "longest lag L of S(k, t) (ω resolution 2π/((2L + 1) every dt)); ≥ 1 with dynamic_modes"});
    s.add({.path = "structure_factor.window", .type = ValueType::kString, .default_value = std::string("hann"),
           .choices = {"hann", "rectangular"}, .units = "", .doc = "lag window of the S(k, ω) estimate"});
  };
  t.make = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
    const core::Config& c = ctx.config;
    StructureFactorProbeParams p;
    p.every = c.get_int("structure_factor.every");
    p.start = c.get_int("structure_factor.start");
    p.batches = c.get_int("structure_factor.batches");
    p.pairs = parse_pairs(c, "structure_factor.pairs");
    p.dynamic_modes = parse_modes(c, "structure_factor.dynamic_modes");
    if (!p.dynamic_modes.empty()) p.dynamic_pairs = parse_pairs(c, "structure_factor.dynamic_pairs");
    p.max_lag = static_cast<int>(c.get_int("structure_factor.max_lag"));
    p.window = c.get_string("structure_factor.window") == "hann" ? analysis::SpectralWindow::kHann
                                                                  : analysis::SpectralWindow::kRectangular;
    return std::make_unique<StructureFactorProbe>(ctx, p);
  };
  return t;
}

bool StructureFactorProbe::samples_step(std::int64_t n) const {
  return n >= std::max<std::int64_t>(params_.start, 1) && (n - params_.start) % params_.every == 0;
}

std::vector<analysis::ScalarVariable> StructureFactorProbe::variables() const {
  // output_fields() recomputes the derived fields (T, v) from the state.
  fields_ = source_->output_fields();
  std::vector<analysis::ScalarVariable> vars;
  // A scheme that keeps the momenta on faces (staggered, docs/theory.md §4) is
  // measured where its unknowns sit: j_d and v_d = j_d/ρ_f on the low d-faces,
  // with the phase of the face (Centering::face(d)), not the cell average v̄.
  const auto* continuum = dynamic_cast<const Continuum*>(source_);
  const llns::Solver* solver = continuum != nullptr ? &continuum->solver() : nullptr;
  bool native = false;
  for (int d = 0; d < 3 && solver != nullptr; ++d)
    native = native || solver->centering(llns::kJx + d) != core::Centering::cell();
  const core::Field* v_native = native ? &continuum->native_velocities() : nullptr;
  static constexpr const char* kV[3] = {"vx", "vy", "vz"};
  static constexpr const char* kJ[3] = {"jx", "jy", "jz"};
  for (const OutputField& f : fields_) {
    int a = -1;
    bool is_v = false;
    for (int d = 0; d < 3 && native; ++d) {
      if (f.name == kV[d]) a = d, is_v = true;
      if (f.name == kJ[d]) a = d;
    }
    if (a < 0) {
      vars.emplace_back(f.name, *f.field, f.component);
    } else if (is_v) {
      vars.emplace_back(f.name, *v_native, a, solver->centering(llns::kJx + a));
    } else {
      vars.emplace_back(f.name, *f.field, f.component, solver->centering(llns::kJx + a));
    }
  }
  return vars;
}

void StructureFactorProbe::advance(std::int64_t step, double /*time*/, double dt) {
  dt_ = dt;
  if (!params_.dynamic_modes.empty() && !dynamic_)
    make_dynamic(double(params_.every) * dt, std::max<std::int64_t>(1, expected_snapshots_ / params_.batches));
  if (!samples_step(step + 1)) return;
  auto t = core::Timers::Scope(*timers_, phase_);
  const auto vars = variables();
  static_->add_snapshot(vars);
  if (dynamic_) dynamic_->add_sample(vars);
}

void StructureFactorProbe::observables(std::vector<std::pair<std::string, double>>& out) const {
  out.emplace_back("structure_factor.snapshots", double(static_->snapshots()));
}

void StructureFactorProbe::save(io::H5File& file, const std::string& group) const {
  file.create_group(group);
  file.write_attribute(group, "dt", dt_);
  file.write_attribute(group, "batch_size", static_->batch_size());
  static_->save(file, group + "/static");
  file.write_attribute(group, "has_dynamic", std::int64_t{dynamic_ ? 1 : 0});
  if (dynamic_) {
    file.write_attribute(group, "sample_interval", dynamic_->sample_interval());
    file.write_attribute(group, "dynamic_batch_size", dynamic_->batch_size());
    dynamic_->save(file, group + "/dynamic");
  }
}

void StructureFactorProbe::restore(const io::H5File& file, const std::string& group) {
  dt_ = file.read_attribute_double(group, "dt");
  // The batch size follows from run.steps, which a restart may change: keep the checkpoint's.
  const std::int64_t batch = file.read_attribute_int(group, "batch_size");
  if (batch != static_->batch_size()) make_static(batch);
  static_->restore(file, group + "/static");
  dynamic_.reset();
  if (file.read_attribute_int(group, "has_dynamic") != 0) {
    if (params_.dynamic_modes.empty())
      throw Error(ErrorKind::kIo, file.path(),
                  "the checkpoint has a dynamic structure factor, the deck has no structure_factor.dynamic_modes");
    make_dynamic(file.read_attribute_double(group, "sample_interval"),
                 file.read_attribute_int(group, "dynamic_batch_size"));
    dynamic_->restore(file, group + "/dynamic");
  }
  theory_.reset();
}

void StructureFactorProbe::write_theory(io::H5File& file) {
  const std::string g = "/structure_factor";
  const analysis::StructureFactorEstimate est = static_->estimate();
  if (!theory_) {
    theory_ = std::make_unique<Theory>();
    Theory& th = *theory_;
    auto* continuum = dynamic_cast<Continuum*>(source_);
    const core::Config& c = *config_;
    const auto v = c.get_double3("continuum.velocity");
    // Per scheme: the exact discrete theory of its linearisation (docs/theory.md §3, §4).
    const std::string scheme = continuum != nullptr ? continuum->solver().scheme() : std::string();
    if (continuum == nullptr)
      th.status = "none: the source is not the continuum solver";
    else if (scheme != "collocated" && scheme != "staggered")
      th.status = "none: no theory for the " + scheme + " scheme";
    else if (!continuum->solver().params().noise)
      th.status = "none: continuum.noise is off";
    else if (v[0] != 0 || v[1] != 0 || v[2] != 0)
      th.status = "none: continuum.velocity is not zero (the theory is about rest)";
    else if (!(dec_->periodic(0) && dec_->periodic(1) && dec_->periodic(2)))
      th.status = "none: the box is not periodic";
    else if (!(dt_ > 0))
      th.status = "none: no time step yet";
    else
      th.status = scheme + "_rk3";
    if (th.status == "collocated_rk3" || th.status == "staggered_rk3") {
      const llns::LlnsParams& lp = continuum->solver().params();
      th.gas.rho0 = c.get_double("continuum.density");
      th.gas.T0 = c.get_double("continuum.temperature");
      th.gas.mass = lp.gas.mass;
      th.gas.eta = lp.gas.eta(th.gas.T0);
      th.gas.kappa = lp.gas.kappa(th.gas.T0);
      th.gas.zeta = lp.gas.zeta;
      analysis::SchemeParams sp;
      const core::Grid& grid = dec_->grid();
      for (int d = 0; d < 3; ++d) {
        sp.dx[d] = grid.dx(d);
        sp.active[d] = grid.active(d);
      }
      sp.dt = dt_;
      sp.noise_scale = lp.noise_scale;
      const std::string w = c.get_string("continuum.rk3_weights");
      sp.weights = w == "donev"    ? analysis::RK3Weights::donev()
                   : w == "balboa" ? analysis::RK3Weights::balboa()
                                   : analysis::RK3Weights::single_noise();
      if (scheme == "staggered")
        th.model = std::make_unique<TheoryModelOf<analysis::StaggeredTheory>>(th.gas, sp);
      else
        th.model = std::make_unique<TheoryModelOf<analysis::CollocatedTheory>>(th.gas, sp);
    }
  }
  Theory& th = *theory_;
  file.write_attribute(g, "theory", th.status);
  if (!th.model) return;
  const auto& pairs = est.pairs();
  if (th.modes != static_cast<std::int64_t>(est.num_modes())) {
    const std::size_t n = est.num_modes();
    th.re.assign(pairs.size(), std::vector<double>(n, kNaN));
    th.im = th.re;
    bool need_prim = false, need_cons = false;
    for (const auto& p : pairs) {
      need_prim = need_prim || family(p) == 1;
      need_cons = need_cons || family(p) == 2;
    }
    for (std::size_t m = 0; m < n; ++m) {
      const auto k = est.wavevector(m);
      const analysis::ModeKind kind = th.model->mode_kind(k);
      if (kind != analysis::ModeKind::kStationary && kind != analysis::ModeKind::kFrozenDensity) continue;
      analysis::Matrix5c prim, cons;
      if (need_prim) prim = th.model->primitive_covariance(k);
      if (need_cons) cons = th.model->conserved_covariance(k);
      for (std::size_t p = 0; p < pairs.size(); ++p) {
        const int f = family(pairs[p]);
        if (f == 0) continue;
        const std::complex<double> s = f == 1 ? entry(prim, kPrimitive, pairs[p]) : entry(cons, kConserved, pairs[p]);
        th.re[p][m] = s.real();
        th.im[p][m] = s.imag();
      }
    }
    // Shell averages over the same modes as StructureFactor's (weights: multiplicity).
    th.shell.assign(pairs.size(), std::vector<double>(est.shells().size(), kNaN));
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      std::vector<double> sum(est.shells().size(), 0.0), weight(est.shells().size(), 0.0);
      for (std::size_t m = 0; m < n; ++m) {
        if (!std::isfinite(th.re[p][m])) continue;
        const auto k = est.wavevector(m);
        const double kn = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
        for (std::size_t s = 0; s < est.shells().size(); ++s)
          if (kn >= est.shells()[s].k_lo && kn < est.shells()[s].k_hi) {
            sum[s] += est.multiplicity(m) * th.re[p][m];
            weight[s] += est.multiplicity(m);
          }
      }
      for (std::size_t s = 0; s < sum.size(); ++s)
        if (weight[s] > 0) th.shell[p][s] = sum[s] / weight[s];
    }
    const analysis::Matrix5c cp = th.model->continuum_primitive_covariance();
    const analysis::Matrix5c cc = th.model->continuum_conserved_covariance();
    th.continuum.assign(pairs.size(), kNaN);
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const int f = family(pairs[p]);
      if (f != 0) th.continuum[p] = (f == 1 ? entry(cp, kPrimitive, pairs[p]) : entry(cc, kConserved, pairs[p])).real();
    }
    th.modes = static_cast<std::int64_t>(n);
  }
  file.write_attribute(g, "theory_rho0", th.gas.rho0);
  file.write_attribute(g, "theory_T0", th.gas.T0);
  file.write_attribute(g, "theory_mass", th.gas.mass);
  file.write_attribute(g, "theory_eta", th.gas.eta);
  file.write_attribute(g, "theory_kappa", th.gas.kappa);
  file.write_attribute(g, "theory_zeta", th.gas.zeta);
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const std::string pg = g + "/" + pairs[p].name();
    file.write_vector(pg + "/theory_re", th.re[p]);
    file.write_vector(pg + "/theory_im", th.im[p]);
    file.write_vector(pg + "/shell_theory", th.shell[p]);
    file.write_attribute(pg, "continuum", th.continuum[p]);
  }

  if (!dynamic_ || dynamic_->samples() == 0) return;
  // Dynamic: the expectation of the windowed estimator, S(ω_m) = τ Σ_t w(t) C(t) e^{iω_m tτ},
  // from the exact C(t) = (R^s)^t C (t ≥ 0) and C_ab(−t) = C_ba(t)* (conserved variables).
  const std::string dg = "/dynamic_structure_factor";
  const int L = dynamic_->max_lag();
  const double tau = dynamic_->sample_interval();
  const std::vector<double> omega = dynamic_->frequencies();
  const std::size_t nw = omega.size(), nm = dynamic_->modes().size();
  const auto& dpairs = dynamic_->pairs();
  std::vector<std::vector<double>> re(dpairs.size(), std::vector<double>(nm * nw, kNaN)), im = re;
  std::vector<double> lp(nm * nw, kNaN);
  for (std::size_t m = 0; m < nm; ++m) {
    const auto k = dynamic_->wavevector(static_cast<int>(m));
    const double kn = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
    for (std::size_t w = 0; w < nw; ++w) lp[m * nw + w] = analysis::landau_placzek_density(th.gas, kn, omega[w]);
    if (th.model->mode_kind(k) != analysis::ModeKind::kStationary) continue;
    analysis::Matrix5c Rs = analysis::Matrix5c::Identity();
    const analysis::Matrix5c R = th.model->step_matrix(k);
    for (std::int64_t s = 0; s < params_.every; ++s) Rs = R * Rs;
    std::vector<analysis::Matrix5c> C(static_cast<std::size_t>(L) + 1);
    C[0] = th.model->conserved_covariance(k);
    for (int t = 1; t <= L; ++t) C[t] = Rs * C[t - 1];
    for (std::size_t p = 0; p < dpairs.size(); ++p) {
      const int a = index_in(kConserved, dpairs[p].a), b = index_in(kConserved, dpairs[p].b);
      if (a < 0 || b < 0) continue;
      for (std::size_t w = 0; w < nw; ++w) {
        std::complex<double> s = 0.0;
        for (int t = -L; t <= L; ++t) {
          const double win = params_.window == analysis::SpectralWindow::kHann
                                 ? 0.5 * (1.0 + std::cos(kPi * t / (L + 1.0)))
                                 : 1.0;
          const std::complex<double> c = t >= 0 ? C[t](a, b) : std::conj(C[-t](b, a));
          s += win * c * std::polar(1.0, omega[w] * t * tau);
        }
        re[p][m * nw + w] = (tau * s).real();
        im[p][m * nw + w] = (tau * s).imag();
      }
    }
  }
  const std::vector<std::int64_t> shape{static_cast<std::int64_t>(nm), static_cast<std::int64_t>(nw)};
  for (std::size_t p = 0; p < dpairs.size(); ++p) {
    const std::string pg = dg + "/" + dpairs[p].name();
    file.write_vector(pg + "/theory_re", re[p]);
    file.write_vector(pg + "/theory_im", im[p]);
    file.write_attribute(pg + "/theory_re", "shape", shape);
    file.write_attribute(pg + "/theory_im", "shape", shape);
  }
  file.write_vector(dg + "/landau_placzek", lp);
  file.write_attribute(dg + "/landau_placzek", "shape", shape);
  file.write_attribute(dg, "theory", th.status);
}

std::vector<std::string> StructureFactorProbe::write_files(std::int64_t step, double time) {
  if (static_->snapshots() == 0) return {};
  io::H5File file = io::H5File::create(path_, dec_->comm());
  detail::write_run_attributes(file, *config_, *dec_, *units_);
  const std::string g = "/structure_factor";
  static_->write(file, g);
  file.write_attribute(g, "step", step);
  file.write_attribute(g, "time", time);
  file.write_attribute(g, "dt", dt_);
  file.write_attribute(g, "every", params_.every);
  file.write_attribute(g, "start", params_.start);
  if (dynamic_ && dynamic_->samples() > 0) dynamic_->write(file, "/dynamic_structure_factor");
  write_theory(file);
  file.commit();
  return {path_};
}

}  // namespace fluctus::sim
