// The io module on 1 and 2 ranks: a field written collectively by every rank
// reads back per rank (on the same or another decomposition), and the global
// dataset, read whole on rank 0 with plain HDF5, is the serial function of the
// global index; gathered per-rank data round-trips; XDMF names only datasets
// that exist with the stated dimensions; checkpoints, series and partial
// names behave the same on every rank.
#include <gtest/gtest.h>

#include "support/temp_dir.hpp"
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/io/checkpoint.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"
#include "fluctus/io/time_series.hpp"
#include "fluctus/io/xdmf.hpp"

namespace fs = std::filesystem;
using fluctus::Error;
using fluctus::core::Centering;
using fluctus::core::Comm;
using fluctus::core::Decomposition;
using fluctus::core::Field;
using fluctus::core::Grid;
using namespace fluctus::io;

namespace {

using SharedTempDir = fluctus::test::TempDir;


double f_of(int c, int i, int j, int k) { return 10000.0 * c + 100.0 * k + 10.0 * j + i + 0.125; }

void fill_owned(Field& f) {
  const auto& L = f.layout();
  f.fill(-999.0);  // ghosts: must never reach the file
  for (int c = 0; c < f.num_components(); ++c)
    for (int k = 0; k < L.owned_extent[2]; ++k)
      for (int j = 0; j < L.owned_extent[1]; ++j)
        for (int i = 0; i < L.owned_extent[0]; ++i)
          f(c, i, j, k) = f_of(c, L.box.lo[0] + i, L.box.lo[1] + j, L.box.lo[2] + k);
}

/// Number of owned values of `f` that differ from f_of (ghosts must stay `ghost_value`).
int count_mismatches(const Field& f, double ghost_value) {
  const auto& L = f.layout();
  int bad = 0;
  for (int c = 0; c < f.num_components(); ++c)
    for (int k = -L.ghost[2]; k < L.extent(2) - L.ghost[2]; ++k)
      for (int j = -L.ghost[1]; j < L.extent(1) - L.ghost[1]; ++j)
        for (int i = -L.ghost[0]; i < L.extent(0) - L.ghost[0]; ++i) {
          const bool owned = i >= 0 && i < L.owned_extent[0] && j >= 0 && j < L.owned_extent[1] &&
                             k >= 0 && k < L.owned_extent[2];
          const double want =
              owned ? f_of(c, L.box.lo[0] + i, L.box.lo[1] + j, L.box.lo[2] + k) : ghost_value;
          if (f(c, i, j, k) != want) ++bad;
        }
  return bad;
}

/// On rank 0: reads a whole dataset with a plain serial H5Dread and counts
/// values that differ from f_of(c, global index); checks the shape (z, y, x).
void check_whole_dataset_on_root(const std::string& path, const std::string& dataset, int c,
                                 std::array<int, 3> extent) {
  if (!Comm::world().is_root()) return;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t d = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
  ASSERT_GE(d, 0);
  const hid_t s = H5Dget_space(d);
  hsize_t dims[3] = {0, 0, 0};
  ASSERT_EQ(H5Sget_simple_extent_ndims(s), 3);
  H5Sget_simple_extent_dims(s, dims, nullptr);
  EXPECT_EQ(dims[0], hsize_t(extent[2]));
  EXPECT_EQ(dims[1], hsize_t(extent[1]));
  EXPECT_EQ(dims[2], hsize_t(extent[0]));
  std::vector<double> v(dims[0] * dims[1] * dims[2], -1.0);
  EXPECT_GE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  int bad = 0;
  for (int k = 0; k < extent[2]; ++k)
    for (int j = 0; j < extent[1]; ++j)
      for (int i = 0; i < extent[0]; ++i)
        if (v[static_cast<std::size_t>((k * extent[1] + j) * extent[0] + i)] != f_of(c, i, j, k)) ++bad;
  EXPECT_EQ(bad, 0) << dataset;
  H5Sclose(s);
  H5Dclose(d);
  H5Fclose(file);
}

}  // namespace

