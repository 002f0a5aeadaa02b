// Unit tests of the io module on one rank: attributes of every type, field
// round trips (cell- and face-centred, with ghosts), the openPMD layout, time
// series, checkpoints and their rotation, the partial-name protocol and the
// error messages.
#include <gtest/gtest.h>

#include "support/temp_dir.hpp"
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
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
using fluctus::ErrorKind;
using fluctus::core::Centering;
using fluctus::core::Comm;
using fluctus::core::Decomposition;
using fluctus::core::Field;
using fluctus::core::Grid;
using namespace fluctus::io;

namespace {

using fluctus::test::TempDir;


/// The value every test field holds at global index (i, j, k), component c.
double f_of(int c, int i, int j, int k) { return 10000.0 * c + 100.0 * k + 10.0 * j + i + 0.25; }

/// Fills the owned values of every component with f_of(global index) and the
/// ghosts with a sentinel that must never reach the file.
void fill_owned(Field& f) {
  const auto& L = f.layout();
  f.fill(-999.0);
  for (int c = 0; c < f.num_components(); ++c)
    for (int k = 0; k < L.owned_extent[2]; ++k)
      for (int j = 0; j < L.owned_extent[1]; ++j)
        for (int i = 0; i < L.owned_extent[0]; ++i)
          f(c, i, j, k) = f_of(c, L.box.lo[0] + i, L.box.lo[1] + j, L.box.lo[2] + k);
}

/// Reads a whole 3-D dataset with plain HDF5, in (z, y, x) order.
std::vector<double> read_whole(const std::string& path, const std::string& dataset,
                               std::vector<hsize_t>& dims) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(file, 0);
  const hid_t d = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
  EXPECT_GE(d, 0);
  const hid_t s = H5Dget_space(d);
  dims.assign(3, 0);
  EXPECT_EQ(H5Sget_simple_extent_ndims(s), 3);
  H5Sget_simple_extent_dims(s, dims.data(), nullptr);
  std::vector<double> v(dims[0] * dims[1] * dims[2]);
  EXPECT_GE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  H5Sclose(s);
  H5Dclose(d);
  H5Fclose(file);
  return v;
}

std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kIo);
    return e.what();
  }
  return "(no error)";
}

}  // namespace

// ------------------------------------------------------------ partial names --

TEST(H5File, WritesUnderPartialNameUntilCommit) {
  TempDir dir;
  const std::string path = dir.file("a.h5");
  {
    H5File f = H5File::create(path, Comm::world());
    EXPECT_TRUE(fs::exists(partial_name(path)));
    EXPECT_FALSE(fs::exists(path));
    EXPECT_EQ(partial_name(path), path + ".part");
    f.create_group("/g");
    f.write_attribute("/g", "x", 1.5);
    f.commit();
    EXPECT_FALSE(fs::exists(partial_name(path)));
    EXPECT_TRUE(fs::exists(path));
    f.commit();  // a second commit does nothing
  }
  EXPECT_TRUE(fs::exists(path));  // destroying a committed file keeps it
  const H5File r = H5File::open(path, Comm::world());
  EXPECT_DOUBLE_EQ(r.read_attribute_double("/g", "x"), 1.5);
}

TEST(H5File, DestroyingAnUncommittedFileRemovesIt) {
  TempDir dir;
  const std::string path = dir.file("sub/b.h5");  // parent directory made on the way
  {
    H5File f = H5File::create(path, Comm::world());
    f.write_vector("/v", std::vector<double>{1, 2, 3});
    EXPECT_TRUE(fs::exists(partial_name(path)));
    H5File moved = std::move(f);  // ownership moves, the file stays open
    EXPECT_TRUE(fs::exists(partial_name(path)));
  }
  EXPECT_FALSE(fs::exists(partial_name(path)));
  EXPECT_FALSE(fs::exists(path));
}

TEST(H5File, RecreatingReplacesTheOldFileOnlyAtCommit) {
  TempDir dir;
  const std::string path = dir.file("c.h5");
  {
    H5File f = H5File::create(path, Comm::world());
    f.write_attribute("/", "version", 1);
    f.commit();
  }
  {
    H5File f = H5File::create(path, Comm::world());
    f.write_attribute("/", "version", 2);
    // The old complete file is still there while the new one is written.
    EXPECT_EQ(H5File::open(path, Comm::world()).read_attribute_int("/", "version"), 1);
    f.commit();
  }
  EXPECT_EQ(H5File::open(path, Comm::world()).read_attribute_int("/", "version"), 2);
}

// --------------------------------------------------------------- attributes --

