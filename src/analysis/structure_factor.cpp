/// \file structure_factor.cpp
/// \brief Static structure factors by FFT: block → slab redistribution,
/// FFTW r2c transforms over the active directions, accumulators.
///
/// Design of the distributed transform.
///
/// The Decomposition splits the grid into equal blocks on any process grid;
/// FFTW's MPI interface wants slabs: contiguous ranges of the slowest
/// transform dimension S (the slowest ACTIVE direction: z in 3D, y in a flat
/// x–y problem), as fftw_mpi_local_size hands them out. Inactive directions
/// are dropped from the transform, so a flat problem is a true 2D FFT.
///
/// - Every x-row of a block lies in one slab: with two or more active
///   directions S is never x. One MPI_Alltoallv per snapshot moves every
///   variable at once; the send layout is [destination][variable][rows in
///   block order], so a block row is one contiguous copy (summed on the way
///   for the mean, which the receiver subtracts), and each row goes straight into
///   FFTW's padded real array (last dimension 2(n_F/2 + 1)) with a row table
///   made in the constructor. No index arithmetic per value, no allocation.
/// - fftw_mpi_plan_dft_r2c (non-transposed output) then does its own global
///   transposes. The output stays distributed like the input, along S, so
///   each rank's modes form one contiguous range of the canonical order:
///   write_gathered writes the canonical order directly, and a checkpoint can
///   be sliced by any rank count. FFTW_MPI_TRANSPOSED_OUT would save one of
///   the transposes but scatter each rank's modes over the canonical order.
/// - 1D problems (one active direction) are gathered to rank 0 and
///   transformed with serial FFTW: fftw3-mpi has no 1D r2c, its 1D c2c needs
///   a distribution of its own, and a 1D grid is small. This is the same
///   code path with a "slab" that is the whole grid on rank 0.
/// - On one rank the same tables run without MPI and serial FFTW plans the
///   same padded layout (fftw_plan_many_dft_r2c with inembed).
///
/// Plans are made once, in the constructor, with FFTW_ESTIMATE by default
/// (deterministic, see FftPlanning); each variable has its own output array
/// so that cross products need no second pass, and the plan is reused on
/// them through the new-array execute functions (all arrays come from
/// fftw_alloc, so they share FFTW's alignment).
#include "fluctus/analysis/structure_factor.hpp"

#include <fftw3.h>
#if FLUCTUS_HAVE_MPI
#include <fftw3-mpi.h>
#endif

#include <algorithm>
#include <climits>
#include <cmath>
#include <limits>
#include <mutex>

#include "fluctus/core/error.hpp"

namespace fluctus::analysis {

namespace {
std::array<std::vector<std::string>, 2> split_pairs(const std::vector<VariablePair>& pairs) {
  std::array<std::vector<std::string>, 2> ab;
  for (const VariablePair& p : pairs) {
    ab[0].push_back(p.a);
    ab[1].push_back(p.b);
  }
  return ab;
}
}  // namespace

void write_pair_attributes(io::H5File& file, const std::string& group, const std::vector<VariablePair>& pairs) {
  const auto ab = split_pairs(pairs);
  file.write_attribute(group, "pairs_a", ab[0]);
  file.write_attribute(group, "pairs_b", ab[1]);
}

bool same_pair_attributes(const io::H5File& file, const std::string& group, const std::vector<VariablePair>& pairs) {
  const auto ab = split_pairs(pairs);
  return file.read_attribute_strings(group, "pairs_a") == ab[0] && file.read_attribute_strings(group, "pairs_b") == ab[1];
}

namespace {

constexpr double kPi = 3.14159265358979323846264338327950288;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kWhere = "StructureFactor";
constexpr const char* kFormat = "fluctus-structure-factor";
constexpr int kFormatVersion = 1;

#if FLUCTUS_HAVE_MPI
void check_mpi(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(ErrorKind::kRuntime, kWhere, std::string(what) + " failed");
}
std::once_flag g_fftw_mpi_once;
#endif

std::size_t sz(std::int64_t v) { return static_cast<std::size_t>(v); }
std::size_t sz(int v) { return static_cast<std::size_t>(v); }

std::int64_t wrap(std::int64_t m, std::int64_t n) { return ((m % n) + n) % n; }
// Mode number of FFT index i along a full (not halved) dimension: (−n/2, n/2].
int signed_mode(std::int64_t i, std::int64_t n) { return static_cast<int>(i <= n / 2 ? i : i - n); }

// The transform geometry of a grid: the active directions, slowest first.
struct Geometry {
  int r = 0;
  std::array<int, 3> dir{0, 0, 0};
  std::array<std::int64_t, 3> n{1, 1, 1};  // real extents
  std::array<std::int64_t, 3> c{1, 1, 1};  // complex extents (last one halved)

  explicit Geometry(const std::array<int, 3>& cells) {
    for (int d = 2; d >= 0; --d)
      if (cells[sz(d)] > 1) dir[sz(r++)] = d;
    for (int t = 0; t < r; ++t) n[sz(t)] = c[sz(t)] = cells[sz(dir[sz(t)])];
    if (r > 0) c[sz(r - 1)] = n[sz(r - 1)] / 2 + 1;
  }
  [[nodiscard]] std::int64_t total() const { return c[0] * c[1] * c[2]; }
  // Modes per row of transform dimension 0.
  [[nodiscard]] std::int64_t row_modes() const { return c[1] * c[2]; }
  [[nodiscard]] int fast_dir() const { return dir[sz(r - 1)]; }