TEST(IoMpi, FieldsWrittenByEveryRankAreTheSerialFunction) {
  SharedTempDir dir;
  const Comm comm = Comm::world();
  const int n = comm.size();
  const std::string path = dir.file("fields.h5");
  // Split along x, which has walls: only the last rank owns the top x-face.
  const Grid grid({8, 6, 4}, {8.0, 6.0, 4.0});
  const Decomposition dec(grid, comm, {false, true, true}, {n, 1, 1});
  Field cell = dec.make_field({"rho", "T"}, 2);
  Field ux = dec.make_field({"ux"}, 1, Centering::face(0));
  Field uy = dec.make_field({"uy"}, 1, Centering::face(1));
  fill_owned(cell);
  fill_owned(ux);
  fill_owned(uy);
  EXPECT_EQ(ux.layout().owned_extent[0], 8 / n + (dec.rank() == n - 1 ? 1 : 0));
  {
    H5File h = H5File::create(path, comm);
    h.write_field("/cell/rho", cell, 0, dec);
    h.write_field("/cell/T", cell, 1, dec);
    h.write_field("/face/ux", ux, 0, dec);
    h.write_field("/face/uy", uy, 0, dec);
    comm.barrier();
    EXPECT_TRUE(fs::exists(partial_name(path)));
    EXPECT_FALSE(fs::exists(path));
    h.commit();
    EXPECT_TRUE(fs::exists(path));
    EXPECT_FALSE(fs::exists(partial_name(path)));
  }
  check_whole_dataset_on_root(path, "/cell/rho", 0, {8, 6, 4});
  check_whole_dataset_on_root(path, "/cell/T", 1, {8, 6, 4});
  check_whole_dataset_on_root(path, "/face/ux", 0, {9, 6, 4});
  check_whole_dataset_on_root(path, "/face/uy", 0, {8, 6, 4});  // y periodic: no extra face

  // Read back per rank on the writing decomposition.
  const H5File h = H5File::open(path, comm);
  Field cell2 = dec.make_field({"rho", "T"}, 2);
  Field ux2 = dec.make_field({"ux"}, 1, Centering::face(0));
  Field uy2 = dec.make_field({"uy"}, 1, Centering::face(1));
  cell2.fill(-5.0);
  ux2.fill(-5.0);
  uy2.fill(-5.0);
  h.read_field("/cell/rho", cell2, 0, dec);
  h.read_field("/cell/T", cell2, 1, dec);
  h.read_field("/face/ux", ux2, 0, dec);
  h.read_field("/face/uy", uy2, 0, dec);
  EXPECT_EQ(count_mismatches(cell2, -5.0), 0);
  EXPECT_EQ(count_mismatches(ux2, -5.0), 0);
  EXPECT_EQ(count_mismatches(uy2, -5.0), 0);

  // And on another decomposition (split along y instead): files do not depend on the rank layout.
  const Decomposition other(grid, comm, {false, true, true}, {1, n, 1});
  Field cell3 = other.make_field({"rho", "T"}, 1);
  Field ux3 = other.make_field({"ux"}, 1, Centering::face(0));
  cell3.fill(-5.0);
  ux3.fill(-5.0);
  h.read_field("/cell/rho", cell3, 0, other);
  h.read_field("/cell/T", cell3, 1, other);
  h.read_field("/face/ux", ux3, 0, other);
  EXPECT_EQ(count_mismatches(cell3, -5.0), 0);
  EXPECT_EQ(count_mismatches(ux3, -5.0), 0);
}