TEST(H5File, AttributesOfEveryTypeRoundTrip) {
  TempDir dir;
  const std::string path = dir.file("attr.h5");
  const std::string deck = "[run]\nname = \"x\"\n# ünïcödé: ρ, η, χ\n" + std::string(100000, 'z');
  {
    H5File f = H5File::create(path, Comm::world());
    f.create_group("/a/b");
    f.write_vector("/a/data", std::vector<double>{1.0});
    f.write_attribute("/a/b", "double", -1.25e-300);
    f.write_attribute("/a/b", "int64", std::int64_t{-9007199254740993});
    f.write_attribute("/a/b", "int", 42);
    f.write_attribute("/a/b", "uint32", std::uint32_t{4294967295u});
    f.write_attribute("/a/b", "string", std::string("hello"));
    f.write_attribute("/a/b", "cstring", "literal");
    f.write_attribute("/a/b", "empty_string", std::string());
    f.write_attribute("/a/b", "deck", deck);  // large: beyond the 64 KiB object-header limit
    f.write_attribute("/a/b", "doubles", std::vector<double>{0.5, -2.0, 1e10});
    f.write_attribute("/a/b", "no_doubles", std::vector<double>{});
    f.write_attribute("/a/b", "ints", std::vector<std::int64_t>{3, -4, 5});
    f.write_attribute("/a/b", "strings", std::vector<std::string>{"z", "y", "x", ""});
    f.write_attribute("/a/data", "on_dataset", 7);
    f.write_attribute("/", "on_root", "root");
    // Rewriting replaces, with a different type too.
    f.write_attribute("/a/b", "replaced", 1.0);
    f.write_attribute("/a/b", "replaced", "now a string");
    // Readable before commit on the writing file.
    EXPECT_EQ(f.read_attribute_int("/a/b", "int"), 42);
    f.commit();
  }
  const H5File f = H5File::open(path, Comm::world());
  EXPECT_EQ(f.read_attribute_double("/a/b", "double"), -1.25e-300);
  EXPECT_EQ(f.read_attribute_int("/a/b", "int64"), std::int64_t{-9007199254740993});
  EXPECT_EQ(f.read_attribute_int("/a/b", "int"), 42);
  EXPECT_EQ(f.read_attribute_int("/a/b", "uint32"), 4294967295LL);
  EXPECT_EQ(f.read_attribute_double("/a/b", "int"), 42.0);  // integers read as doubles
  EXPECT_EQ(f.read_attribute_string("/a/b", "string"), "hello");
  EXPECT_EQ(f.read_attribute_string("/a/b", "cstring"), "literal");
  EXPECT_EQ(f.read_attribute_string("/a/b", "empty_string"), "");
  EXPECT_EQ(f.read_attribute_string("/a/b", "deck"), deck);
  EXPECT_EQ(f.read_attribute_doubles("/a/b", "doubles"), (std::vector<double>{0.5, -2.0, 1e10}));
  EXPECT_TRUE(f.read_attribute_doubles("/a/b", "no_doubles").empty());
  EXPECT_EQ(f.read_attribute_ints("/a/b", "ints"), (std::vector<std::int64_t>{3, -4, 5}));
  EXPECT_EQ(f.read_attribute_strings("/a/b", "strings"),
            (std::vector<std::string>{"z", "y", "x", ""}));
  EXPECT_EQ(f.read_attribute_strings("/a/b", "string"), (std::vector<std::string>{"hello"}));
  EXPECT_EQ(f.read_attribute_int("/a/data", "on_dataset"), 7);
  EXPECT_EQ(f.read_attribute_string("/", "on_root"), "root");
  EXPECT_EQ(f.read_attribute_string("/a/b", "replaced"), "now a string");
  EXPECT_TRUE(f.has_attribute("/a/b", "double"));
  EXPECT_FALSE(f.has_attribute("/a/b", "nope"));
  EXPECT_FALSE(f.has_attribute("/no/such", "double"));

  // Types on disk are the ones documented (h5py reads str for the strings).
  const hid_t a = H5Aopen_by_name(f.id(), "/a/b", "string", H5P_DEFAULT, H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  EXPECT_GT(H5Tis_variable_str(t), 0);
  EXPECT_EQ(H5Tget_cset(t), H5T_CSET_UTF8);
  H5Tclose(t);
  H5Aclose(a);
  const hid_t u = H5Aopen_by_name(f.id(), "/a/b", "uint32", H5P_DEFAULT, H5P_DEFAULT);
  const hid_t ut = H5Aget_type(u);
  EXPECT_GT(H5Tequal(ut, H5T_STD_U32LE), 0);
  H5Tclose(ut);
  H5Aclose(u);

  EXPECT_EQ(error_of([&] { (void)f.read_attribute_double("/a/b", "nope"); }),
            path + ": no attribute nope on /a/b");
  EXPECT_EQ(error_of([&] { (void)f.read_attribute_double("/a/b", "string"); }),
            path + ": attribute string on /a/b is not a number");
  EXPECT_EQ(error_of([&] { (void)f.read_attribute_int("/a/b", "double"); }),
            path + ": attribute double on /a/b is not an integer");
  EXPECT_EQ(error_of([&] { (void)f.read_attribute_string("/a/b", "int"); }),
            path + ": attribute int on /a/b is not a string");
  EXPECT_EQ(error_of([&] { (void)f.read_attribute_double("/a/b", "doubles"); }),
            path + ": attribute doubles on /a/b is not a single value");
}

TEST(H5File, ReadsFixedLengthStringsOfOtherWriters) {
  TempDir dir;
  const std::string path = dir.file("fixed.h5");
  {
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, 8);
    H5Tset_strpad(t, H5T_STR_NULLPAD);
    const hid_t s = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(file, "fixed", t, s, H5P_DEFAULT, H5P_DEFAULT);
    const char text[8] = {'a', 'b', 'c', 0, 0, 0, 0, 0};
    H5Awrite(a, t, text);
    H5Aclose(a);
    H5Sclose(s);
    H5Tclose(t);
    H5Fclose(file);
  }
  const H5File f = H5File::open(path, Comm::world());
  EXPECT_EQ(f.read_attribute_string("/", "fixed"), "abc");
}

