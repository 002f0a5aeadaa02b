// Structure factors are independent of the decomposition: on 1, 2 and 4
// ranks and every process grid that divides the cells, the same global
// fields (normals keyed by global cell id, so the field does not depend on
// the decomposition; a cell variable and an x-face variable, with means)
// give the same S(k), standard errors and shell averages as a serial
// accumulator of the whole grid on each rank, to 1e-12 relative. Grids: 3D,
// 3D with a slab count FFTW cannot split evenly over 4 ranks (one rank gets
// no slab), 2D flat x–y (z inactive), 2D x–z (y inactive), 1D (gathered to
// rank 0). Also: a checkpoint saved on P ranks restores bitwise into a serial
// accumulator and back; write() writes the canonical order; the dynamic
// structure factor's amplitudes agree with the serial ones.
#include <fftw3.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "fluctus/analysis/dynamic_structure_factor.hpp"
#include "fluctus/analysis/structure_factor.hpp"
#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fs = std::filesystem;
using namespace fluctus;
using namespace fluctus::analysis;
using core::Centering;
using core::Comm;
using core::Decomposition;
using core::Field;
using core::Grid;
using core::Rng;
using core::RngPurpose;

namespace {

constexpr std::array<bool, 3> kPeriodic{true, true, true};
constexpr int kSnapshots = 6;

Comm self() { return Comm(MPI_COMM_SELF); }

// N(0, 1) (+ offset) in the owned values of component c, keyed by global cell id.
void fill(Field& f, int c, const Grid& g, std::uint32_t step, std::uint32_t stage, double offset) {
  const Rng rng(77);
  const auto& b = f.layout().box;
  for (int k = 0; k < b.n[2]; ++k)
    for (int j = 0; j < b.n[1]; ++j) {
      double* row = &f(c, 0, j, k);
      rng.fill_normal(RngPurpose::kTest, static_cast<std::uint64_t>(g.cell_id(b.lo[0], b.lo[1] + j, b.lo[2] + k)),
                      static_cast<std::size_t>(b.n[0]), 1, step, stage, row, 1);
      for (int i = 0; i < b.n[0]; ++i) row[i] += offset;
    }
}

StructureFactorParams params() { return {.pairs = {{"a", "a"}, {"a", "b"}, {"b", "b"}}, .batch_size = 2}; }

// Accumulates kSnapshots snapshots of the two variables on `dec`.
void run(StructureFactor& sf, const Decomposition& dec, int first, int last) {
  Field a = dec.make_field({"a"}, 1);
  Field b = dec.make_field({"b"}, 1, Centering::face(0));
  for (int s = first; s < last; ++s) {
    fill(a, 0, dec.grid(), static_cast<std::uint32_t>(s), 0, 5.0);
    fill(b, 0, dec.grid(), static_cast<std::uint32_t>(s), 1, -2.0);
    sf.add_snapshot({{"a", a, 0}, {"b", b, 0}});
  }
}

// Counts values of `got` that differ from `want` by more than tol × scale.
int compare(const StructureFactorEstimate& got, const StructureFactorEstimate& want, double tol) {
  int bad = 0;
  if (got.num_modes() != want.num_modes()) return 1000000;
  for (int p = 0; p < 3; ++p) {
    double scale = 0.0, se_scale = 0.0;
    for (std::size_t i = 0; i < want.num_modes(); ++i) {
      scale = std::max(scale, std::abs(want.mean(p, i)));
      se_scale = std::max(se_scale, want.standard_error(p, i));
    }
    for (std::size_t i = 0; i < want.num_modes(); ++i) {
      if (got.mode(i) != want.mode(i)) ++bad;
      if (std::abs(got.mean(p, i) - want.mean(p, i)) > tol * scale) ++bad;
      if (std::abs(got.standard_error(p, i) - want.standard_error(p, i)) > tol * se_scale) ++bad;
      if (std::abs(got.standard_error_imag(p, i) - want.standard_error_imag(p, i)) > tol * se_scale) ++bad;
    }
    for (std::size_t s = 0; s < want.shells().size(); ++s) {
      if (std::abs(got.shell_mean(p, s) - want.shell_mean(p, s)) > tol * scale) ++bad;
      if (std::abs(got.shell_standard_error(p, s) - want.shell_standard_error(p, s)) > tol * scale) ++bad;
    }
  }
  return bad;
}

// Every process grid for the world size that divides the cells (auto included).
std::vector<std::array<int, 3>> process_grids(const Grid& g, int P) {
  std::vector<std::array<int, 3>> out{{0, 0, 0}};
  for (int px = 1; px <= P; ++px)
    for (int py = 1; py <= P / px; ++py) {
      if (P % (px * py)) continue;
      const std::array<int, 3> p{px, py, P / (px * py)};
      bool ok = true;
      for (int d = 0; d < 3; ++d)
        if (g.cells(d) % p[d] != 0 || (p[d] > 1 && !g.active(d))) ok = false;
      if (ok) out.push_back(p);
    }
  return out;
}

class Decompositions : public testing::TestWithParam<std::array<int, 3>> {};

}  // namespace