TEST(IoMpi, GatheredDataRoundTrips) {
  SharedTempDir dir;
  const Comm comm = Comm::world();
  const int r = comm.rank(), n = comm.size();
  const std::string path = dir.file("gathered.h5");
  // Rank r holds r == 1 ? nothing : r + 2 values (an empty rank takes part too).
  auto local_of = [](int rank) {
    std::vector<double> v;
    if (rank != 1)
      for (int i = 0; i < rank + 2; ++i) v.push_back(100.0 * rank + i);
    return v;
  };
  std::vector<double> everything;
  for (int q = 0; q < n; ++q) {
    const auto v = local_of(q);
    everything.insert(everything.end(), v.begin(), v.end());
  }
  {
    H5File h = H5File::create(path, comm);
    h.write_gathered("/particles/x", local_of(r));
    std::vector<std::int64_t> ids;
    for (double x : local_of(r)) ids.push_back(static_cast<std::int64_t>(x) * 7);
    h.write_gathered("/particles/id", ids);
    // Replicated data: rank 0's values are written.
    h.write_vector("/replicated", std::vector<double>(static_cast<std::size_t>(3), 1.0 + r));
    h.commit();
  }
  const H5File h = H5File::open(path, comm);
  EXPECT_EQ(h.read_gathered("/particles/x"), local_of(r));
  const auto ids = h.read_gathered_int("/particles/id");
  ASSERT_EQ(ids.size(), local_of(r).size());
  for (std::size_t i = 0; i < ids.size(); ++i)
    EXPECT_EQ(ids[i], static_cast<std::int64_t>(local_of(r)[i]) * 7);
  EXPECT_EQ(h.read_vector_double("/particles/x"), everything);  // whole, on every rank
  std::vector<std::int64_t> counts;
  for (int q = 0; q < n; ++q) counts.push_back(static_cast<std::int64_t>(local_of(q).size()));
  EXPECT_EQ(h.gathered_counts("/particles/x"), counts);
  EXPECT_EQ(h.read_vector_double("/replicated"), (std::vector<double>{1.0, 1.0, 1.0}));
}

TEST(IoMpi, XdmfNamesDatasetsThatExist) {
  SharedTempDir dir;
  const Comm comm = Comm::world();
  const int n = comm.size();
  const std::string path = field_file_path(dir.path(), "fluctus", 120);
  const Grid grid({8, 4, 1}, {4.0, 2.0, 0.5}, {1.0, -1.0, 0.0});
  const Decomposition dec(grid, comm, {false, true, true}, {n, 1, 1});
  Field f = dec.make_field({"rho", "e"}, 1);
  Field u = dec.make_field({"ux"}, 1, Centering::face(0));
  fill_owned(f);
  fill_owned(u);
  RunInfo info;
  info.deck = "[run]\nname = \"fluctus\"\n";
  info.seed = 7;
  {
    H5File h = H5File::create(path, comm);
    write_root_attributes(h, info);
    write_mesh(h, 120, 6.0, 0.05, "rho", f, 0, dec, fluctus::core::dimension::kMassDensity, 1.0);
    write_mesh(h, 120, 6.0, 0.05, "e", f, 1, dec, fluctus::core::dimension::kEnergyDensity, 1.0);
    write_mesh(h, 120, 6.0, 0.05, "ux", u, 0, dec, fluctus::core::dimension::kVelocity, 1.0);
    h.commit();
  }
  const std::string xmf = write_xdmf(path, comm);
  EXPECT_EQ(xmf, dir.file("fluctus_00000120.xmf"));
  std::ifstream in(xmf);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Dimensions=\"2 5 9\""), std::string::npos) << text;  // nodes z, y, x
  EXPECT_NE(text.find("<Time Value=\"6\"/>"), std::string::npos);
  EXPECT_NE(text.find("not cell-centred, not shown: /data/120/meshes/ux"), std::string::npos);

  const H5File h = H5File::open(path, comm);
  EXPECT_EQ(h.read_attribute_int("/", "ranks"), n);
  EXPECT_EQ(h.read_attribute_string("/", "deck"), info.deck);
  int named = 0;
  const std::string tag = "Format=\"HDF\">";
  for (std::size_t p = text.find(tag); p != std::string::npos; p = text.find(tag, p + 1)) {
    const std::size_t start = p + tag.size();
    const std::string ref = text.substr(start, text.find('<', start) - start);
    const std::string ds = ref.substr(ref.find(':') + 1);
    const std::size_t dpos = text.rfind("Dimensions=\"", p) + std::string("Dimensions=\"").size();
    const std::string dims = text.substr(dpos, text.find('"', dpos) - dpos);
    ASSERT_TRUE(h.exists(ds)) << ds;
    const auto s = h.shape(ds);
    ASSERT_EQ(s.size(), 3u);
    EXPECT_EQ(dims, std::to_string(s[0]) + " " + std::to_string(s[1]) + " " + std::to_string(s[2]));
    ++named;
  }
  EXPECT_EQ(named, 2);
  check_whole_dataset_on_root(path, mesh_path(120, "e"), 1, {8, 4, 1});
  check_whole_dataset_on_root(path, mesh_path(120, "ux"), 0, {9, 4, 1});
  Field back = dec.make_field({"rho", "e"}, 1);
  back.fill(-5.0);
  read_mesh(h, 120, "rho", back, 0, dec);
  read_mesh(h, 120, "e", back, 1, dec);
  EXPECT_EQ(count_mismatches(back, -5.0), 0);
}