// ------------------------------------------------------------------- fields --

TEST(H5File, CellFieldWithGhostsRoundTrips) {
  TempDir dir;
  const std::string path = dir.file("cell.h5");
  const Grid grid({6, 5, 4}, {6.0, 5.0, 4.0});
  const Decomposition dec(grid, Comm::world(), {true, true, true});
  Field f = dec.make_field({"rho", "e"}, 2);
  fill_owned(f);
  {
    H5File h = H5File::create(path, Comm::world());
    h.write_field("/fields/rho", f, 0, dec);
    h.write_field("/fields/e", f, 1, dec);
    EXPECT_EQ(h.shape("/fields/rho"), (std::vector<std::uint64_t>{4, 5, 6}));
    h.commit();
  }
  // The whole dataset, read plainly, is f of the global index in (z, y, x) order.
  std::vector<hsize_t> dims;
  const std::vector<double> all = read_whole(path, "/fields/e", dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{4, 5, 6}));
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 6; ++i)
        EXPECT_EQ(all[static_cast<std::size_t>((k * 5 + j) * 6 + i)], f_of(1, i, j, k));

  Field g = dec.make_field({"rho", "e"}, 2);
  g.fill(-1.0);
  const H5File h = H5File::open(path, Comm::world());
  h.read_field("/fields/rho", g, 0, dec);
  h.read_field("/fields/e", g, 1, dec);
  for (int c = 0; c < 2; ++c)
    for (int k = -2; k < 4 + 2; ++k)
      for (int j = -2; j < 5 + 2; ++j)
        for (int i = -2; i < 6 + 2; ++i) {
          const bool owned = i >= 0 && i < 6 && j >= 0 && j < 5 && k >= 0 && k < 4;
          ASSERT_EQ(g(c, i, j, k), owned ? f_of(c, i, j, k) : -1.0) << c << " " << i << " " << j << " " << k;
        }
}

TEST(H5File, FaceFieldOwnsTheNonPeriodicTopFace) {
  TempDir dir;
  const std::string path = dir.file("face.h5");
  const Grid grid({5, 4, 3}, {1.0, 1.0, 1.0});
  // x walls (top x-face is a value of its own), y periodic (the top y-face is face 0).
  const Decomposition dec(grid, Comm::world(), {false, true, true});
  Field u = dec.make_field({"u"}, 1, Centering::face(0));
  Field v = dec.make_field({"v"}, 1, Centering::face(1));
  ASSERT_EQ(u.layout().owned_extent, (std::array<int, 3>{6, 4, 3}));
  ASSERT_EQ(v.layout().owned_extent, (std::array<int, 3>{5, 4, 3}));
  fill_owned(u);
  fill_owned(v);
  {
    H5File h = H5File::create(path, Comm::world());
    h.write_field("/u", u, 0, dec);
    h.write_field("/v", v, 0, dec);
    h.commit();
  }
  std::vector<hsize_t> dims;
  const std::vector<double> all = read_whole(path, "/u", dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{3, 4, 6}));
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 6; ++i) EXPECT_EQ(all[static_cast<std::size_t>((k * 4 + j) * 6 + i)], f_of(0, i, j, k));
  (void)read_whole(path, "/v", dims);
  EXPECT_EQ(dims, (std::vector<hsize_t>{3, 4, 5}));

  Field u2 = dec.make_field({"u"}, 1, Centering::face(0));
  Field v2 = dec.make_field({"v"}, 1, Centering::face(1));
  const H5File h = H5File::open(path, Comm::world());
  h.read_field("/u", u2, 0, dec);
  h.read_field("/v", v2, 0, dec);
  std::vector<double> a, b;
  u.copy_owned(0, a);
  u2.copy_owned(0, b);
  EXPECT_EQ(a, b);
  v.copy_owned(0, a);
  v2.copy_owned(0, b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(u2(0, 5, 3, 2), f_of(0, 5, 3, 2));  // the top face itself

  // A field of another shape is refused with the shapes named.
  Field cell = dec.make_field({"c"}, 1);
  EXPECT_EQ(error_of([&] { h.read_field("/u", cell, 0, dec); }),
            path + ": dataset /u has shape (3, 4, 6), the field needs (3, 4, 5)");
}