  // Natural mode numbers (m_x, m_y, m_z) of canonical index q.
  [[nodiscard]] std::array<int, 3> mode(std::int64_t q) const {
    std::array<int, 3> m{0, 0, 0};
    for (int t = 2; t >= 0; --t) {
      const std::int64_t i = q % c[sz(t)];
      q /= c[sz(t)];
      if (t < r) m[sz(dir[sz(t)])] = t == r - 1 ? static_cast<int>(i) : signed_mode(i, n[sz(t)]);
    }
    return m;
  }
  // Full-spectrum modes a stored mode stands for: 0 for k = 0; 1 on the planes
  // m_F = 0 and m_F = n_F/2 (whose partners −k are stored too); else 2.
  [[nodiscard]] int multiplicity(const std::array<int, 3>& m) const {
    if (m[0] == 0 && m[1] == 0 && m[2] == 0) return 0;
    const std::int64_t mF = m[sz(fast_dir())];
    return (mF == 0 || 2 * mF == n[sz(r - 1)]) ? 1 : 2;
  }
  // Canonical index of any mode; `conj` says S there is the conjugate of the
  // stored value. Throws for k = 0 and for a nonzero inactive mode number.
  [[nodiscard]] std::int64_t canonical(const std::array<int, 3>& mode, bool& conj) const {
    std::array<std::int64_t, 3> i{0, 0, 0};
    std::array<bool, 3> active{false, false, false};
    bool zero = true;
    for (int t = 0; t < r; ++t) {
      active[sz(dir[sz(t)])] = true;
      i[sz(t)] = wrap(mode[sz(dir[sz(t)])], n[sz(t)]);
      if (i[sz(t)] != 0) zero = false;
    }
    for (std::size_t d = 0; d < 3; ++d)
      if (!active[d] && mode[d] != 0)
        throw Error(ErrorKind::kRuntime, kWhere,
                    std::string("the mode number along the inactive direction ") + "xyz"[d] +
                        " must be 0, not " + std::to_string(mode[d]));
    if (zero) throw Error(ErrorKind::kRuntime, kWhere, "k = 0 is excluded from S(k)");
    const auto last = sz(r - 1);
    conj = 2 * i[last] > n[last];
    if (conj)
      for (int t = 0; t < r; ++t) i[sz(t)] = (n[sz(t)] - i[sz(t)]) % n[sz(t)];
    return (i[0] * c[1] + i[1]) * c[2] + i[2];
  }
};

void check_name(const std::string& name) {
  if (name.empty() || name.find_first_of(",/") != std::string::npos)
    throw Error(ErrorKind::kConfig, kWhere,
                "variable name '" + name + "' must be non-empty and contain no ',' or '/'");
}

std::vector<std::int64_t> as_i64(const std::array<int, 3>& a) { return {a[0], a[1], a[2]}; }

// One step of Welford's update of the mean and sum of squared deviations of
// batch means (numerically stable; the state is what a checkpoint stores).
inline void welford(double x, double inv_n, double& mean, double& m2) {
  const double d = x - mean;
  mean += d * inv_n;
  m2 += d * (x - mean);
}
inline double welford_se(double m2, std::int64_t n) {
  return n >= 2 ? std::sqrt(m2 / static_cast<double>(n - 1) / static_cast<double>(n)) : kNaN;
}

}  // namespace

// ------------------------------------------------------------- estimate --

int StructureFactorEstimate::pair_index(std::string_view a, std::string_view b) const {
  for (std::size_t p = 0; p < pairs_.size(); ++p)
    if (pairs_[p].a == a && pairs_[p].b == b) return static_cast<int>(p);
  throw Error(ErrorKind::kRuntime, kWhere,
              "pair (" + std::string(a) + ", " + std::string(b) + ") was not accumulated");
}

std::array<double, 3> StructureFactorEstimate::wavevector(std::size_t i) const {
  std::array<double, 3> k{0, 0, 0};
  for (std::size_t d = 0; d < 3; ++d) k[d] = 2.0 * kPi * modes_[i][d] / length_[d];
  return k;
}

std::pair<std::size_t, bool> StructureFactorEstimate::find(const std::array<int, 3>& mode) const {
  bool conj = false;
  const std::int64_t q = Geometry(cells_).canonical(mode, conj);
  return {sz(q - 1), conj};  // k = 0 (canonical index 0) is left out
}

double StructureFactorEstimate::mean(int pair, const std::array<int, 3>& mode) const {
  return mean(pair, find(mode).first).real();
}
double StructureFactorEstimate::mean_imag(int pair, const std::array<int, 3>& mode) const {
  const auto [i, conj] = find(mode);
  const double im = mean(pair, i).imag();
  return conj ? -im : im;
}
double StructureFactorEstimate::standard_error(int pair, const std::array<int, 3>& mode) const {
  return standard_error(pair, find(mode).first);
}
double StructureFactorEstimate::standard_error_imag(int pair, const std::array<int, 3>& mode) const {
  return standard_error_imag(pair, find(mode).first);
}

// ---------------------------------------------------------------- impl --

struct StructureFactor::Impl {
  // A received row: where it is in the receive buffer (variable 0), the
  // distance to the same row of the next variable, where it goes in the FFT
  // input, its length.
  struct Row {
    std::size_t src, var_stride, dst, len;
  };
  // Per local mode (re, im): `sum` of the completed batches (added once per
  // batch, so a snapshot touches only `batch`), the running batch, and
  // Welford's mean and squared deviations of the batch means.
  struct Accumulator {
    std::vector<double> sum, batch, batch_mean, batch_m2;
    std::vector<double> shell_mean, shell_m2;  // per shell
    [[nodiscard]] double total(std::size_t j) const { return sum[j] + batch[j]; }
  };

  core::Grid grid;
  core::Comm comm;
  int rank = 0, size = 1;
  core::Box box;
  std::vector<core::Box> boxes;  // every rank's block
  Geometry geo;
  std::vector<VariablePair> pairs;
  std::vector<std::string> variables;
  std::vector<std::array<std::size_t, 2>> pair_vars;
  std::int64_t batch_size = 1;
  unsigned flags = FFTW_ESTIMATE;

  bool mpi_fft = false;   // one fftw3-mpi plan over every rank
  bool runs_fft = false;  // this rank executes a plan
  std::vector<std::int64_t> slab_rows, slab_start;  // per rank, along transform dimension 0
  std::int64_t rows = 0, row0 = 0;
  std::size_t nmodes = 0;        // local stored modes (k = 0 included)
  std::int64_t mode_offset = 0;  // canonical index of the first local mode
  std::array<std::size_t, 3> in_stride{0, 0, 0};
  std::size_t alloc = 0;  // complex elements per FFT buffer
  double* in = nullptr;
  std::vector<fftw_complex*> out;
  fftw_plan plan = nullptr;

  // Redistribution (counts in doubles, every variable).
  std::vector<int> scount, sdispl, rcount, rdispl;
  std::vector<std::size_t> row_send, row_send_stride;  // per block row (k, j)
  std::vector<Row> unpack;
  std::vector<double> send, recv;

  std::vector<int> shell_of;     // per local mode; -1 for k = 0
  std::vector<double> weight;    // per local mode: multiplicity
  std::array<std::vector<std::complex<double>>, 8> phase;  // per stagger mask, made on first use
  std::vector<KShell> shells;