TEST_P(Decompositions, GiveTheSerialStructureFactor) {
  const std::array<int, 3> cells = GetParam();
  const Grid g(cells, {cells[0] * 0.5, cells[1] * 0.5, cells[2] * 0.5});
  const Comm world = Comm::world();
  Decomposition serial_dec(g, self(), kPeriodic);
  StructureFactor serial(serial_dec, params());
  run(serial, serial_dec, 0, kSnapshots);
  EXPECT_FALSE(serial.uses_fftw_mpi());
  const StructureFactorEstimate want = serial.estimate();
  ASSERT_EQ(want.batches(), 3);
  const auto grids = process_grids(g, world.size());
  ASSERT_FALSE(grids.empty());
  for (const auto& ranks : grids) {
    Decomposition dec(g, world, kPeriodic, ranks);
    StructureFactor sf(dec, params());
    EXPECT_EQ(sf.uses_fftw_mpi(), world.size() > 1 && g.dimension() >= 2);
    run(sf, dec, 0, kSnapshots);
    const StructureFactorEstimate got = sf.estimate();
    EXPECT_EQ(compare(got, want, 1e-12), 0)
        << "ranks " << dec.ranks()[0] << " x " << dec.ranks()[1] << " x " << dec.ranks()[2];
    // The collective accessors find every mode on its owner.
    for (std::size_t i = 0; i < want.num_modes(); i += 7) {
      EXPECT_NEAR(sf.mean(1, want.mode(i)), want.mean(1, i).real(), 1e-12 * std::abs(want.mean(0, i)));
      EXPECT_NEAR(sf.mean_imag(1, want.mode(i)), want.mean(1, i).imag(), 1e-12 * std::abs(want.mean(0, i)));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Grids, Decompositions,
                         testing::Values(std::array<int, 3>{16, 8, 12}, std::array<int, 3>{8, 4, 6},
                                         std::array<int, 3>{16, 12, 1}, std::array<int, 3>{12, 1, 8},
                                         std::array<int, 3>{32, 1, 1}, std::array<int, 3>{1, 8, 4}));

// A checkpoint of a distributed accumulator restores bitwise into a serial
// one (any rank count reads it), and a serial checkpoint restores into the
// distributed one, which then continues to the uninterrupted result.
TEST(StructureFactorMpi, CheckpointAcrossRankCounts) {
  const Comm world = Comm::world();
  const Grid g({8, 8, 4}, {4.0, 4.0, 2.0});
  Decomposition dec(g, world, kPeriodic);
  Decomposition serial_dec(g, self(), kPeriodic);
  const fs::path dir = fs::path(FLUCTUS_BINARY_DIR) / "test_tmp" / ("sk_mpi_" + std::to_string(world.size()));
  if (world.is_root()) fs::create_directories(dir);
  world.barrier();
  const std::string dist_path = (dir / "dist.h5").string(), serial_path = (dir / "serial.h5").string();

  StructureFactor sf(dec, params());
  run(sf, dec, 0, 3);
  {
    auto file = io::H5File::create(dist_path, world);
    sf.save(file, "/sk");
    file.commit();
  }
  // Serial from the distributed file: same accumulators, so the same estimate.
  StructureFactor serial(serial_dec, params());
  {
    const auto file = io::H5File::open(dist_path, self());
    serial.restore(file, "/sk");
  }
  EXPECT_EQ(compare(serial.estimate(), sf.estimate(), 1e-14), 0);
  // Distributed from a serial file, then both continue.
  if (world.is_root()) {
    auto file = io::H5File::create(serial_path, self());
    serial.save(file, "/sk");
    file.commit();
  }
  world.barrier();
  StructureFactor restored(dec, params());
  {
    const auto file = io::H5File::open(serial_path, world);
    restored.restore(file, "/sk");
  }
  EXPECT_EQ(restored.snapshots(), 3);
  run(restored, dec, 3, kSnapshots);
  run(sf, dec, 3, kSnapshots);
  EXPECT_EQ(compare(restored.estimate(), sf.estimate(), 0.0), 0);  // same rank count: bitwise

  // write(): the gathered datasets are in canonical order, whatever the ranks.
  const std::string out = (dir / "out.h5").string();
  {
    auto file = io::H5File::create(out, world);
    sf.write(file, "/sk");
    file.commit();
  }
  const StructureFactorEstimate e = sf.estimate();
  const auto file = io::H5File::open(out, world);
  const auto mx = file.read_vector_int("/sk/mode_x"), mz = file.read_vector_int("/sk/mode_z");
  const auto re = file.read_vector_double("/sk/a,b/mean_re");
  ASSERT_EQ(re.size(), e.num_modes());
  int bad = 0;
  for (std::size_t i = 0; i < e.num_modes(); ++i)
    bad += mx[i] != e.mode(i)[0] || mz[i] != e.mode(i)[2] || re[i] != e.mean(1, i).real();
  EXPECT_EQ(bad, 0);
  world.barrier();
  if (world.is_root()) fs::remove_all(dir);
}

// Dynamic structure factor: amplitudes by direct sums agree with the serial
// ones to round-off on any decomposition, and so do the correlations.
TEST(StructureFactorMpi, DynamicIsDecompositionIndependent) {
  const Comm world = Comm::world();
  const Grid g({16, 8, 4}, {8.0, 4.0, 2.0});
  DynamicStructureFactorParams p;
  p.modes = {{1, 0, 0}, {-2, 3, 1}, {8, 4, 2}};
  p.pairs = {{"a", "a"}, {"a", "b"}};
  p.max_lag = 2;
  Decomposition serial_dec(g, self(), kPeriodic);
  DynamicStructureFactor serial(serial_dec, p);
  for (const auto& ranks : process_grids(g, world.size())) {
    Decomposition dec(g, world, kPeriodic, ranks);
    DynamicStructureFactor dsf(dec, p);
    Field a = dec.make_field({"a"}, 0), b = dec.make_field({"b"}, 0, Centering::face(1));
    Field sa = serial_dec.make_field({"a"}, 0), sb = serial_dec.make_field({"b"}, 0, Centering::face(1));
    DynamicStructureFactor ref(serial_dec, p);
    for (int s = 0; s < 4; ++s) {
      fill(a, 0, g, static_cast<std::uint32_t>(s), 0, 1.0);
      fill(b, 0, g, static_cast<std::uint32_t>(s), 1, 0.0);
      fill(sa, 0, g, static_cast<std::uint32_t>(s), 0, 1.0);
      fill(sb, 0, g, static_cast<std::uint32_t>(s), 1, 0.0);
      dsf.add_sample({{"a", a, 0}, {"b", b, 0}});
      ref.add_sample({{"a", sa, 0}, {"b", sb, 0}});
      for (int v = 0; v < 2; ++v)
        for (int m = 0; m < 3; ++m)
          EXPECT_NEAR(std::abs(dsf.amplitude(v, m) - ref.amplitude(v, m)), 0.0, 1e-12 * std::abs(ref.amplitude(v, m)));
    }
    for (int m = 0; m < 3; ++m)
      for (int lag = -2; lag <= 2; ++lag)
        EXPECT_NEAR(std::abs(dsf.correlation(1, m, lag) - ref.correlation(1, m, lag)), 0.0,
                    1e-12 * std::abs(ref.correlation(0, m, 0)));
  }
}

// Timing of one snapshot of a 64³ field (not run by CTest; run with
// --gtest_also_run_disabled_tests --gtest_filter=*Timing*).
TEST(StructureFactorMpi, DISABLED_Timing64) {
  const Comm world = Comm::world();
  const Grid g({64, 64, 64}, {64.0, 64.0, 64.0});
  Decomposition dec(g, world, kPeriodic);
  Field f = dec.make_field({"rho", "vx", "vy", "vz", "T"}, 1);
  for (int c = 0; c < 5; ++c) fill(f, c, g, 0, static_cast<std::uint32_t>(c), 1.0);
  const std::vector<ScalarVariable> vars{{"rho", f, 0}, {"vx", f, 1}, {"vy", f, 2}, {"vz", f, 3}, {"T", f, 4}};
  if (world.size() == 1) {
    // Reference: the bare serial r2c transform of the same size.
    double* in = fftw_alloc_real(64 * 64 * 64);
    fftw_complex* out = fftw_alloc_complex(64 * 64 * 33);
    for (unsigned flags : {unsigned(FFTW_ESTIMATE), unsigned(FFTW_MEASURE)}) {
      fftw_plan plan = fftw_plan_dft_r2c_3d(64, 64, 64, in, out, flags);
      for (int i = 0; i < 64 * 64 * 64; ++i) in[i] = std::sin(0.1 * i);
      const auto t0 = std::chrono::steady_clock::now();
      for (int s = 0; s < 20; ++s) fftw_execute(plan);
      const auto t1 = std::chrono::steady_clock::now();
      std::printf("bare fftw_execute r2c 64^3 (%s): %.2f ms\n", flags == FFTW_ESTIMATE ? "ESTIMATE" : "MEASURE ",
                  std::chrono::duration<double, std::milli>(t1 - t0).count() / 20);
      fftw_destroy_plan(plan);
    }
    fftw_free(in);
    fftw_free(out);
  }
  for (FftPlanning planning : {FftPlanning::kEstimate, FftPlanning::kMeasure})
    for (int full = 0; full < 2; ++full) {
      StructureFactorParams prm{.pairs = {{"rho", "rho"}}, .batch_size = 10, .planning = planning};
      if (full)
        prm.pairs = {{"rho", "rho"}, {"vx", "vx"}, {"vy", "vy"}, {"vz", "vz"}, {"T", "T"}, {"rho", "vx"}};
      world.barrier();
      auto t0 = std::chrono::steady_clock::now();
      StructureFactor sf(dec, prm);
      world.barrier();
      auto t1 = std::chrono::steady_clock::now();
      const int n = 20;
      for (int s = 0; s < n; ++s) sf.add_snapshot(vars);
      world.barrier();
      auto t2 = std::chrono::steady_clock::now();
      if (world.is_root())
        std::printf("64^3 on %d rank(s), %s, %zu variables / %zu pairs, batches of 10: plan %.1f ms, "
                    "%.2f ms per snapshot\n",
                    world.size(), planning == FftPlanning::kEstimate ? "ESTIMATE" : "MEASURE ",
                    sf.variables().size(), sf.pairs().size(),
                    std::chrono::duration<double, std::milli>(t1 - t0).count(),
                    std::chrono::duration<double, std::milli>(t2 - t1).count() / n);
    }
}