TEST(H5File, VectorsGathersAndErrors) {
  TempDir dir;
  const std::string path = dir.file("vec.h5");
  {
    H5File h = H5File::create(path, Comm::world());
    h.write_vector("/v/d", std::vector<double>{1.5, 2.5});
    h.write_vector("/v/i", std::vector<std::int64_t>{7, -8, 9});
    h.write_vector("/v/empty", std::vector<double>{});
    h.write_gathered("/g/d", std::vector<double>{3.0, 4.0, 5.0});
    h.write_gathered("/g/i", std::vector<std::int64_t>{11});
    h.write_gathered("/g/none", std::vector<double>{});
    h.write_gathered("/g/forged", std::vector<double>{1.0});
    // As if two ranks had written it: the rank count must match on reading.
    h.write_attribute("/g/forged", "rankCounts", std::vector<std::int64_t>{1, 0});
    EXPECT_TRUE(h.exists("/v/d"));
    EXPECT_FALSE(h.exists("/v/nope"));
    EXPECT_FALSE(h.exists("/nope/deeper"));
    h.commit();
  }
  const H5File h = H5File::open(path, Comm::world());
  EXPECT_EQ(h.read_vector_double("/v/d"), (std::vector<double>{1.5, 2.5}));
  EXPECT_EQ(h.read_vector_int("/v/i"), (std::vector<std::int64_t>{7, -8, 9}));
  EXPECT_TRUE(h.read_vector_double("/v/empty").empty());
  EXPECT_EQ(h.read_gathered("/g/d"), (std::vector<double>{3.0, 4.0, 5.0}));
  EXPECT_EQ(h.read_gathered_int("/g/i"), (std::vector<std::int64_t>{11}));
  EXPECT_TRUE(h.read_gathered("/g/none").empty());
  EXPECT_EQ(h.gathered_counts("/g/d"), (std::vector<std::int64_t>{3}));
  EXPECT_EQ(h.children("/"), (std::vector<std::string>{"g", "v"}));
  EXPECT_EQ(h.children("/g"), (std::vector<std::string>{"d", "forged", "i", "none"}));
  EXPECT_EQ(error_of([&] { (void)h.read_gathered("/g/forged"); }),
            path + ": gathered dataset /g/forged was written by 2 ranks, this run has 1: restart with 2 ranks");
  EXPECT_EQ(error_of([&] { (void)h.read_gathered("/v/d"); }),
            path + ": dataset /v/d is not gathered data (no rankCounts attribute)");
  EXPECT_EQ(error_of([&] { (void)h.read_vector_double("/v/nope"); }), path + ": no dataset /v/nope");
  EXPECT_EQ(error_of([&] { (void)h.exists("relative"); }), path + ": object paths must be absolute: 'relative'");
  // A read-only file refuses writes.
  H5File& w = const_cast<H5File&>(h);
  EXPECT_EQ(error_of([&] { w.create_group("/x"); }), path + ": create_group /x: the file is open read-only");
}

TEST(H5File, ErrorsOnMissingAndForeignFiles) {
  TempDir dir;
  const std::string missing = dir.file("missing.h5");
  EXPECT_EQ(error_of([&] { (void)H5File::open(missing, Comm::world()); }),
            missing + ": cannot open: file does not exist");
  const std::string text = dir.file("text.h5");
  std::ofstream(text) << "not hdf5\n";
  EXPECT_EQ(error_of([&] { (void)H5File::open(text, Comm::world()); }),
            text + ": cannot open: not an HDF5 file");
  // A failing HDF5 call becomes an Error naming the call and the object.
  const std::string blocked = dir.file("blocked");
  std::ofstream(blocked) << "a file where a directory should be\n";
  const std::string inside = blocked + "/x.h5";
  const std::string msg = error_of([&] { (void)H5File::create(inside, Comm::world()); });
  EXPECT_EQ(msg.rfind(inside + ": cannot create directory " + blocked, 0), 0u) << msg;
}

// ------------------------------------------------------------ openPMD mesh --