  std::vector<Accumulator> acc;
  std::int64_t snapshots = 0, batches = 0, fill = 0;

  std::vector<double> means, shell_scratch;
  std::vector<const ScalarVariable*> resolved;

  Impl(const core::Decomposition& dec, StructureFactorParams params);
  ~Impl();
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void release() noexcept;
  void setup_slabs();
  void setup_plan();
  void setup_exchange();
  void setup_modes();
  void resolve(std::span<const ScalarVariable> views);
  void exchange();
  void transform(std::size_t v);
  const std::vector<std::complex<double>>& phase_for(int mask);
  void accumulate();
  void close_batch();
  // Stored modes of rank p and the canonical index of its first: rows of
  // transform dimension 0, or, in 1D, the whole half spectrum on rank 0.
  [[nodiscard]] std::int64_t modes_of_rank(int p) const {
    const std::int64_t n = slab_rows[sz(p)];
    return geo.r == 1 ? (n > 0 ? geo.c[0] : 0) : n * geo.row_modes();
  }
  [[nodiscard]] std::int64_t offset_of_rank(int p) const {
    return geo.r == 1 || slab_rows[sz(p)] == 0 ? 0 : slab_start[sz(p)] * geo.row_modes();
  }
  [[nodiscard]] std::array<int, 3> local_mode(std::size_t q) const {
    return geo.mode(mode_offset + static_cast<std::int64_t>(q));
  }
  void check_pair(int pair) const;
  [[nodiscard]] bool owns_k0() const { return mode_offset == 0 && nmodes > 0; }
  [[nodiscard]] std::vector<double> read_local(const io::H5File& f, const std::string& ds) const;
};

StructureFactor::Impl::Impl(const core::Decomposition& dec, StructureFactorParams params)
    : grid(dec.grid()), comm(dec.comm()), rank(dec.rank()), size(dec.size()), box(dec.local_box()),
      geo(dec.grid().cells()), pairs(std::move(params.pairs)) {
  if (pairs.empty()) throw Error(ErrorKind::kConfig, kWhere, "no pairs of variables to accumulate");
  if (geo.r == 0)
    throw Error(ErrorKind::kConfig, kWhere, "the grid has no active direction (one cell), so no k != 0");
  for (const VariablePair& p : pairs) {
    std::array<std::size_t, 2> idx{0, 0};
    for (std::size_t s = 0; s < 2; ++s) {
      const std::string& name = s == 0 ? p.a : p.b;
      check_name(name);
      auto it = std::find(variables.begin(), variables.end(), name);
      if (it == variables.end()) it = variables.insert(variables.end(), name);
      idx[s] = static_cast<std::size_t>(it - variables.begin());
    }
    pair_vars.push_back(idx);
  }
  if (params.batch_size < 0 || params.expected_snapshots < 0)
    throw Error(ErrorKind::kConfig, kWhere, "batch_size and expected_snapshots must be >= 0");
  batch_size = params.batch_size > 0 ? params.batch_size
                                     : std::max<std::int64_t>(1, params.expected_snapshots / 20);
  flags = params.planning == FftPlanning::kMeasure ? FFTW_MEASURE : FFTW_ESTIMATE;
  for (int p = 0; p < size; ++p) boxes.push_back(dec.box_of(p));
#if FLUCTUS_HAVE_MPI
  // Our own communicator: the decomposition's may be freed before we are.
  MPI_Comm dup = MPI_COMM_NULL;
  check_mpi(MPI_Comm_dup(dec.comm().native(), &dup), "MPI_Comm_dup");
  comm = core::Comm(dup);
#endif

  try {
    setup_slabs();
    setup_plan();
    setup_exchange();
    setup_modes();
  } catch (...) {
    release();
    throw;
  }

  acc.resize(pairs.size());
  for (Accumulator& a : acc) {
    a.sum.assign(2 * nmodes, 0.0);
    a.batch.assign(2 * nmodes, 0.0);
    a.batch_mean.assign(2 * nmodes, 0.0);
    a.batch_m2.assign(2 * nmodes, 0.0);
    a.shell_mean.assign(shells.size(), 0.0);
    a.shell_m2.assign(shells.size(), 0.0);
  }
  means.assign(variables.size(), 0.0);
  shell_scratch.assign(pairs.size() * shells.size(), 0.0);
  resolved.assign(variables.size(), nullptr);
}

StructureFactor::Impl::~Impl() { release(); }

void StructureFactor::Impl::release() noexcept {
  if (plan) fftw_destroy_plan(plan);
  plan = nullptr;
  for (fftw_complex* o : out) fftw_free(o);
  out.clear();
  fftw_free(in);
  in = nullptr;
#if FLUCTUS_HAVE_MPI
  int finalised = 0;
  MPI_Finalized(&finalised);
  MPI_Comm c = comm.native();
  if (!finalised && c != MPI_COMM_NULL && c != MPI_COMM_WORLD) MPI_Comm_free(&c);
  comm = core::Comm(MPI_COMM_NULL);
#endif
}

void StructureFactor::Impl::setup_slabs() {
  slab_rows.assign(sz(size), 0);
  slab_start.assign(sz(size), geo.n[0]);
  mpi_fft = size > 1 && geo.r >= 2;
  std::array<std::ptrdiff_t, 3> cdims{1, 1, 1};
  for (int t = 0; t < geo.r; ++t) cdims[sz(t)] = geo.c[sz(t)];
#if FLUCTUS_HAVE_MPI
  if (mpi_fft) {
    std::call_once(g_fftw_mpi_once, [] { fftw_mpi_init(); });
    std::ptrdiff_t n0 = 0, s0 = 0;
    alloc = sz(static_cast<std::int64_t>(fftw_mpi_local_size(geo.r, cdims.data(), comm.native(), &n0, &s0)));
    const std::array<std::int64_t, 2> mine{n0, s0};
    std::vector<std::int64_t> all(2 * sz(size));
    check_mpi(MPI_Allgather(mine.data(), 2, MPI_INT64_T, all.data(), 2, MPI_INT64_T, comm.native()),
              "MPI_Allgather");
    for (std::size_t p = 0; p < sz(size); ++p) {
      slab_rows[p] = all[2 * p];
      slab_start[p] = all[2 * p + 1];
    }
  } else
#endif
  {
    // Serial FFTW on rank 0: the only rank, or a 1D grid gathered there.
    slab_rows[0] = geo.n[0];
    slab_start[0] = 0;
  }
  rows = slab_rows[sz(rank)];
  row0 = rows > 0 ? slab_start[sz(rank)] : 0;
  runs_fft = mpi_fft || rows > 0;
  nmodes = sz(modes_of_rank(rank));
  mode_offset = offset_of_rank(rank);
  if (!mpi_fft) alloc = nmodes;
}

void StructureFactor::Impl::setup_plan() {
  const int r = geo.r;
  // Real input in FFTW's padded layout: last dimension 2(n_F/2 + 1).
  in_stride[sz(r - 1)] = 1;
  if (r >= 2) in_stride[sz(r - 2)] = sz(2 * geo.c[sz(r - 1)]);
  if (r >= 3) in_stride[0] = sz(geo.n[1]) * in_stride[1];
  if (!runs_fft) return;
  alloc = std::max<std::size_t>(alloc, 1);
  in = fftw_alloc_real(2 * alloc);
  out.assign(variables.size(), nullptr);
  for (auto& o : out) o = fftw_alloc_complex(alloc);
  if (!in || std::any_of(out.begin(), out.end(), [](fftw_complex* o) { return o == nullptr; }))
    throw Error(ErrorKind::kRuntime, kWhere, "cannot allocate the FFT buffers");
#if FLUCTUS_HAVE_MPI
  if (mpi_fft) {
    std::array<std::ptrdiff_t, 3> ndims{1, 1, 1};
    for (int t = 0; t < r; ++t) ndims[sz(t)] = geo.n[sz(t)];
    plan = fftw_mpi_plan_dft_r2c(r, ndims.data(), in, out[0], comm.native(), flags);
  } else
#endif
  {
    std::array<int, 3> ndims{1, 1, 1}, inembed{1, 1, 1}, onembed{1, 1, 1};
    for (int t = 0; t < r; ++t) {
      ndims[sz(t)] = inembed[sz(t)] = static_cast<int>(geo.n[sz(t)]);
      onembed[sz(t)] = static_cast<int>(geo.c[sz(t)]);
    }
    inembed[sz(r - 1)] = static_cast<int>(2 * geo.c[sz(r - 1)]);
    plan = fftw_plan_many_dft_r2c(r, ndims.data(), 1, in, inembed.data(), 1, 0, out[0], onembed.data(), 1,
                                  0, flags);
  }
  if (!plan) throw Error(ErrorKind::kRuntime, kWhere, "FFTW could not make a plan");
  // FFTW_MEASURE scribbles on the arrays while planning; the padding of the
  // input is never written again, so give it defined values once.
  std::fill_n(in, 2 * alloc, 0.0);
}

void StructureFactor::Impl::setup_exchange() {
  const std::size_t nvar = variables.size();
  const int S = geo.dir[0];  // the slab direction
  auto owner = [&](std::int64_t s) {
    for (std::size_t p = 0; p < slab_rows.size(); ++p)
      if (s >= slab_start[p] && s < slab_start[p] + slab_rows[p]) return p;
    return std::size_t{0};  // not reached: the slabs cover [0, n_S)
  };
  // Global S-index of block row (j, k) of box b (a 1D grid is gathered to rank 0).
  auto row_s = [&](const core::Box& b, int j, int k) -> std::int64_t {
    if (geo.r == 1) return 0;
    return S == 2 ? b.lo[2] + k : b.lo[1] + j;
  };

  // Send side: this rank's block rows, block order (k slowest).
  const std::size_t nrows = sz(box.n[1]) * sz(box.n[2]);
  std::vector<std::size_t> per_dest(sz(size), 0);  // values per variable
  std::vector<std::size_t> row_dest(nrows);
  for (int k = 0; k < box.n[2]; ++k)
    for (int j = 0; j < box.n[1]; ++j) {
      const std::size_t q = owner(row_s(box, j, k));
      row_dest[sz(k) * sz(box.n[1]) + sz(j)] = q;
      per_dest[q] += sz(box.n[0]);
    }
  scount.assign(sz(size), 0);
  sdispl.assign(sz(size), 0);
  std::size_t total = 0;
  for (std::size_t q = 0; q < sz(size); ++q) {
    sdispl[q] = static_cast<int>(total);
    scount[q] = static_cast<int>(nvar * per_dest[q]);
    total += nvar * per_dest[q];
    if (total > sz(INT_MAX)) throw Error(ErrorKind::kRuntime, kWhere, "too many values per rank for MPI_Alltoallv");
  }
  send.assign(total, 0.0);
  row_send.resize(nrows);
  row_send_stride.resize(nrows);
  std::vector<std::size_t> filled(sz(size), 0);
  for (std::size_t rr = 0; rr < nrows; ++rr) {
    const std::size_t q = row_dest[rr];
    row_send[rr] = sz(sdispl[q]) + filled[q];
    row_send_stride[rr] = per_dest[q];
    filled[q] += sz(box.n[0]);
  }

  // Receive side: the rows of every block that fall in this rank's slab, in
  // that block's order, each with its place in the padded FFT input.
  rcount.assign(sz(size), 0);
  rdispl.assign(sz(size), 0);
  unpack.clear();
  std::size_t rtotal = 0;
  for (std::size_t p = 0; p < sz(size); ++p) {
    const core::Box& b = boxes[p];
    std::size_t from_p = 0;  // values per variable from p
    std::vector<Row> rows_p;
    for (int k = 0; k < b.n[2]; ++k)
      for (int j = 0; j < b.n[1]; ++j) {
        if (owner(row_s(b, j, k)) != sz(rank)) continue;
        const std::array<std::int64_t, 3> g{b.lo[0], b.lo[1] + j, b.lo[2] + k};
        std::size_t dst = 0;
        for (int t = 0; t < geo.r; ++t) {
          std::int64_t gt = g[sz(geo.dir[sz(t)])];
          if (t == 0) gt -= geo.r == 1 ? 0 : row0;
          dst += sz(gt) * in_stride[sz(t)];
        }
        rows_p.push_back(Row{from_p, 0, dst, sz(b.n[0])});
        from_p += sz(b.n[0]);
      }
    rdispl[p] = static_cast<int>(rtotal);
    rcount[p] = static_cast<int>(nvar * from_p);
    for (Row& row : rows_p) {
      row.src += rtotal;
      row.var_stride = from_p;
      unpack.push_back(row);
    }
    rtotal += nvar * from_p;
    if (rtotal > sz(INT_MAX)) throw Error(ErrorKind::kRuntime, kWhere, "too many values per rank for MPI_Alltoallv");
  }
  recv.assign(size > 1 ? rtotal : 0, 0.0);
}

void StructureFactor::Impl::setup_modes() {
  // Shell width: the smallest k spacing over the active directions.
  double dk = std::numeric_limits<double>::infinity(), kmax2 = 0.0;
  for (int t = 0; t < geo.r; ++t) {
    const double L = grid.length(geo.dir[sz(t)]);
    dk = std::min(dk, 2.0 * kPi / L);
    const double kt = 2.0 * kPi * static_cast<double>(geo.n[sz(t)] / 2) / L;
    kmax2 += kt * kt;
  }
  const auto nbins = sz(static_cast<std::int64_t>(std::lround(std::sqrt(kmax2) / dk)) + 2);
  std::vector<double> count_k(2 * nbins, 0.0);  // per bin: modes, Σ|k| (full spectrum)
  std::vector<int> bin(nmodes, 0);
  weight.assign(nmodes, 0.0);
  for (std::size_t q = 0; q < nmodes; ++q) {
    const std::array<int, 3> m = local_mode(q);
    double k2 = 0.0;
    for (std::size_t d = 0; d < 3; ++d) {
      const double kd = 2.0 * kPi * m[d] / grid.length(static_cast<int>(d));
      k2 += kd * kd;
    }
    const double k = std::sqrt(k2);
    bin[q] = static_cast<int>(std::lround(k / dk));
    weight[q] = geo.multiplicity(m);
    count_k[2 * sz(bin[q])] += weight[q];
    count_k[2 * sz(bin[q]) + 1] += weight[q] * k;
  }
  comm.sum_in_place(count_k);
  std::vector<int> bin_to_shell(nbins, -1);
  shells.clear();
  for (std::size_t b = 1; b < nbins; ++b) {
    if (count_k[2 * b] <= 0.0) continue;
    bin_to_shell[b] = static_cast<int>(shells.size());
    KShell s;
    s.bin = static_cast<int>(b);
    s.k_lo = (static_cast<double>(b) - 0.5) * dk;
    s.k_hi = (static_cast<double>(b) + 0.5) * dk;
    s.count = std::llround(count_k[2 * b]);
    s.k_mean = count_k[2 * b + 1] / count_k[2 * b];
    shells.push_back(s);
  }
  shell_of.assign(nmodes, -1);
  for (std::size_t q = 0; q < nmodes; ++q)
    if (weight[q] > 0) shell_of[q] = bin_to_shell[sz(bin[q])];
}

void StructureFactor::Impl::resolve(std::span<const ScalarVariable> views) {
  for (std::size_t v = 0; v < variables.size(); ++v) {
    const ScalarVariable* found = nullptr;
    for (const ScalarVariable& view : views)
      if (view.name == variables[v]) {
        found = &view;
        break;
      }
    if (!found)
      throw Error(ErrorKind::kRuntime, kWhere, "the snapshot has no variable '" + variables[v] + "'");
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

void StructureFactor::Impl::exchange() {
  // One pass over each field: pack every block row and sum it for the mean
  // (subtracted on unpacking, once the global means are known).
  for (std::size_t v = 0; v < variables.size(); ++v) {
    const core::Field& f = *resolved[v]->field;
    const int c = resolved[v]->component;
    double s = 0.0;
    std::size_t rr = 0;
    for (int k = 0; k < box.n[2]; ++k)
      for (int j = 0; j < box.n[1]; ++j, ++rr) {
        const double* row = f.component(c) + f.index(0, j, k);
        double* dst = send.data() + row_send[rr] + v * row_send_stride[rr];
        for (int i = 0; i < box.n[0]; ++i) {
          dst[i] = row[i];
          s += row[i];
        }
      }
    means[v] = s;
  }
  if (size > 1) comm.sum_in_place(means);
  for (double& m : means) m /= static_cast<double>(grid.num_cells());
#if FLUCTUS_HAVE_MPI
  if (size > 1)
    check_mpi(MPI_Alltoallv(send.data(), scount.data(), sdispl.data(), MPI_DOUBLE, recv.data(), rcount.data(),
                            rdispl.data(), MPI_DOUBLE, comm.native()),
              "MPI_Alltoallv");
#endif
}

const std::vector<std::complex<double>>& StructureFactor::Impl::phase_for(int mask) {
  std::vector<std::complex<double>>& ph = phase[sz(mask)];
  if (ph.size() == nmodes) return ph;
  // Values shifted by −Δx_d/2: e^{−ik(x − Δx/2)} = e^{−ikx} e^{+ik_dΔx_d/2}, k_dΔx_d = 2π m_d/n_d.
  ph.assign(nmodes, {1.0, 0.0});
  for (std::size_t q = 0; q < nmodes; ++q) {
    const std::array<int, 3> m = local_mode(q);
    double angle = 0.0;
    for (int d = 0; d < 3; ++d)
      if (mask & (1 << d)) angle += kPi * m[sz(d)] / grid.cells(d);
    ph[q] = std::polar(1.0, angle);
  }
  return ph;
}

void StructureFactor::Impl::transform(std::size_t v) {
  if (!runs_fft) return;
  const double* src = size > 1 ? recv.data() : send.data();
  const double mean = means[v];
  for (const Row& row : unpack) {
    const double* from = src + row.src + v * row.var_stride;
    double* to = in + row.dst;
    for (std::size_t i = 0; i < row.len; ++i) to[i] = from[i] - mean;
  }
#if FLUCTUS_HAVE_MPI
  if (mpi_fft)
    fftw_mpi_execute_dft_r2c(plan, in, out[v]);
  else
#endif
    fftw_execute_dft_r2c(plan, in, out[v]);
  const core::Centering& cen = resolved[v]->centering;
  const int mask = cen.stagger[0] | (cen.stagger[1] << 1) | (cen.stagger[2] << 2);
  fftw_complex* o = out[v];
  if (mask != 0) {
    const std::vector<std::complex<double>>& ph = phase_for(mask);
    for (std::size_t q = 0; q < nmodes; ++q) {
      const double re = o[q][0], im = o[q][1];
      o[q][0] = re * ph[q].real() - im * ph[q].imag();
      o[q][1] = re * ph[q].imag() + im * ph[q].real();
    }
  }
  if (owns_k0()) o[0][0] = o[0][1] = 0.0;  // k = 0 is excluded
}

void StructureFactor::Impl::accumulate() {
  // S_ab = (ΔV²/V) F_a F_b*, F the plain DFT sum (docs/theory.md §P2.5).
  const double norm = grid.cell_volume() * grid.cell_volume() / grid.volume();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const fftw_complex* a = out[pair_vars[p][0]];
    const fftw_complex* b = out[pair_vars[p][1]];
    double* batch = acc[p].batch.data();
    for (std::size_t q = 0; q < nmodes; ++q) {
      const double re = (a[q][0] * b[q][0] + a[q][1] * b[q][1]) * norm;
      const double im = (a[q][1] * b[q][0] - a[q][0] * b[q][1]) * norm;
      batch[2 * q] += re;
      batch[2 * q + 1] += im;
    }
  }
}

void StructureFactor::Impl::close_batch() {
  const double inv_nb = 1.0 / static_cast<double>(batches + 1);
  const double inv = 1.0 / static_cast<double>(batch_size);
  std::fill(shell_scratch.begin(), shell_scratch.end(), 0.0);
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    Accumulator& a = acc[p];
    double* shell = shell_scratch.data() + p * shells.size();
    for (std::size_t j = 0; j < 2 * nmodes; ++j) {
      const double x = a.batch[j] * inv;
      welford(x, inv_nb, a.batch_mean[j], a.batch_m2[j]);
      if (j % 2 == 0 && shell_of[j / 2] >= 0) shell[shell_of[j / 2]] += weight[j / 2] * x;
      a.sum[j] += a.batch[j];
      a.batch[j] = 0.0;
    }
  }
  comm.sum_in_place(shell_scratch);
  for (std::size_t p = 0; p < pairs.size(); ++p)
    for (std::size_t s = 0; s < shells.size(); ++s)
      welford(shell_scratch[p * shells.size() + s] / static_cast<double>(shells[s].count), inv_nb,
              acc[p].shell_mean[s], acc[p].shell_m2[s]);
  ++batches;
  fill = 0;
}

std::vector<double> StructureFactor::Impl::read_local(const io::H5File& f, const std::string& ds) const {
  // Same rank count and slabs: this rank's own part; otherwise slice the whole.
  const std::vector<std::int64_t> counts = f.gathered_counts(ds);
  bool same = counts.size() == sz(size);
  for (std::size_t p = 0; same && p < sz(size); ++p)
    same = counts[p] == 2 * modes_of_rank(static_cast<int>(p));
  if (same) return f.read_gathered(ds);
  const std::vector<double> all = f.read_vector_double(ds);
  if (static_cast<std::int64_t>(all.size()) != 2 * geo.total())
    throw Error(ErrorKind::kIo, f.path(), "dataset " + ds + " has the wrong length for this grid");
  const auto first = all.begin() + 2 * mode_offset;
  return std::vector<double>(first, first + static_cast<std::ptrdiff_t>(2 * nmodes));
}

// ----------------------------------------------------- StructureFactor --

StructureFactor::StructureFactor(const core::Decomposition& decomposition, StructureFactorParams params)
    : impl_(std::make_unique<Impl>(decomposition, std::move(params))) {}
StructureFactor::~StructureFactor() = default;
StructureFactor::StructureFactor(StructureFactor&&) noexcept = default;
StructureFactor& StructureFactor::operator=(StructureFactor&&) noexcept = default;

const std::vector<VariablePair>& StructureFactor::pairs() const { return impl_->pairs; }
const std::vector<std::string>& StructureFactor::variables() const { return impl_->variables; }
int StructureFactor::pair_index(std::string_view a, std::string_view b) const {
  for (std::size_t p = 0; p < impl_->pairs.size(); ++p)
    if (impl_->pairs[p].a == a && impl_->pairs[p].b == b) return static_cast<int>(p);
  throw Error(ErrorKind::kRuntime, kWhere,
              "pair (" + std::string(a) + ", " + std::string(b) + ") is not accumulated");
}
std::int64_t StructureFactor::snapshots() const { return impl_->snapshots; }
std::int64_t StructureFactor::batches() const { return impl_->batches; }
std::int64_t StructureFactor::batch_size() const { return impl_->batch_size; }
bool StructureFactor::uses_fftw_mpi() const { return impl_->mpi_fft; }

void StructureFactor::add_snapshot(std::span<const ScalarVariable> variables) {
  Impl& m = *impl_;
  m.resolve(variables);
  m.exchange();
  for (std::size_t v = 0; v < m.variables.size(); ++v) m.transform(v);
  if (m.runs_fft) m.accumulate();
  ++m.snapshots;
  if (++m.fill == m.batch_size) m.close_batch();
}

StructureFactorEstimate StructureFactor::estimate() const {
  const Impl& m = *impl_;
  StructureFactorEstimate e;
  e.cells_ = m.grid.cells();
  e.length_ = {m.grid.length(0), m.grid.length(1), m.grid.length(2)};
  e.pairs_ = m.pairs;
  e.snapshots_ = m.snapshots;
  e.batches_ = m.batches;
  e.batch_size_ = m.batch_size;
  const std::size_t np = m.pairs.size();
  const auto total = sz(m.geo.total());
  e.modes_.resize(total - 1);
  e.multiplicity_.resize(total - 1);
  for (std::size_t i = 0; i + 1 < total; ++i) {
    e.modes_[i] = m.geo.mode(static_cast<std::int64_t>(i + 1));
    e.multiplicity_[i] = m.geo.multiplicity(e.modes_[i]);
  }
  // Local records (k = 0 left out), then gathered in rank = canonical order.
  const std::size_t skip = m.owns_k0() ? 1 : 0;
  const double inv_n = m.snapshots > 0 ? 1.0 / static_cast<double>(m.snapshots) : kNaN;
  std::vector<double> local(4 * np * (m.nmodes - std::min(m.nmodes, skip)));
  std::vector<double> shell_sum(np * m.shells.size(), 0.0);
  for (std::size_t q = skip; q < m.nmodes; ++q)
    for (std::size_t p = 0; p < np; ++p) {
      const Impl::Accumulator& a = m.acc[p];
      double* rec = local.data() + 4 * ((q - skip) * np + p);
      rec[0] = a.total(2 * q) * inv_n;
      rec[1] = a.total(2 * q + 1) * inv_n;
      rec[2] = welford_se(a.batch_m2[2 * q], m.batches);
      rec[3] = welford_se(a.batch_m2[2 * q + 1], m.batches);
      if (m.shell_of[q] >= 0) shell_sum[p * m.shells.size() + sz(m.shell_of[q])] += m.weight[q] * rec[0];
    }
  if (m.size > 1) {
#if FLUCTUS_HAVE_MPI
    std::vector<int> counts(sz(m.size)), displs(sz(m.size));
    int offset = 0;
    for (std::size_t p = 0; p < sz(m.size); ++p) {
      const std::int64_t all = m.modes_of_rank(static_cast<int>(p));
      const std::int64_t n = all - (all > 0 && m.offset_of_rank(static_cast<int>(p)) == 0 ? 1 : 0);
      counts[p] = static_cast<int>(4 * static_cast<std::int64_t>(np) * n);
      displs[p] = offset;
      offset += counts[p];
    }
    e.values_.resize(sz(offset));
    check_mpi(MPI_Allgatherv(local.data(), static_cast<int>(local.size()), MPI_DOUBLE, e.values_.data(),
                             counts.data(), displs.data(), MPI_DOUBLE, m.comm.native()),
              "MPI_Allgatherv");
#endif
  } else {
    e.values_ = std::move(local);
  }
  m.comm.sum_in_place(shell_sum);
  e.shells_ = m.shells;
  e.shell_values_.resize(2 * np * m.shells.size());
  for (std::size_t p = 0; p < np; ++p)
    for (std::size_t s = 0; s < m.shells.size(); ++s) {
      e.shell_values_[2 * (p * m.shells.size() + s)] =
          shell_sum[p * m.shells.size() + s] / static_cast<double>(m.shells[s].count);
      e.shell_values_[2 * (p * m.shells.size() + s) + 1] = welford_se(m.acc[p].shell_m2[s], m.batches);
    }
  return e;
}

void StructureFactor::Impl::check_pair(int pair) const {
  if (pair < 0 || sz(pair) >= pairs.size())
    throw Error(ErrorKind::kRuntime, kWhere, "no pair with index " + std::to_string(pair));
}

double StructureFactor::mean(int pair, const std::array<int, 3>& mode) const {
  const Impl& m = *impl_;
  m.check_pair(pair);
  bool conj = false;
  const std::int64_t q = m.geo.canonical(mode, conj) - m.mode_offset;
  const bool mine = q >= 0 && q < static_cast<std::int64_t>(m.nmodes);
  const double v = mine ? m.acc[sz(pair)].total(2 * sz(q)) : 0.0;
  const double total = m.size > 1 ? m.comm.sum(v) : v;
  return m.snapshots > 0 ? total / static_cast<double>(m.snapshots) : kNaN;
}

double StructureFactor::mean_imag(int pair, const std::array<int, 3>& mode) const {
  const Impl& m = *impl_;
  m.check_pair(pair);
  bool conj = false;
  const std::int64_t q = m.geo.canonical(mode, conj) - m.mode_offset;
  const bool mine = q >= 0 && q < static_cast<std::int64_t>(m.nmodes);
  const double v = mine ? m.acc[sz(pair)].total(2 * sz(q) + 1) : 0.0;
  const double total = m.size > 1 ? m.comm.sum(v) : v;
  return m.snapshots > 0 ? (conj ? -total : total) / static_cast<double>(m.snapshots) : kNaN;
}

double StructureFactor::standard_error(int pair, const std::array<int, 3>& mode) const {
  const Impl& m = *impl_;
  m.check_pair(pair);
  bool conj = false;
  const std::int64_t q = m.geo.canonical(mode, conj) - m.mode_offset;
  const bool mine = q >= 0 && q < static_cast<std::int64_t>(m.nmodes);
  const double v = mine ? m.acc[sz(pair)].batch_m2[2 * sz(q)] : 0.0;
  return welford_se(m.size > 1 ? m.comm.sum(v) : v, m.batches);
}

void StructureFactor::write(io::H5File& file, const std::string& group) const {
  const Impl& m = *impl_;
  file.create_group(group);
  file.write_attribute(group, "snapshots", m.snapshots);
  file.write_attribute(group, "batches", m.batches);
  file.write_attribute(group, "batch_size", m.batch_size);
  file.write_attribute(group, "cell_volume", m.grid.cell_volume());
  file.write_attribute(group, "volume", m.grid.volume());
  file.write_attribute(group, "cells", as_i64(m.grid.cells()));
  file.write_attribute(group, "lengths", std::vector<double>{m.grid.length(0), m.grid.length(1), m.grid.length(2)});
  file.write_attribute(group, "dimension", m.grid.dimension());
  std::vector<std::string> names;
  for (const VariablePair& p : m.pairs) names.push_back(p.name());
  file.write_attribute(group, "pairs", names);
  write_pair_attributes(file, group, m.pairs);
  file.write_attribute(group, "convention",
                       "S_ab(k) = <dU_a(k) dU_b(k)*>, dU(k) = (dV/sqrt(V)) sum_j (U_j - mean) exp(-i k.x_j), "
                       "x_j the position of value j (staggered values at the low face); k_d = 2 pi m_d / L_d, "
                       "m_d in (-n_d/2, n_d/2], half spectrum m_F >= 0 along the fastest active direction F, "
                       "S(-k) = conj S(k); k = 0 left out; standard errors from batch means");

  // Per-mode columns, this rank's modes (canonical order across ranks).
  const std::size_t skip = m.owns_k0() ? 1 : 0;
  const std::size_t n = m.nmodes - std::min(m.nmodes, skip);
  std::array<std::vector<std::int64_t>, 3> mode_col;
  std::array<std::vector<double>, 3> k_col;
  std::vector<double> knorm;
  std::vector<std::int64_t> mult;
  for (auto& c : mode_col) c.reserve(n);
  for (auto& c : k_col) c.reserve(n);
  for (std::size_t q = skip; q < m.nmodes; ++q) {
    const std::array<int, 3> md = m.local_mode(q);
    double k2 = 0.0;
    for (std::size_t d = 0; d < 3; ++d) {
      const double kd = 2.0 * kPi * md[d] / m.grid.length(static_cast<int>(d));
      mode_col[d].push_back(md[d]);
      k_col[d].push_back(kd);
      k2 += kd * kd;
    }
    knorm.push_back(std::sqrt(k2));
    mult.push_back(static_cast<std::int64_t>(m.weight[q]));
  }
  const char* axes[3] = {"x", "y", "z"};
  for (std::size_t d = 0; d < 3; ++d) {
    file.write_gathered(group + "/mode_" + axes[d], mode_col[d]);
    file.write_gathered(group + "/k_" + axes[d], k_col[d]);
  }
  file.write_gathered(group + "/k", knorm);
  file.write_gathered(group + "/multiplicity", mult);

  const double inv_n = m.snapshots > 0 ? 1.0 / static_cast<double>(m.snapshots) : kNaN;
  std::vector<double> shell_sum(m.pairs.size() * m.shells.size(), 0.0);
  for (std::size_t p = 0; p < m.pairs.size(); ++p) {
    const Impl::Accumulator& a = m.acc[p];
    std::array<std::vector<double>, 4> col;
    for (auto& c : col) c.reserve(n);
    for (std::size_t q = skip; q < m.nmodes; ++q) {
      col[0].push_back(a.total(2 * q) * inv_n);
      col[1].push_back(a.total(2 * q + 1) * inv_n);
      col[2].push_back(welford_se(a.batch_m2[2 * q], m.batches));
      col[3].push_back(welford_se(a.batch_m2[2 * q + 1], m.batches));
      if (m.shell_of[q] >= 0) shell_sum[p * m.shells.size() + sz(m.shell_of[q])] += m.weight[q] * col[0].back();
    }
    const std::string g = group + "/" + m.pairs[p].name();
    file.create_group(g);
    file.write_attribute(g, "a", m.pairs[p].a);
    file.write_attribute(g, "b", m.pairs[p].b);
    file.write_gathered(g + "/mean_re", col[0]);
    file.write_gathered(g + "/mean_im", col[1]);
    file.write_gathered(g + "/stderr_re", col[2]);
    file.write_gathered(g + "/stderr_im", col[3]);
  }
  m.comm.sum_in_place(shell_sum);

  std::vector<std::int64_t> bin, count;
  std::vector<double> lo, hi, kmean;
  for (const KShell& s : m.shells) {
    bin.push_back(s.bin);
    count.push_back(s.count);
    lo.push_back(s.k_lo);
    hi.push_back(s.k_hi);
    kmean.push_back(s.k_mean);
  }
  file.write_vector(group + "/shell_bin", bin);
  file.write_vector(group + "/shell_count", count);
  file.write_vector(group + "/shell_k_lo", lo);
  file.write_vector(group + "/shell_k_hi", hi);
  file.write_vector(group + "/shell_k_mean", kmean);
  for (std::size_t p = 0; p < m.pairs.size(); ++p) {
    std::vector<double> mean(m.shells.size()), se(m.shells.size());
    for (std::size_t s = 0; s < m.shells.size(); ++s) {
      mean[s] = shell_sum[p * m.shells.size() + s] / static_cast<double>(m.shells[s].count);
      se[s] = welford_se(m.acc[p].shell_m2[s], m.batches);
    }
    const std::string g = group + "/" + m.pairs[p].name();
    file.write_vector(g + "/shell_mean", mean);
    file.write_vector(g + "/shell_stderr", se);
  }
}

void StructureFactor::save(io::H5File& file, const std::string& group) const {
  const Impl& m = *impl_;
  file.create_group(group);
  file.write_attribute(group, "format", kFormat);
  file.write_attribute(group, "formatVersion", kFormatVersion);
  file.write_attribute(group, "cells", as_i64(m.grid.cells()));
  write_pair_attributes(file, group, m.pairs);
  file.write_attribute(group, "snapshots", m.snapshots);
  file.write_attribute(group, "batches", m.batches);
  file.write_attribute(group, "batch_fill", m.fill);
  file.write_attribute(group, "batch_size", m.batch_size);
  for (std::size_t p = 0; p < m.pairs.size(); ++p) {
    const std::string g = group + "/pair_" + std::to_string(p);
    file.create_group(g);
    file.write_gathered(g + "/sum", m.acc[p].sum);
    file.write_gathered(g + "/batch", m.acc[p].batch);
    file.write_gathered(g + "/batch_mean", m.acc[p].batch_mean);
    file.write_gathered(g + "/batch_m2", m.acc[p].batch_m2);
    file.write_vector(g + "/shell_mean", m.acc[p].shell_mean);
    file.write_vector(g + "/shell_m2", m.acc[p].shell_m2);
  }
}

void StructureFactor::restore(const io::H5File& file, const std::string& group) {
  Impl& m = *impl_;
  auto fail = [&](const std::string& what) {
    throw Error(ErrorKind::kIo, file.path(), "cannot restore the structure factor " + group + ": " + what);
  };
  if (!file.exists(group) || !file.has_attribute(group, "format") ||
      file.read_attribute_string(group, "format") != kFormat)
    fail("no saved structure factor there");
  if (file.read_attribute_int(group, "formatVersion") != kFormatVersion) fail("unknown format version");
  if (file.read_attribute_ints(group, "cells") != as_i64(m.grid.cells())) fail("it was saved on another grid");
  if (!same_pair_attributes(file, group, m.pairs))
    fail("it holds other pairs of variables");
  if (file.read_attribute_int(group, "batch_size") != m.batch_size)
    fail("it was saved with batch_size " + std::to_string(file.read_attribute_int(group, "batch_size")) +
         ", this run uses " + std::to_string(m.batch_size));
  m.snapshots = file.read_attribute_int(group, "snapshots");
  m.batches = file.read_attribute_int(group, "batches");
  m.fill = file.read_attribute_int(group, "batch_fill");
  for (std::size_t p = 0; p < m.pairs.size(); ++p) {
    const std::string g = group + "/pair_" + std::to_string(p);
    m.acc[p].sum = m.read_local(file, g + "/sum");
    m.acc[p].batch = m.read_local(file, g + "/batch");
    m.acc[p].batch_mean = m.read_local(file, g + "/batch_mean");
    m.acc[p].batch_m2 = m.read_local(file, g + "/batch_m2");
    m.acc[p].shell_mean = file.read_vector_double(g + "/shell_mean");
    m.acc[p].shell_m2 = file.read_vector_double(g + "/shell_m2");
    if (m.acc[p].shell_mean.size() != m.shells.size() || m.acc[p].shell_m2.size() != m.shells.size())
      fail("the shell accumulators do not match this grid");
  }
}

}  // namespace fluctus::analysis