TEST(IoMpi, CheckpointsSeriesAndRotationOnEveryRank) {
  SharedTempDir dir;
  const Comm comm = Comm::world();
  const int r = comm.rank(), n = comm.size();
  const Grid grid({4, 4, 2}, {1.0, 1.0, 1.0});
  const Decomposition dec(grid, comm, {true, true, true});
  Field f = dec.make_field({"a"}, 1);
  fill_owned(f);
  TimeSeries ts({"mass"});
  CheckpointRotation rot(dir.path(), 2, comm);
  for (std::int64_t step : {1, 2, 3}) {
    ts.add_row(step, 0.1 * double(step), std::vector<double>{double(step) * 2});
    CheckpointInfo info;
    info.step = step;
    info.time = 0.1 * double(step);
    info.dt = 0.1;
    info.seed = 5;
    CheckpointWriter w(dir.path(), info, RunInfo{}, comm);
    w.file().write_field(w.group("solver") + "/a", f, 0, dec);
    w.file().write_gathered(w.group("particles") + "/x", std::vector<double>(std::size_t(r + 1), double(r)));
    w.write_series(ts);
    rot.add(w.commit());
  }
  comm.barrier();
  EXPECT_FALSE(fs::exists(checkpoint_path(dir.path(), 1)));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 2)));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 3)));
  EXPECT_EQ(rot.files().size(), 2u);

  const CheckpointReader c = open_checkpoint(checkpoint_path(dir.path(), 3), comm);
  EXPECT_EQ(c.info().step, 3);
  EXPECT_EQ(c.info().ranks, n);
  EXPECT_EQ(c.read_series(), ts);
  EXPECT_EQ(c.file().read_gathered("/checkpoint/particles/x"), std::vector<double>(std::size_t(r + 1), double(r)));
  Field g = dec.make_field({"a"}, 1);
  g.fill(-5.0);
  c.file().read_field(c.group("solver") + "/a", g, 0, dec);
  EXPECT_EQ(count_mismatches(g, -5.0), 0);

  // The diagnostics file: rewritten whole, no partial file left.
  const std::string diag = dir.file("diagnostics.h5");
  write_diagnostics_file(diag, ts, RunInfo{}, comm);
  write_diagnostics_file(diag, ts, RunInfo{}, comm);
  EXPECT_FALSE(fs::exists(partial_name(diag)));
  EXPECT_EQ(TimeSeries::read(H5File::open(diag, comm), "/diagnostics"), ts);

  // Every rank sees the same errors.
  const std::string missing = dir.file("checkpoint_00000009.h5");
  try {
    (void)open_checkpoint(missing, comm);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), missing + ": cannot restart: checkpoint file does not exist");
  }
}

TEST(IoMpi, AbandonedFileIsRemovedOnEveryRank) {
  SharedTempDir dir;
  const Comm comm = Comm::world();
  const std::string path = dir.file("abandoned.h5");
  {
    H5File h = H5File::create(path, comm);
    h.create_group("/x");
  }
  comm.barrier();
  EXPECT_FALSE(fs::exists(partial_name(path)));
  EXPECT_FALSE(fs::exists(path));
}