TEST(Output, OpenPmdAttributesArePresent) {
  TempDir dir;
  const std::string path = field_file_path(dir.path(), "run", 42);
  EXPECT_EQ(path, dir.path() + "/run_00000042.h5");
  const Grid grid({4, 3, 1}, {2.0, 1.5, 0.25}, {-1.0, 0.5, 3.0});
  const Decomposition dec(grid, Comm::world(), {true, false, true});
  Field f = dec.make_field({"rho"}, 1);
  Field uy = dec.make_field({"uy"}, 1, Centering::face(1));
  fill_owned(f);
  fill_owned(uy);
  RunInfo info;
  info.deck = "[run]\nsteps = 3\n";
  info.deck_source = "deck.toml";
  info.seed = 1234567u;
  info.file_prefix = "run";
  {
    H5File h = H5File::create(path, Comm::world());
    write_root_attributes(h, info);
    write_mesh(h, 42, 0.84, 0.02, "rho", f, 0, dec, fluctus::core::dimension::kMassDensity, 1.0);
    write_mesh(h, 42, 0.84, 0.02, "uy", uy, 0, dec, fluctus::core::dimension::kVelocity, 1.0);
    h.commit();
  }
  const H5File h = H5File::open(path, Comm::world());
  EXPECT_EQ(h.read_attribute_string("/", "openPMD"), "1.1.0");
  EXPECT_EQ(h.read_attribute_int("/", "openPMDextension"), 0);
  EXPECT_EQ(h.read_attribute_string("/", "basePath"), "/data/%T/");
  EXPECT_EQ(h.read_attribute_string("/", "meshesPath"), "meshes/");
  EXPECT_EQ(h.read_attribute_string("/", "iterationEncoding"), "fileBased");
  EXPECT_EQ(h.read_attribute_string("/", "iterationFormat"), "run_%T.h5");
  EXPECT_EQ(h.read_attribute_string("/", "software"), "fluctus");
  EXPECT_EQ(h.read_attribute_string("/", "softwareVersion"), fluctus::kVersion);
  EXPECT_EQ(h.read_attribute_string("/", "gitCommit"), fluctus::kGitCommit);
  EXPECT_EQ(h.read_attribute_string("/", "date").size(), std::string("2026-01-01 00:00:00 +0000").size());
  EXPECT_EQ(h.read_attribute_int("/", "ranks"), 1);
  EXPECT_EQ(h.read_attribute_int("/", "seed"), 1234567);
  EXPECT_EQ(h.read_attribute_string("/", "deck"), info.deck);
  EXPECT_EQ(h.read_attribute_string("/", "deckSource"), "deck.toml");
  EXPECT_EQ(h.read_attribute_string("/", "unitSystem"), "reduced");
  EXPECT_EQ(h.read_attribute_double("/", "lengthUnitSI"), 1.0);

  EXPECT_EQ(iterations(h), (std::vector<std::int64_t>{42}));
  EXPECT_EQ(h.read_attribute_double("/data/42", "time"), 0.84);
  EXPECT_EQ(h.read_attribute_double("/data/42", "dt"), 0.02);
  EXPECT_EQ(h.read_attribute_double("/data/42", "timeUnitSI"), 1.0);
  const std::string rho = mesh_path(42, "rho");
  EXPECT_EQ(rho, "/data/42/meshes/rho");
  EXPECT_EQ(h.shape(rho), (std::vector<std::uint64_t>{1, 3, 4}));
  EXPECT_EQ(h.read_attribute_string(rho, "geometry"), "cartesian");
  EXPECT_EQ(h.read_attribute_string(rho, "dataOrder"), "C");
  EXPECT_EQ(h.read_attribute_strings(rho, "axisLabels"), (std::vector<std::string>{"z", "y", "x"}));
  EXPECT_EQ(h.read_attribute_doubles(rho, "gridSpacing"), (std::vector<double>{0.25, 0.5, 0.5}));
  EXPECT_EQ(h.read_attribute_doubles(rho, "gridGlobalOffset"), (std::vector<double>{3.0, 0.5, -1.0}));
  EXPECT_EQ(h.read_attribute_double(rho, "gridUnitSI"), 1.0);
  EXPECT_EQ(h.read_attribute_doubles(rho, "unitDimension"), (std::vector<double>{-3, 1, 0, 0, 0, 0, 0}));
  EXPECT_EQ(h.read_attribute_double(rho, "unitSI"), 1.0);
  EXPECT_EQ(h.read_attribute_double(rho, "timeOffset"), 0.0);
  EXPECT_EQ(h.read_attribute_doubles(rho, "position"), (std::vector<double>{0.5, 0.5, 0.5}));
  const std::string uyp = mesh_path(42, "uy");
  EXPECT_EQ(h.shape(uyp), (std::vector<std::uint64_t>{1, 4, 4}));  // y walls: ny + 1 faces
  EXPECT_EQ(h.read_attribute_doubles(uyp, "position"), (std::vector<double>{0.5, 0.0, 0.5}));

  const RunInfo back = read_run_info(h);
  EXPECT_EQ(back.deck, info.deck);
  EXPECT_EQ(back.seed, info.seed);
  EXPECT_EQ(back.ranks, 1);
  EXPECT_EQ(back.file_prefix, "run");

  Field g = dec.make_field({"rho"}, 1);
  read_mesh(h, 42, "rho", g, 0, dec);
  std::vector<double> a, b;
  f.copy_owned(0, a);
  g.copy_owned(0, b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(error_of([&] { read_mesh(h, 42, "uy", g, 0, dec); }),
            path + ": mesh record /data/42/meshes/uy has another centering than the field it is read into");
  EXPECT_EQ(error_of([&] { read_mesh(h, 7, "rho", g, 0, dec); }), path + ": no mesh record /data/7/meshes/rho");
}

TEST(Output, SiScaleGoesIntoGridAndTimeUnits) {
  TempDir dir;
  const std::string path = dir.file("si.h5");
  const Grid grid({2, 2, 2}, {1.0, 1.0, 1.0});
  const Decomposition dec(grid, Comm::world(), {true, true, true});
  Field f = dec.make_field({"T"}, 0);
  RunInfo info;
  info.units.mass_SI = 6.63e-26;
  info.units.length_SI = 3.66e-10;
  info.units.temperature_SI = 273.0;
  {
    H5File h = H5File::create(path, Comm::world());
    write_root_attributes(h, info);
    write_mesh(h, 0, 0.0, 0.1, "T", f, 0, dec, fluctus::core::dimension::kTemperature, 273.0);
    h.commit();
  }
  const H5File h = H5File::open(path, Comm::world());
  EXPECT_EQ(h.read_attribute_string("/", "unitSystem"), "reduced+SI");
  EXPECT_DOUBLE_EQ(h.read_attribute_double(mesh_path(0, "T"), "gridUnitSI"), 3.66e-10);
  EXPECT_DOUBLE_EQ(h.read_attribute_double("/data/0", "timeUnitSI"), info.units.time_SI());
  EXPECT_EQ(read_run_info(h).units.temperature_SI, 273.0);
}

// ------------------------------------------------------------------- XDMF --

TEST(Xdmf, NamesEveryCellDatasetWithItsDimensions) {
  TempDir dir;
  const std::string path = field_file_path(dir.path(), "fluctus", 3);
  const Grid grid({4, 3, 2}, {4.0, 3.0, 2.0}, {0.0, 1.0, 2.0});
  const Decomposition dec(grid, Comm::world(), {false, true, true});
  Field f = dec.make_field({"rho", "T"}, 1);
  Field u = dec.make_field({"u"}, 1, Centering::face(0));
  {
    H5File h = H5File::create(path, Comm::world());
    write_root_attributes(h, RunInfo{});
    write_mesh(h, 3, 1.5, 0.5, "rho", f, 0, dec, fluctus::core::dimension::kMassDensity, 1.0);
    write_mesh(h, 3, 1.5, 0.5, "T", f, 1, dec, fluctus::core::dimension::kTemperature, 1.0);
    write_mesh(h, 3, 1.5, 0.5, "u", u, 0, dec, fluctus::core::dimension::kVelocity, 1.0);
    h.commit();
  }
  const std::string xmf = write_xdmf(path, Comm::world());
  EXPECT_EQ(xmf, dir.file("fluctus_00000003.xmf"));
  EXPECT_FALSE(fs::exists(partial_name(xmf)));
  std::ifstream in(xmf);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("TopologyType=\"3DCoRectMesh\" Dimensions=\"3 4 5\""), std::string::npos) << text;
  EXPECT_NE(text.find("<Time Value=\"1.5\"/>"), std::string::npos);
  EXPECT_NE(text.find(">2 1 0</DataItem>"), std::string::npos);  // origin z, y, x
  EXPECT_NE(text.find(">1 1 1</DataItem>"), std::string::npos);  // spacing
  EXPECT_NE(text.find("<!-- not cell-centred, not shown: /data/3/meshes/u"), std::string::npos);
  EXPECT_EQ(text.find(":/data/3/meshes/u<"), std::string::npos);

  // Every HDF dataset it names exists with the stated dimensions.
  const H5File h = H5File::open(path, Comm::world());
  int named = 0;
  for (std::size_t p = text.find("Format=\"HDF\">"); p != std::string::npos;
       p = text.find("Format=\"HDF\">", p + 1)) {
    const std::size_t start = p + std::string("Format=\"HDF\">").size();
    const std::string ref = text.substr(start, text.find('<', start) - start);
    const std::size_t colon = ref.find(':');
    EXPECT_EQ(ref.substr(0, colon), "fluctus_00000003.h5");
    const std::string ds = ref.substr(colon + 1);
    const std::size_t dpos = text.rfind("Dimensions=\"", p) + std::string("Dimensions=\"").size();
    const std::string dims = text.substr(dpos, text.find('"', dpos) - dpos);
    ASSERT_TRUE(h.exists(ds)) << ds;
    const auto s = h.shape(ds);
    EXPECT_EQ(dims, std::to_string(s[0]) + " " + std::to_string(s[1]) + " " + std::to_string(s[2]));
    EXPECT_EQ(dims, "2 3 4");
    ++named;
  }
  EXPECT_EQ(named, 2);
  EXPECT_EQ(error_of([&] { (void)write_xdmf(dir.file("none.h5"), Comm::world()); }),
            dir.file("none.h5") + ": cannot open: file does not exist");
}

