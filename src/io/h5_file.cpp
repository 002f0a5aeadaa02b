#include "fluctus/io/h5_file.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <utility>

#include "fluctus/core/error.hpp"
#include "fluctus/core/version.hpp"

namespace fluctus::io {

namespace {

// Chunk length of extendable series datasets: diagnostics rows are few and
// written whole, so a modest chunk keeps small files small.
constexpr hsize_t kSeriesChunk = 256;

/// Turns HDF5's automatic error printing off once per process: every failure
/// becomes a fluctus::Error instead of a stack dump on stderr.
void silence_hdf5_errors() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

/// Owning HDF5 identifier, closed with the function that matches its kind.
class Hid {
 public:
  using Closer = herr_t (*)(hid_t);
  Hid() = default;
  Hid(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Hid(Hid&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  ~Hid() { reset(); }
  [[nodiscard]] hid_t get() const { return id_; }
  [[nodiscard]] bool valid() const { return id_ >= 0; }

 private:
  void reset() noexcept {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// HDF5 type pairs (memory, file) for the numeric element types fluctus stores.
template <class T>
struct H5Types;
template <>
struct H5Types<double> {
  static hid_t mem() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};
template <>
struct H5Types<std::int64_t> {
  static hid_t mem() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
};

/// Variable-length UTF-8 string type (h5py reads it as `str`).
Hid vl_string_type() {
  Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
  if (!t.valid() || H5Tset_size(t.get(), H5T_VARIABLE) < 0 ||
      H5Tset_cset(t.get(), H5T_CSET_UTF8) < 0)
    throw Error(ErrorKind::kIo, "HDF5", "cannot make a variable-length UTF-8 string type");
  return t;
}

/// Link-creation properties that create missing parent groups.
Hid intermediate_lcpl() {
  Hid p(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  if (!p.valid() || H5Pset_create_intermediate_group(p.get(), 1) < 0)
    throw Error(ErrorKind::kIo, "HDF5", "cannot make link-creation properties");
  return p;
}

/// Transfer properties: collective MPI-IO in MPI builds, the default otherwise.
Hid transfer_plist(bool collective) {
  Hid p(H5Pcreate(H5P_DATASET_XFER), H5Pclose);
  if (!p.valid()) throw Error(ErrorKind::kIo, "HDF5", "cannot make transfer properties");
#if FLUCTUS_HAVE_MPI
  if (collective && H5Pset_dxpl_mpio(p.get(), H5FD_MPIO_COLLECTIVE) < 0)
    throw Error(ErrorKind::kIo, "HDF5", "cannot set collective transfer");
#else
  (void)collective;
#endif
  return p;
}

/// File-access properties: the MPI-IO driver on `comm` in MPI builds.
Hid access_plist(core::Comm comm) {
  Hid p(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (!p.valid()) throw Error(ErrorKind::kIo, "HDF5", "cannot make file-access properties");
#if FLUCTUS_HAVE_MPI
  if (H5Pset_fapl_mpio(p.get(), comm.native(), MPI_INFO_NULL) < 0)
    throw Error(ErrorKind::kIo, "HDF5", "cannot select the MPI-IO driver");
  // Every metadata write is collective in this API anyway; letting HDF5 know
  // lets it write metadata with one collective call instead of from rank 0.
  if (H5Pset_coll_metadata_write(p.get(), true) < 0)
    throw Error(ErrorKind::kIo, "HDF5", "cannot set collective metadata writes");
#else
  (void)comm;
#endif
  return p;
}

std::uint64_t broadcast_u64(core::Comm comm, std::uint64_t v) {
#if FLUCTUS_HAVE_MPI
  if (MPI_Bcast(&v, 1, MPI_UINT64_T, 0, comm.native()) != MPI_SUCCESS)
    throw Error(ErrorKind::kRuntime, "MPI", "MPI_Bcast failed");
#else
  (void)comm;
#endif
  return v;
}

std::vector<std::int64_t> all_gather_i64(core::Comm comm, std::int64_t v) {
#if FLUCTUS_HAVE_MPI
  std::vector<std::int64_t> out(static_cast<std::size_t>(comm.size()));
  if (MPI_Allgather(&v, 1, MPI_INT64_T, out.data(), 1, MPI_INT64_T, comm.native()) != MPI_SUCCESS)
    throw Error(ErrorKind::kRuntime, "MPI", "MPI_Allgather failed");
  return out;
#else
  (void)comm;
  return {v};
#endif
}

std::string shape_text(const std::vector<std::uint64_t>& s) {
  std::string t = "(";
  for (std::size_t i = 0; i < s.size(); ++i) t += (i ? ", " : "") + std::to_string(s[i]);
  return t + ")";
}

// Any non-null pointer for an empty buffer: HDF5 rejects a null buffer even
// for an empty selection in some versions.
double g_dummy = 0.0;
template <class T>
const void* buffer_of(const std::vector<T>& v) {
  return v.empty() ? static_cast<const void*>(&g_dummy) : static_cast<const void*>(v.data());
}
template <class T>
void* buffer_of(std::vector<T>& v) {
  return v.empty() ? static_cast<void*>(&g_dummy) : static_cast<void*>(v.data());
}

}  // namespace

std::string partial_name(const std::string& path) { return path + ".part"; }

// ---------------------------------------------------------------- lifetime --

H5File::H5File(std::string path, core::Comm comm, hid_t file, bool writing)
    : path_(std::move(path)), comm_(comm), file_(file), writing_(writing) {}

H5File H5File::create(const std::string& path, core::Comm comm) {
  silence_hdf5_errors();
  const std::string part = partial_name(path);
  // Rank 0 makes the directory; everyone learns whether it worked.
  std::string err;
  if (comm.is_root()) {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec) err = "cannot create directory " + parent.string() + ": " + ec.message();
  }
  err = comm.broadcast(err);
  if (!err.empty()) throw Error(ErrorKind::kIo, path, err);
  const Hid fapl = access_plist(comm);
  const hid_t f = H5Fcreate(part.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
  if (f < 0) throw Error(ErrorKind::kIo, path, "H5Fcreate failed for " + part);
  return H5File(path, comm, f, true);
}

H5File H5File::open(const std::string& path, core::Comm comm) {
  silence_hdf5_errors();
  // Decided on rank 0 so every rank throws (or none does).
  std::string verdict;
  if (comm.is_root()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      verdict = "cannot open: file does not exist";
    else if (H5Fis_hdf5(path.c_str()) <= 0)
      verdict = "cannot open: not an HDF5 file";
  }
  verdict = comm.broadcast(verdict);
  if (!verdict.empty()) throw Error(ErrorKind::kIo, path, verdict);
  const Hid fapl = access_plist(comm);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get());
  if (f < 0) throw Error(ErrorKind::kIo, path, "H5Fopen failed for " + path);
  return H5File(path, comm, f, false);
}

H5File::H5File(H5File&& o) noexcept
    : path_(std::move(o.path_)),
      comm_(o.comm_),
      file_(std::exchange(o.file_, H5I_INVALID_HID)),
      writing_(std::exchange(o.writing_, false)),
      committed_(std::exchange(o.committed_, false)),
      broken_(std::exchange(o.broken_, false)) {}

H5File& H5File::operator=(H5File&& o) noexcept {
  if (this != &o) {
    close();
    path_ = std::move(o.path_);
    comm_ = o.comm_;
    file_ = std::exchange(o.file_, H5I_INVALID_HID);
    writing_ = std::exchange(o.writing_, false);
    committed_ = std::exchange(o.committed_, false);
    broken_ = std::exchange(o.broken_, false);
  }
  return *this;
}

H5File::~H5File() { close(); }

void H5File::close() noexcept {
  if (file_ >= 0 && broken_) {
    // A write failed (a full disk): HDF5 still has to write its metadata when
    // the file closes, and if that fails too, HDF5 1.10 frees the file but
    // keeps its id and crashes on it at exit. Truncating the partial file,
    // which is thrown away anyway, frees its space for those few blocks.
    try {
      if (comm_.is_root()) {
        std::error_code ec;
        std::filesystem::resize_file(partial_name(path_), 0, ec);
      }
      comm_.barrier();
    } catch (...) {  // nothing useful can be done in a destructor
    }
  }
  if (file_ >= 0) H5Fclose(file_);
  file_ = H5I_INVALID_HID;
  if (writing_ && !committed_) {
    // An abandoned write: the partial file must not survive.
    try {
      if (comm_.is_root()) {
        std::error_code ec;
        std::filesystem::remove(partial_name(path_), ec);
      }
    } catch (...) {  // nothing useful can be done in a destructor
    }
  }
  writing_ = false;
}

void H5File::commit() {
  if (!writing_) {
    if (committed_) return;
    throw Error(ErrorKind::kIo, path_, "commit of a file that was not opened for writing");
  }
  const std::string part = partial_name(path_);
  // The flush writes what HDF5 still holds: if that fails the file is broken
  // (see close()); after it, H5Fclose has nothing left to write.
  check_all(H5Fflush(file_, H5F_SCOPE_GLOBAL) >= 0, "cannot flush " + part);
  // H5Fclose is collective: after it every rank's data is in the file.
  const herr_t st = H5Fclose(file_);
  file_ = H5I_INVALID_HID;
  if (comm_.any(st < 0)) throw Error(ErrorKind::kIo, path_, "H5Fclose failed for " + part);
  comm_.barrier();
  std::string err;
  if (comm_.is_root()) {
    std::error_code ec;
    std::filesystem::rename(part, path_, ec);
    if (ec) err = "cannot rename " + part + " to its final name: " + ec.message();
  }
  // The broadcast also holds the other ranks until the rename is done.
  err = comm_.broadcast(err);
  if (!err.empty()) throw Error(ErrorKind::kIo, path_, err);
  committed_ = true;
  writing_ = false;
}

void H5File::require_writable(const std::string& what) const {
  if (file_ < 0) throw Error(ErrorKind::kIo, path_, what + ": the file is closed");
  if (!writing_) throw Error(ErrorKind::kIo, path_, what + ": the file is open read-only");
}

void H5File::fail(const std::string& what) const { throw Error(ErrorKind::kIo, path_, what); }

void H5File::check_all(bool ok, const std::string& what) {
  // A write fails on the ranks that hit the full disk only (the MPI-IO
  // aggregators): every rank must learn it, or the others would go on to the
  // next collective call and wait there forever.
  if (!comm_.any(!ok)) return;
  broken_ = true;
  fail(what + " (is the disk full, or a file-size limit reached?)");
}

// ----------------------------------------------------------------- objects --

bool H5File::exists(const std::string& object_path) const {
  if (file_ < 0) fail("exists " + object_path + ": the file is closed");
  if (object_path.empty() || object_path[0] != '/')
    fail("object paths must be absolute: '" + object_path + "'");
  // H5Lexists fails (rather than saying no) when a parent is missing, so walk down.
  std::size_t pos = 1;
  while (pos < object_path.size()) {
    std::size_t next = object_path.find('/', pos);
    if (next == std::string::npos) next = object_path.size();
    if (next > pos) {
      const std::string prefix = object_path.substr(0, next);
      const htri_t r = H5Lexists(file_, prefix.c_str(), H5P_DEFAULT);
      if (r < 0) fail("H5Lexists failed for " + prefix);
      if (r == 0) return false;
    }
    pos = next + 1;
  }
  return true;
}

std::vector<std::string> H5File::children(const std::string& group_path) const {
  if (!exists(group_path)) fail("no group " + group_path);
  const Hid g(H5Gopen2(file_, group_path.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail("H5Gopen2 failed for group " + group_path);
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
    static_cast<std::vector<std::string>*>(out)->emplace_back(name);
    return 0;
  };
  hsize_t idx = 0;
  if (H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, &idx, collect, &names) < 0)
    fail("H5Literate failed for group " + group_path);
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::uint64_t> H5File::shape(const std::string& dataset) const {
  if (!exists(dataset)) fail("no dataset " + dataset);
  const Hid d(H5Dopen2(file_, dataset.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.valid()) fail("H5Dopen2 failed for dataset " + dataset);
  const Hid s(H5Dget_space(d.get()), H5Sclose);
  const int rank = s.valid() ? H5Sget_simple_extent_ndims(s.get()) : -1;
  if (rank < 0) fail("H5Sget_simple_extent_ndims failed for dataset " + dataset);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(s.get(), dims.data(), nullptr) < 0)
    fail("H5Sget_simple_extent_dims failed for dataset " + dataset);
  return {dims.begin(), dims.end()};
}

void H5File::create_group(const std::string& group_path) {
  require_writable("create_group " + group_path);
  if (exists(group_path)) return;
  const Hid lcpl = intermediate_lcpl();
  const Hid g(H5Gcreate2(file_, group_path.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail("H5Gcreate2 failed for group " + group_path);
}

namespace {

/// Creates `path` (replacing an existing link), with parents; contiguous
/// unless `dcpl` says otherwise. Never writes fill values: every element is
/// written by the caller.
Hid create_dataset(const H5File& f, const std::string& path, hid_t type, hid_t space,
                   hid_t dcpl_in = H5P_DEFAULT) {
  if (f.exists(path) && H5Ldelete(f.id(), path.c_str(), H5P_DEFAULT) < 0)
    throw Error(ErrorKind::kIo, f.path(), "H5Ldelete failed for " + path);
  Hid own_dcpl;
  hid_t dcpl = dcpl_in;
  if (dcpl == H5P_DEFAULT) {
    own_dcpl = Hid(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    if (!own_dcpl.valid() || H5Pset_fill_time(own_dcpl.get(), H5D_FILL_TIME_NEVER) < 0)
      throw Error(ErrorKind::kIo, f.path(), "H5Pset_fill_time failed for dataset " + path);
    dcpl = own_dcpl.get();
  }
  const Hid lcpl = intermediate_lcpl();
  Hid d(H5Dcreate2(f.id(), path.c_str(), type, space, lcpl.get(), dcpl, H5P_DEFAULT), H5Dclose);
  if (!d.valid()) throw Error(ErrorKind::kIo, f.path(), "H5Dcreate2 failed for dataset " + path);
  return d;
}

Hid open_dataset(const H5File& f, const std::string& path) {
  if (!f.exists(path)) throw Error(ErrorKind::kIo, f.path(), "no dataset " + path);
  Hid d(H5Dopen2(f.id(), path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.valid()) throw Error(ErrorKind::kIo, f.path(), "H5Dopen2 failed for dataset " + path);
  return d;
}

/// Number of elements of a 1-D dataset (fails for other ranks).
hsize_t length_1d(const H5File& f, hid_t dset, const std::string& path) {
  const Hid s(H5Dget_space(dset), H5Sclose);
  if (!s.valid() || H5Sget_simple_extent_ndims(s.get()) != 1)
    throw Error(ErrorKind::kIo, f.path(), "dataset " + path + " is not one-dimensional");
  hsize_t n = 0;
  H5Sget_simple_extent_dims(s.get(), &n, nullptr);
  return n;
}

}  // namespace

// -------------------------------------------------------------- attributes --

void H5File::write_numeric_attribute(const std::string& object, const std::string& name,
                                     hid_t mem_type, hid_t file_type, std::size_t count,
                                     const void* data, bool scalar) {
  require_writable("write attribute " + name + " on " + object);
  if (!exists(object)) fail("no object " + object + " for attribute " + name);
  const Hid obj(H5Oopen(file_, object.c_str(), H5P_DEFAULT), H5Oclose);
  if (!obj.valid()) fail("H5Oopen failed for " + object);
  const htri_t had = H5Aexists(obj.get(), name.c_str());
  if (had < 0 || (had > 0 && H5Adelete(obj.get(), name.c_str()) < 0))
    fail("cannot replace attribute " + name + " on " + object);
  const hsize_t n = count;
  // An empty array has a null dataspace (a zero-length simple one is not
  // portable for attributes).
  const Hid space(scalar ? H5Screate(H5S_SCALAR)
                         : (n == 0 ? H5Screate(H5S_NULL) : H5Screate_simple(1, &n, nullptr)),
                  H5Sclose);
  if (!space.valid()) fail("H5Screate failed for attribute " + name + " on " + object);
  const Hid attr(H5Acreate2(obj.get(), name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                 H5Aclose);
  if (!attr.valid()) fail("H5Acreate2 failed for attribute " + name + " on " + object);
  check_all(!(scalar || n > 0) || H5Awrite(attr.get(), mem_type, data) >= 0,
            "cannot write attribute " + name + " on " + object);
}

void H5File::write_string_attribute(const std::string& object, const std::string& name,
                                    const std::vector<std::string>& values, bool scalar) {
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& v : values) ptrs.push_back(v.c_str());
  const Hid type = vl_string_type();
  write_numeric_attribute(object, name, type.get(), type.get(), values.size(),
                          ptrs.empty() ? nullptr : static_cast<const void*>(ptrs.data()), scalar);
}

void H5File::write_attribute(const std::string& object, const std::string& name, double value) {
  write_numeric_attribute(object, name, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, 1, &value, true);
}
void H5File::write_attribute(const std::string& object, const std::string& name, std::int64_t value) {
  write_numeric_attribute(object, name, H5T_NATIVE_INT64, H5T_STD_I64LE, 1, &value, true);
}
void H5File::write_attribute(const std::string& object, const std::string& name, int value) {
  write_attribute(object, name, static_cast<std::int64_t>(value));
}
void H5File::write_attribute(const std::string& object, const std::string& name, std::uint32_t value) {
  write_numeric_attribute(object, name, H5T_NATIVE_UINT32, H5T_STD_U32LE, 1, &value, true);
}
void H5File::write_attribute(const std::string& object, const std::string& name,
                             const std::string& value) {
  write_string_attribute(object, name, {value}, true);
}
void H5File::write_attribute(const std::string& object, const std::string& name, const char* value) {
  write_string_attribute(object, name, {std::string(value)}, true);
}
void H5File::write_attribute(const std::string& object, const std::string& name,
                             const std::vector<double>& values) {
  write_numeric_attribute(object, name, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, values.size(),
                          values.data(), false);
}
void H5File::write_attribute(const std::string& object, const std::string& name,
                             const std::vector<std::int64_t>& values) {
  write_numeric_attribute(object, name, H5T_NATIVE_INT64, H5T_STD_I64LE, values.size(),
                          values.data(), false);
}
void H5File::write_attribute(const std::string& object, const std::string& name,
                             const std::vector<std::string>& values) {
  write_string_attribute(object, name, values, false);
}

bool H5File::has_attribute(const std::string& object, const std::string& name) const {
  if (!exists(object)) return false;
  const htri_t r = H5Aexists_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT);
  if (r < 0) fail("H5Aexists_by_name failed for attribute " + name + " on " + object);
  return r > 0;
}

namespace {

/// An open attribute with its element count and type class, or an Error.
struct OpenAttribute {
  Hid attr;
  Hid type;
  Hid space;
  hssize_t count = 0;
  H5T_class_t type_class = H5T_NO_CLASS;
  bool scalar = false;
};

OpenAttribute open_attribute(const H5File& f, const std::string& object, const std::string& name) {
  if (!f.has_attribute(object, name))
    throw Error(ErrorKind::kIo, f.path(), "no attribute " + name + " on " + object);
  OpenAttribute a;
  a.attr = Hid(H5Aopen_by_name(f.id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
               H5Aclose);
  if (!a.attr.valid())
    throw Error(ErrorKind::kIo, f.path(), "H5Aopen_by_name failed for attribute " + name + " on " + object);
  a.type = Hid(H5Aget_type(a.attr.get()), H5Tclose);
  a.space = Hid(H5Aget_space(a.attr.get()), H5Sclose);
  if (!a.type.valid() || !a.space.valid())
    throw Error(ErrorKind::kIo, f.path(), "cannot inspect attribute " + name + " on " + object);
  a.count = H5Sget_simple_extent_npoints(a.space.get());
  a.type_class = H5Tget_class(a.type.get());
  a.scalar = H5Sget_simple_extent_type(a.space.get()) == H5S_SCALAR;
  return a;
}

template <class T>
std::vector<T> read_numeric(const H5File& f, const std::string& object, const std::string& name,
                            hid_t mem_type, bool integers_only) {
  const OpenAttribute a = open_attribute(f, object, name);
  const bool numeric = a.type_class == H5T_INTEGER || (!integers_only && a.type_class == H5T_FLOAT);
  if (!numeric)
    throw Error(ErrorKind::kIo, f.path(),
                "attribute " + name + " on " + object + " is not " +
                    (integers_only ? "an integer" : "a number"));
  std::vector<T> out(static_cast<std::size_t>(std::max<hssize_t>(a.count, 0)));
  if (!out.empty() && H5Aread(a.attr.get(), mem_type, out.data()) < 0)
    throw Error(ErrorKind::kIo, f.path(), "H5Aread failed for attribute " + name + " on " + object);
  return out;
}

}  // namespace

double H5File::read_attribute_double(const std::string& object, const std::string& name) const {
  const auto v = read_numeric<double>(*this, object, name, H5T_NATIVE_DOUBLE, false);
  if (v.size() != 1) fail("attribute " + name + " on " + object + " is not a single value");
  return v[0];
}
std::int64_t H5File::read_attribute_int(const std::string& object, const std::string& name) const {
  const auto v = read_numeric<std::int64_t>(*this, object, name, H5T_NATIVE_INT64, true);
  if (v.size() != 1) fail("attribute " + name + " on " + object + " is not a single value");
  return v[0];
}
std::vector<double> H5File::read_attribute_doubles(const std::string& object,
                                                   const std::string& name) const {
  return read_numeric<double>(*this, object, name, H5T_NATIVE_DOUBLE, false);
}
std::vector<std::int64_t> H5File::read_attribute_ints(const std::string& object,
                                                      const std::string& name) const {
  return read_numeric<std::int64_t>(*this, object, name, H5T_NATIVE_INT64, true);
}

std::vector<std::string> H5File::read_attribute_strings(const std::string& object,
                                                        const std::string& name) const {
  const OpenAttribute a = open_attribute(*this, object, name);
  if (a.type_class != H5T_STRING) fail("attribute " + name + " on " + object + " is not a string");
  const std::size_t n = static_cast<std::size_t>(std::max<hssize_t>(a.count, 0));
  std::vector<std::string> out;
  out.reserve(n);
  if (n == 0) return out;
  const htri_t variable = H5Tis_variable_str(a.type.get());
  if (variable < 0) fail("H5Tis_variable_str failed for attribute " + name + " on " + object);
  if (variable > 0) {
    Hid mem(H5Tcopy(H5T_C_S1), H5Tclose);
    if (!mem.valid() || H5Tset_size(mem.get(), H5T_VARIABLE) < 0 ||
        H5Tset_cset(mem.get(), H5Tget_cset(a.type.get())) < 0)
      fail("cannot make a string type to read attribute " + name + " on " + object);
    std::vector<char*> bufs(n, nullptr);
    if (H5Aread(a.attr.get(), mem.get(), bufs.data()) < 0)
      fail("H5Aread failed for attribute " + name + " on " + object);
    for (char* b : bufs) out.emplace_back(b != nullptr ? b : "");
    H5Dvlen_reclaim(mem.get(), a.space.get(), H5P_DEFAULT, bufs.data());
  } else {
    // Fixed length (other writers): null- or space-padded, maybe not terminated.
    const std::size_t len = H5Tget_size(a.type.get());
    const Hid mem(H5Tcopy(a.type.get()), H5Tclose);
    std::vector<char> buf(n * len + 1, '\0');
    if (!mem.valid() || H5Aread(a.attr.get(), mem.get(), buf.data()) < 0)
      fail("H5Aread failed for attribute " + name + " on " + object);
    const bool space_padded = H5Tget_strpad(a.type.get()) == H5T_STR_SPACEPAD;
    for (std::size_t i = 0; i < n; ++i) {
      const char* s = buf.data() + i * len;
      std::string v(s, strnlen(s, len));
      if (space_padded) v.erase(v.find_last_not_of(' ') + 1);
      out.push_back(std::move(v));
    }
  }
  return out;
}

std::string H5File::read_attribute_string(const std::string& object, const std::string& name) const {
  auto v = read_attribute_strings(object, name);
  if (v.size() != 1) fail("attribute " + name + " on " + object + " is not a single string");
  return std::move(v[0]);
}

// ------------------------------------------------------------------ fields --

namespace {

/// The file and memory selections of this rank's owned block of field `f`:
/// file offset = global box.lo, memory = the owned values inside the ghosted
/// array, both (z, y, x). A rank that owns nothing selects nothing but still
/// takes part in the collective transfer.
struct FieldSelection {
  Hid file_space;
  Hid mem_space;
};

FieldSelection select_owned(const H5File& file, const std::string& dataset, const core::Field& f,
                            const core::Decomposition& dec) {
  const core::FieldLayout& L = f.layout();
  if (!(L.box == dec.local_box()))
    throw Error(ErrorKind::kIo, file.path(),
                "field for dataset " + dataset + " is not laid out on this decomposition");
  const std::array<int, 3> ge = dec.global_extent(L.centering);
  FieldSelection s;
  hsize_t gdims[3], mdims[3], fstart[3], mstart[3], count[3];
  bool empty = false;
  for (int d = 0; d < 3; ++d) {
    const int r = 2 - d;  // (z, y, x) order in the file and in memory
    gdims[r] = static_cast<hsize_t>(ge[d]);
    mdims[r] = static_cast<hsize_t>(L.extent(d));
    fstart[r] = static_cast<hsize_t>(L.box.lo[d]);
    mstart[r] = static_cast<hsize_t>(L.ghost[d]);
    count[r] = static_cast<hsize_t>(L.owned_extent[d]);
    if (L.owned_extent[d] <= 0) empty = true;
    if (L.box.lo[d] + L.owned_extent[d] > ge[d])
      throw Error(ErrorKind::kIo, file.path(),
                  "owned block of dataset " + dataset + " runs past the global extent");
  }
  s.file_space = Hid(H5Screate_simple(3, gdims, nullptr), H5Sclose);
  s.mem_space = Hid(H5Screate_simple(3, mdims, nullptr), H5Sclose);
  if (!s.file_space.valid() || !s.mem_space.valid())
    throw Error(ErrorKind::kIo, file.path(), "H5Screate_simple failed for dataset " + dataset);
  herr_t st = 0;
  if (empty) {
    st = std::min(H5Sselect_none(s.file_space.get()), H5Sselect_none(s.mem_space.get()));
  } else {
    st = std::min(H5Sselect_hyperslab(s.file_space.get(), H5S_SELECT_SET, fstart, nullptr, count, nullptr),
                  H5Sselect_hyperslab(s.mem_space.get(), H5S_SELECT_SET, mstart, nullptr, count, nullptr));
  }
  if (st < 0) throw Error(ErrorKind::kIo, file.path(), "H5Sselect_hyperslab failed for dataset " + dataset);
  return s;
}

void check_component(const H5File& file, const core::Field& f, int c, const std::string& dataset) {
  if (c < 0 || c >= f.num_components())
    throw Error(ErrorKind::kIo, file.path(),
                "component " + std::to_string(c) + " out of range for dataset " + dataset);
}

}  // namespace

void H5File::write_field(const std::string& dataset, const core::Field& f, int c,
                         const core::Decomposition& decomposition) {
  require_writable("write_field " + dataset);
  check_component(*this, f, c, dataset);
  const FieldSelection sel = select_owned(*this, dataset, f, decomposition);
  const Hid dset = create_dataset(*this, dataset, H5T_IEEE_F64LE, sel.file_space.get());
  const Hid dxpl = transfer_plist(true);
  const herr_t st = H5Dwrite(dset.get(), H5T_NATIVE_DOUBLE, sel.mem_space.get(), sel.file_space.get(), dxpl.get(),
               f.component(c));
  check_all(st >= 0, "cannot write dataset " + dataset);
}

void H5File::read_field(const std::string& dataset, core::Field& f, int c,
                        const core::Decomposition& decomposition) const {
  check_component(*this, f, c, dataset);
  const FieldSelection sel = select_owned(*this, dataset, f, decomposition);
  const Hid dset = open_dataset(*this, dataset);
  const std::array<int, 3> ge = decomposition.global_extent(f.layout().centering);
  const std::vector<std::uint64_t> expect{static_cast<std::uint64_t>(ge[2]),
                                          static_cast<std::uint64_t>(ge[1]),
                                          static_cast<std::uint64_t>(ge[0])};
  const std::vector<std::uint64_t> got = shape(dataset);
  if (got != expect)
    fail("dataset " + dataset + " has shape " + shape_text(got) + ", the field needs " +
         shape_text(expect));
  const Hid dxpl = transfer_plist(true);
  if (H5Dread(dset.get(), H5T_NATIVE_DOUBLE, sel.mem_space.get(), sel.file_space.get(), dxpl.get(),
              f.component(c)) < 0)
    fail("H5Dread failed for dataset " + dataset);
}

// ----------------------------------------------------- vectors and gathers --

template <class T>
void H5File::write_vector_impl(const std::string& dataset, const std::vector<T>& values) {
  require_writable("write_vector " + dataset);
  const hsize_t n = broadcast_u64(comm_, values.size());
  const Hid fspace(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (!fspace.valid()) fail("H5Screate_simple failed for dataset " + dataset);
  const Hid dset = create_dataset(*this, dataset, H5Types<T>::file(), fspace.get());
  if (n == 0) return;
  // Rank 0 writes everything, the others take part with empty selections.
  const bool root = comm_.is_root();
  const Hid mspace(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (!root) {
    H5Sselect_none(fspace.get());
    H5Sselect_none(mspace.get());
  }
  const Hid dxpl = transfer_plist(true);
  const herr_t st = H5Dwrite(dset.get(), H5Types<T>::mem(), mspace.get(), fspace.get(), dxpl.get(),
               root ? buffer_of(values) : static_cast<const void*>(&g_dummy));
  check_all(st >= 0, "cannot write dataset " + dataset);
}

template <class T>
std::vector<T> H5File::read_vector_impl(const std::string& dataset) const {
  const Hid dset = open_dataset(*this, dataset);
  std::vector<T> out(length_1d(*this, dset.get(), dataset));
  if (!out.empty() &&
      H5Dread(dset.get(), H5Types<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail("H5Dread failed for dataset " + dataset);
  return out;
}

void H5File::write_vector(const std::string& dataset, const std::vector<double>& values) {
  write_vector_impl(dataset, values);
}
void H5File::write_vector(const std::string& dataset, const std::vector<std::int64_t>& values) {
  write_vector_impl(dataset, values);
}
std::vector<double> H5File::read_vector_double(const std::string& dataset) const {
  return read_vector_impl<double>(dataset);
}
std::vector<std::int64_t> H5File::read_vector_int(const std::string& dataset) const {
  return read_vector_impl<std::int64_t>(dataset);
}

template <class T>
void H5File::write_gathered_impl(const std::string& dataset, const std::vector<T>& local) {
  require_writable("write_gathered " + dataset);
  const std::vector<std::int64_t> counts =
      all_gather_i64(comm_, static_cast<std::int64_t>(local.size()));
  std::int64_t offset = 0, total = 0;
  for (int r = 0; r < static_cast<int>(counts.size()); ++r) {
    if (r < comm_.rank()) offset += counts[static_cast<std::size_t>(r)];
    total += counts[static_cast<std::size_t>(r)];
  }
  const hsize_t n = static_cast<hsize_t>(total);
  const Hid fspace(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (!fspace.valid()) fail("H5Screate_simple failed for dataset " + dataset);
  const Hid dset = create_dataset(*this, dataset, H5Types<T>::file(), fspace.get());
  write_attribute(dataset, "rankCounts", counts);
  if (total == 0) return;
  const hsize_t start = static_cast<hsize_t>(offset), m = local.size();
  const Hid mspace(H5Screate_simple(1, &m, nullptr), H5Sclose);
  if (m == 0) {
    H5Sselect_none(fspace.get());
    H5Sselect_none(mspace.get());
  } else if (H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &start, nullptr, &m, nullptr) < 0) {
    fail("H5Sselect_hyperslab failed for dataset " + dataset);
  }
  const Hid dxpl = transfer_plist(true);
  const herr_t st = H5Dwrite(dset.get(), H5Types<T>::mem(), mspace.get(), fspace.get(), dxpl.get(),
               buffer_of(local));
  check_all(st >= 0, "cannot write dataset " + dataset);
}

std::vector<std::int64_t> H5File::gathered_counts(const std::string& dataset) const {
  if (!has_attribute(dataset, "rankCounts"))
    fail("dataset " + dataset + " is not gathered data (no rankCounts attribute)");
  return read_attribute_ints(dataset, "rankCounts");
}

template <class T>
std::vector<T> H5File::read_gathered_impl(const std::string& dataset) const {
  const std::vector<std::int64_t> counts = gathered_counts(dataset);
  const int ranks = comm_.size();
  if (static_cast<int>(counts.size()) != ranks)
    fail("gathered dataset " + dataset + " was written by " + std::to_string(counts.size()) +
         " ranks, this run has " + std::to_string(ranks) + ": restart with " +
         std::to_string(counts.size()) + " ranks");
  std::int64_t offset = 0, total = 0;
  for (int r = 0; r < ranks; ++r) {
    if (r < comm_.rank()) offset += counts[static_cast<std::size_t>(r)];
    total += counts[static_cast<std::size_t>(r)];
  }
  const Hid dset = open_dataset(*this, dataset);
  if (length_1d(*this, dset.get(), dataset) != static_cast<hsize_t>(total))
    fail("gathered dataset " + dataset + " is shorter or longer than its rankCounts say");
  std::vector<T> out(static_cast<std::size_t>(counts[static_cast<std::size_t>(comm_.rank())]));
  if (total == 0) return out;
  const hsize_t n = static_cast<hsize_t>(total), start = static_cast<hsize_t>(offset),
                m = out.size();
  const Hid fspace(H5Screate_simple(1, &n, nullptr), H5Sclose);
  const Hid mspace(H5Screate_simple(1, &m, nullptr), H5Sclose);
  if (m == 0) {
    H5Sselect_none(fspace.get());
    H5Sselect_none(mspace.get());
  } else if (H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &start, nullptr, &m, nullptr) < 0) {
    fail("H5Sselect_hyperslab failed for dataset " + dataset);
  }
  const Hid dxpl = transfer_plist(true);
  if (H5Dread(dset.get(), H5Types<T>::mem(), mspace.get(), fspace.get(), dxpl.get(), buffer_of(out)) < 0)
    fail("H5Dread failed for dataset " + dataset);
  return out;
}

void H5File::write_gathered(const std::string& dataset, const std::vector<double>& local) {
  write_gathered_impl(dataset, local);
}
void H5File::write_gathered(const std::string& dataset, const std::vector<std::int64_t>& local) {
  write_gathered_impl(dataset, local);
}
std::vector<double> H5File::read_gathered(const std::string& dataset) const {
  return read_gathered_impl<double>(dataset);
}
std::vector<std::int64_t> H5File::read_gathered_int(const std::string& dataset) const {
  return read_gathered_impl<std::int64_t>(dataset);
}

// ------------------------------------------------------------------ series --

void H5File::create_series(const std::string& dataset) {
  require_writable("create_series " + dataset);
  const hsize_t zero = 0, unlimited = H5S_UNLIMITED, chunk = kSeriesChunk;
  const Hid space(H5Screate_simple(1, &zero, &unlimited), H5Sclose);
  const Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (!space.valid() || !dcpl.valid() || H5Pset_chunk(dcpl.get(), 1, &chunk) < 0 ||
      H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER) < 0)
    fail("cannot set up extendable dataset " + dataset);
  const Hid dset = create_dataset(*this, dataset, H5T_IEEE_F64LE, space.get(), dcpl.get());
}

void H5File::append_series(const std::string& dataset, const std::vector<double>& values) {
  require_writable("append_series " + dataset);
  const Hid dset = open_dataset(*this, dataset);
  const hsize_t old = length_1d(*this, dset.get(), dataset);
  const hsize_t m = broadcast_u64(comm_, values.size());
  if (m == 0) return;
  const hsize_t grown = old + m;
  // H5Dset_extent is collective; it fails for a dataset that is not extendable.
  if (H5Dset_extent(dset.get(), &grown) < 0)
    fail("H5Dset_extent failed for dataset " + dataset + " (made by create_series?)");
  const Hid fspace(H5Dget_space(dset.get()), H5Sclose);
  const Hid mspace(H5Screate_simple(1, &m, nullptr), H5Sclose);
  if (!fspace.valid() || !mspace.valid()) fail("cannot get the dataspace of " + dataset);
  const bool root = comm_.is_root();
  if (root) {
    if (H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &old, nullptr, &m, nullptr) < 0)
      fail("H5Sselect_hyperslab failed for dataset " + dataset);
  } else {
    H5Sselect_none(fspace.get());
    H5Sselect_none(mspace.get());
  }
  const Hid dxpl = transfer_plist(true);
  const herr_t st = H5Dwrite(dset.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), dxpl.get(),
               root ? buffer_of(values) : static_cast<const void*>(&g_dummy));
  check_all(st >= 0, "cannot write dataset " + dataset);
}

}  // namespace fluctus::io