// -------------------------------------------------------------- time series --

TEST(TimeSeries, WriteReadRoundTrip) {
  TempDir dir;
  TimeSeries ts({"mass", "energy"});
  ts.add_row(0, 0.0, {1.0, 2.0});
  ts.add_row(10, 0.1, {1.0, 2.5});
  ts.add_row(20, 0.2, {{"energy", 3.0}, {"mass", 1.0}});
  EXPECT_EQ(ts.num_rows(), 3u);
  EXPECT_EQ(ts.names(), (std::vector<std::string>{"step", "time", "mass", "energy"}));
  EXPECT_EQ(ts.column("energy"), (std::vector<double>{2.0, 2.5, 3.0}));
  // A late observable: earlier rows hold NaN.
  ts.add_row(30, 0.3, std::vector<std::pair<std::string, double>>{{"momentum", -1.0}});
  EXPECT_TRUE(std::isnan(ts.column("momentum")[0]));
  EXPECT_TRUE(std::isnan(ts.column("mass")[3]));
  EXPECT_EQ(ts.column("momentum")[3], -1.0);
  EXPECT_THROW(ts.add_row(40, 0.4, std::vector<double>{1.0}), Error);
  EXPECT_THROW(ts.add_column("a/b"), Error);
  EXPECT_THROW(ts.add_column("mass"), Error);

  const std::string path = dir.file("diagnostics.h5");
  write_diagnostics_file(path, ts, RunInfo{}, Comm::world());
  EXPECT_FALSE(fs::exists(partial_name(path)));
  const H5File h = H5File::open(path, Comm::world());
  const TimeSeries back = TimeSeries::read(h, "/diagnostics");
  EXPECT_EQ(back.names(), ts.names());
  EXPECT_EQ(back.num_rows(), 4u);
  for (const auto& n : ts.names())
    for (std::size_t r = 0; r < 4; ++r) {
      const double a = ts.column(n)[r], b = back.column(n)[r];
      EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << n << " " << r;
    }
  EXPECT_EQ(h.read_attribute_string("/", "software"), "fluctus");
  EXPECT_EQ(h.read_attribute_int("/diagnostics", "rows"), 4);

  // The columns are extendable datasets.
  const hid_t d = H5Dopen2(h.id(), "/diagnostics/energy", H5P_DEFAULT);
  const hid_t s = H5Dget_space(d);
  hsize_t cur = 0, max = 0;
  H5Sget_simple_extent_dims(s, &cur, &max);
  EXPECT_EQ(cur, 4u);
  EXPECT_EQ(max, H5S_UNLIMITED);
  H5Sclose(s);
  H5Dclose(d);

  TimeSeries cut = back;
  cut.truncate_after(15);
  EXPECT_EQ(cut.num_rows(), 2u);
  EXPECT_EQ(cut.column("step"), (std::vector<double>{0, 10}));
  EXPECT_EQ(error_of([&] { (void)TimeSeries::read(h, "/nope"); }), path + ": no time series in /nope");
}

TEST(TimeSeries, AppendingExtendsTheDataset) {
  TempDir dir;
  const std::string path = dir.file("series.h5");
  std::vector<double> all;
  {
    H5File h = H5File::create(path, Comm::world());
    h.create_series("/s/x");
    EXPECT_EQ(h.shape("/s/x"), (std::vector<std::uint64_t>{0}));
    // Several appends, across chunk boundaries.
    for (int block : {200, 100, 0, 5, 300}) {
      std::vector<double> v;
      for (int i = 0; i < block; ++i) v.push_back(static_cast<double>(all.size()) * 0.5);
      for (double x : v) all.push_back(x);
      h.append_series("/s/x", v);
      EXPECT_EQ(h.shape("/s/x"), (std::vector<std::uint64_t>{all.size()}));
    }
    h.write_vector("/s/fixed", std::vector<double>{1.0});
    EXPECT_EQ(error_of([&] { h.append_series("/s/fixed", {2.0}); }),
              path + ": H5Dset_extent failed for dataset /s/fixed (made by create_series?)");
    h.commit();
  }
  const H5File h = H5File::open(path, Comm::world());
  EXPECT_EQ(h.read_vector_double("/s/x"), all);
  EXPECT_EQ(all.size(), 605u);
}

// -------------------------------------------------------------- checkpoints --

TEST(Checkpoint, WritesAndReopens) {
  TempDir dir;
  const Grid grid({4, 4, 1}, {1.0, 1.0, 1.0});
  const Decomposition dec(grid, Comm::world(), {true, true, true});
  Field f = dec.make_field({"a", "b"}, 1);
  fill_owned(f);
  TimeSeries ts({"m"});
  ts.add_row(0, 0.0, std::vector<double>{1.0});
  ts.add_row(5, 0.5, std::vector<double>{1.5});
  CheckpointInfo info;
  info.step = 5;
  info.time = 0.5;
  info.dt = 0.1;
  info.seed = 99;
  info.deck = "[run]\nseed = 99\n";
  std::string path;
  {
    CheckpointWriter w(dir.path(), info, RunInfo{}, Comm::world());
    EXPECT_EQ(w.path(), checkpoint_path(dir.path(), 5));
    EXPECT_TRUE(fs::exists(partial_name(w.path())));
    const std::string g = w.group("solver");
    EXPECT_EQ(g, "/checkpoint/solver");
    w.file().write_field(g + "/a", f, 0, dec);
    w.file().write_field(g + "/b", f, 1, dec);
    w.file().write_attribute(g, "substeps", 3);
    w.file().write_gathered(w.group("particles") + "/x", std::vector<double>{0.1, 0.2});
    w.write_series(ts);
    path = w.commit();
  }
  EXPECT_EQ(path, dir.file("checkpoint_00000005.h5"));
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(partial_name(path)));

  const CheckpointReader r = open_checkpoint(path, Comm::world());
  EXPECT_EQ(r.info().step, 5);
  EXPECT_EQ(r.info().time, 0.5);
  EXPECT_EQ(r.info().dt, 0.1);
  EXPECT_EQ(r.info().seed, 99u);
  EXPECT_EQ(r.info().ranks, 1);
  EXPECT_EQ(r.info().deck, info.deck);
  EXPECT_TRUE(r.has("solver"));
  EXPECT_FALSE(r.has("other"));
  Field g = dec.make_field({"a", "b"}, 1);
  r.file().read_field(r.group("solver") + "/a", g, 0, dec);
  r.file().read_field(r.group("solver") + "/b", g, 1, dec);
  for (int c = 0; c < 2; ++c) {
    std::vector<double> a, b;
    f.copy_owned(c, a);
    g.copy_owned(c, b);
    EXPECT_EQ(a, b);
  }
  EXPECT_EQ(r.file().read_attribute_int("/checkpoint/solver", "substeps"), 3);
  EXPECT_EQ(r.file().read_gathered("/checkpoint/particles/x"), (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(r.read_series(), ts);
  EXPECT_EQ(r.file().read_attribute_string("/", "software"), "fluctus");
  EXPECT_EQ(error_of([&] { (void)r.group("other"); }), path + ": checkpoint has no component 'other'");
}

TEST(Checkpoint, ClearErrorsForFilesThatAreNotCheckpoints) {
  TempDir dir;
  const std::string missing = dir.file("checkpoint_00000001.h5");
  EXPECT_EQ(error_of([&] { (void)open_checkpoint(missing, Comm::world()); }),
            missing + ": cannot restart: checkpoint file does not exist");
  const std::string text = dir.file("text.h5");
  std::ofstream(text) << "plain text\n";
  EXPECT_EQ(error_of([&] { (void)open_checkpoint(text, Comm::world()); }),
            text + ": cannot restart: not an HDF5 file, so not a fluctus checkpoint");
  const std::string other = dir.file("other.h5");
  {
    H5File h = H5File::create(other, Comm::world());
    h.create_group("/data");
    h.commit();
  }
  EXPECT_EQ(error_of([&] { (void)open_checkpoint(other, Comm::world()); }),
            other + ": cannot restart: not a fluctus checkpoint (no /checkpoint group with format=fluctus-checkpoint)");
}

TEST(Checkpoint, RotationKeepsTheLastK) {
  TempDir dir;
  auto write = [&](std::int64_t step) {
    CheckpointInfo info;
    info.step = step;
    CheckpointWriter w(dir.path(), info, RunInfo{}, Comm::world());
    return w.commit();
  };
  {
    CheckpointRotation rot(dir.path(), 2, Comm::world());
    EXPECT_TRUE(rot.files().empty());
    for (std::int64_t s : {10, 20, 30, 40}) rot.add(write(s));
    EXPECT_EQ(rot.files(), (std::vector<std::string>{checkpoint_path(dir.path(), 30),
                                                     checkpoint_path(dir.path(), 40)}));
  }
  EXPECT_EQ(list_checkpoints(dir.path()),
            (std::vector<std::string>{checkpoint_path(dir.path(), 30), checkpoint_path(dir.path(), 40)}));
  // Lookalikes are never counted or deleted.
  std::ofstream(dir.file("checkpoint_00000060.h5.part")) << "x";
  std::ofstream(dir.file("checkpoint_abc.h5")) << "x";
  std::ofstream(dir.file("notes.txt")) << "x";
  // A restarted run picks up what is there and keeps obeying keep = 2.
  CheckpointRotation again(dir.path(), 2, Comm::world());
  EXPECT_EQ(again.files().size(), 2u);
  again.add(write(50));
  EXPECT_FALSE(fs::exists(checkpoint_path(dir.path(), 30)));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 40)));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 50)));
  EXPECT_TRUE(fs::exists(dir.file("checkpoint_00000060.h5.part")));
  EXPECT_TRUE(fs::exists(dir.file("checkpoint_abc.h5")));
  // Rewriting a step replaces its entry instead of counting twice.
  again.add(write(50));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 40)));
  EXPECT_EQ(checkpoint_step(dir.file("checkpoint_00000050.h5")), 50);
  EXPECT_EQ(checkpoint_step("checkpoint_5x.h5"), -1);
  EXPECT_THROW(CheckpointRotation(dir.path(), 0, Comm::world()), Error);
}

TEST(Checkpoint, RotationDeletesOnlyItsOwnRunsCheckpoints) {
  // A first run (id "a") left checkpoints 30 and 40; a second, shorter run
  // (id "b") in the same directory writes 10 and 20: with keep = 2 it used to
  // delete both of its own (30 and 40 sorted as newer).
  TempDir dir;
  auto write = [&](std::int64_t step, const std::string& id) {
    CheckpointInfo info;
    info.step = step;
    info.run_id = id;
    CheckpointWriter w(dir.path(), info, RunInfo{}, Comm::world());
    return w.commit();
  };
  {
    CheckpointRotation first(dir.path(), 2, Comm::world(), "a");
    for (std::int64_t s : {10, 20, 30, 40}) first.add(write(s, "a"));
  }
  EXPECT_EQ(checkpoint_run_id(checkpoint_path(dir.path(), 40)), "a");
  CheckpointRotation second(dir.path(), 2, Comm::world(), "b");
  EXPECT_TRUE(second.files().empty());
  for (std::int64_t s : {10, 20}) second.add(write(s, "b"));
  for (std::int64_t s : {10, 20, 30, 40}) EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), s))) << s;
  EXPECT_EQ(second.files(), (std::vector<std::string>{checkpoint_path(dir.path(), 10), checkpoint_path(dir.path(), 20)}));
  // A restart of "a" from step 30 with keep = 1 never deletes the file it just
  // wrote (35), though "a"'s step 40 sorts after it.
  CheckpointRotation restarted(dir.path(), 1, Comm::world(), "a");
  EXPECT_EQ(restarted.files().size(), 2u);
  restarted.add(write(35, "a"));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 35)));
  EXPECT_FALSE(fs::exists(checkpoint_path(dir.path(), 30)));
  EXPECT_FALSE(fs::exists(checkpoint_path(dir.path(), 40)));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 10)));  // "b"'s
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 20)));
  // A checkpoint without a run id (an older fluctus) belongs to no run.
  std::ofstream(dir.file("checkpoint_00000005.h5")) << "not hdf5";
  EXPECT_EQ(checkpoint_run_id(dir.file("checkpoint_00000005.h5")), "");
  CheckpointRotation(dir.path(), 1, Comm::world(), "b").add(write(25, "b"));
  EXPECT_TRUE(fs::exists(dir.file("checkpoint_00000005.h5")));
  EXPECT_FALSE(fs::exists(checkpoint_path(dir.path(), 10)));
  EXPECT_FALSE(fs::exists(checkpoint_path(dir.path(), 20)));
  EXPECT_TRUE(fs::exists(checkpoint_path(dir.path(), 35)));  // "a"'s
}
