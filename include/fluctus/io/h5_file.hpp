/// \file h5_file.hpp
/// \brief An HDF5 file opened collectively by every rank of a communicator
/// (MPI-IO), written under a temporary name and renamed when complete.
///
/// File layout chosen for fluctus: ONE FILE PER OUTPUT STEP. Field output of
/// step N goes to `<dir>/<prefix>_<N padded to 8>.h5` (openPMD 1.1.0
/// "fileBased" iteration encoding, see output.hpp), diagnostics time series to
/// `<dir>/diagnostics.h5` (rewritten whole at each output, see time_series.hpp),
/// and restart state to `<dir>/checkpoint_<N padded to 8>.h5` (checkpoint.hpp).
/// Every one of them is written through H5File::create, i.e. under
/// `path + ".part"` and renamed by commit(), so a final name only ever names a
/// complete file.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"

namespace fluctus::io {

/// \brief RAII handle on an HDF5 file shared by all ranks of `comm`.
///
/// A file created for writing lives at `path + ".part"` until commit(), which
/// closes it and renames it to `path` (rank 0, after every rank has closed):
/// a run killed at any moment never leaves a truncated file under a final name.
/// Destroying an uncommitted file removes the partial file.
///
/// Every call is collective unless it says otherwise (HDF5 needs every
/// metadata change made by all ranks with the same arguments; the destructor
/// closes the file, which is collective too, so destroy H5Files in the same
/// order on every rank). Paths inside the file are absolute
/// ("/data/100/meshes/rho"); missing parent groups are created. Writing an
/// attribute or dataset that exists replaces it.
///
/// Every failing HDF5 call throws fluctus::Error(ErrorKind::kIo, path(),
/// "<what failed> <object>"); HDF5's own error printing is switched off.
/// Strings are stored as variable-length UTF-8 (h5py reads them as `str`);
/// numbers as little-endian IEEE doubles, int64 or uint32.
class H5File {
 public:
  /// \brief Creates (truncates) `partial_name(path)` for writing; creates the
  /// parent directory if needed.
  [[nodiscard]] static H5File create(const std::string& path, core::Comm comm);
  /// \brief Opens an existing file read-only.
  /// \throws Error(kIo, path, "cannot open: file does not exist") when there is no such file.
  [[nodiscard]] static H5File open(const std::string& path, core::Comm comm);

  H5File(H5File&& o) noexcept;
  H5File& operator=(H5File&& o) noexcept;
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;
  ~H5File();

  /// \brief Closes the file and moves it to its final name (every rank closes,
  /// barrier, rank 0 renames, the others wait for it). A second commit does nothing.
  void commit();

  /// \brief The final name of the file.
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] core::Comm comm() const { return comm_; }
  [[nodiscard]] hid_t id() const { return file_; }
  /// \brief True for a file made by create() (and not yet committed).
  [[nodiscard]] bool writable() const { return writing_ && !committed_; }
  /// \brief True if the group or dataset `object_path` exists.
  [[nodiscard]] bool exists(const std::string& object_path) const;
  /// \brief Names of the links in a group, sorted by name.
  [[nodiscard]] std::vector<std::string> children(const std::string& group_path) const;
  /// \brief Shape of a dataset, slowest index first (z, y, x for fields).
  [[nodiscard]] std::vector<std::uint64_t> shape(const std::string& dataset) const;

  /// \brief Creates a group (and its parents); nothing happens if it exists.
  void create_group(const std::string& group_path);

  // Attributes on a group or dataset (which must exist). Same value on every rank.
  void write_attribute(const std::string& object, const std::string& name, double value);
  void write_attribute(const std::string& object, const std::string& name, std::int64_t value);
  /// \brief An int is stored as int64 (this overload only keeps `write_attribute(o, n, 3)` unambiguous).
  void write_attribute(const std::string& object, const std::string& name, int value);
  /// \brief Stored as uint32 (openPMD's type for `openPMDextension`; fluctus seeds).
  void write_attribute(const std::string& object, const std::string& name, std::uint32_t value);
  void write_attribute(const std::string& object, const std::string& name, const std::string& value);
  void write_attribute(const std::string& object, const std::string& name, const char* value);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<double>& values);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<std::int64_t>& values);
  /// \brief A 1-D attribute of variable-length UTF-8 strings (openPMD `axisLabels`).
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<std::string>& values);
  /// \brief True if `object` exists and carries attribute `name`.
  [[nodiscard]] bool has_attribute(const std::string& object, const std::string& name) const;
  /// \brief A scalar numeric attribute (integers are converted).
  [[nodiscard]] double read_attribute_double(const std::string& object, const std::string& name) const;
  /// \brief A scalar integer attribute (signed or unsigned).
  [[nodiscard]] std::int64_t read_attribute_int(const std::string& object, const std::string& name) const;
  /// \brief A string attribute, variable- or fixed-length.
  [[nodiscard]] std::string read_attribute_string(const std::string& object,
                                                  const std::string& name) const;
  [[nodiscard]] std::vector<double> read_attribute_doubles(const std::string& object,
                                                           const std::string& name) const;
  [[nodiscard]] std::vector<std::int64_t> read_attribute_ints(const std::string& object,
                                                              const std::string& name) const;
  [[nodiscard]] std::vector<std::string> read_attribute_strings(const std::string& object,
                                                                const std::string& name) const;

  /// \brief Writes component `c` of a distributed field as a dataset of the
  /// global shape (z, y, x) = decomposition.global_extent(centering), C order;
  /// each rank writes its owned part with one collective hyperslab write.
  void write_field(const std::string& dataset, const core::Field& f, int c,
                   const core::Decomposition& decomposition);
  /// \brief Reads this rank's owned part of a dataset written by write_field
  /// (any rank count may have written it). Ghost values are left alone.
  void read_field(const std::string& dataset, core::Field& f, int c,
                  const core::Decomposition& decomposition) const;

  /// \brief A small replicated 1-D dataset (the values of rank 0 are written).
  void write_vector(const std::string& dataset, const std::vector<double>& values);
  void write_vector(const std::string& dataset, const std::vector<std::int64_t>& values);
  /// \brief The whole 1-D dataset, on every rank.
  [[nodiscard]] std::vector<double> read_vector_double(const std::string& dataset) const;
  [[nodiscard]] std::vector<std::int64_t> read_vector_int(const std::string& dataset) const;
  /// \brief A 1-D dataset gathered from every rank in rank order (per-rank data
  /// of any length, zero included). The per-rank lengths are kept in the
  /// dataset's int64 attribute `rankCounts`.
  void write_gathered(const std::string& dataset, const std::vector<double>& local);
  void write_gathered(const std::string& dataset, const std::vector<std::int64_t>& local);
  /// \brief This rank's part of a gathered dataset (needs the same rank count
  /// as the writer; read_vector_* reads the whole of it on any rank count).
  [[nodiscard]] std::vector<double> read_gathered(const std::string& dataset) const;
  [[nodiscard]] std::vector<std::int64_t> read_gathered_int(const std::string& dataset) const;
  /// \brief The per-rank lengths of a gathered dataset, as written.
  [[nodiscard]] std::vector<std::int64_t> gathered_counts(const std::string& dataset) const;

  /// \brief Creates an extendable 1-D dataset (chunked, unlimited) of doubles, empty.
  void create_series(const std::string& dataset);
  /// \brief Appends values to an extendable dataset made by create_series
  /// (replicated: the values of rank 0 are written).
  void append_series(const std::string& dataset, const std::vector<double>& values);

 private:
  H5File(std::string path, core::Comm comm, hid_t file, bool writing);
  void close() noexcept;
  void require_writable(const std::string& what) const;
  [[noreturn]] void fail(const std::string& what) const;
  /// Throws on every rank (and marks the file broken) if `ok` is false on any.
  void check_all(bool ok, const std::string& what);

  template <class T>
  void write_vector_impl(const std::string& dataset, const std::vector<T>& values);
  template <class T>
  [[nodiscard]] std::vector<T> read_vector_impl(const std::string& dataset) const;
  template <class T>
  void write_gathered_impl(const std::string& dataset, const std::vector<T>& local);
  template <class T>
  [[nodiscard]] std::vector<T> read_gathered_impl(const std::string& dataset) const;
  void write_numeric_attribute(const std::string& object, const std::string& name, hid_t mem_type,
                               hid_t file_type, std::size_t count, const void* data, bool scalar);
  void write_string_attribute(const std::string& object, const std::string& name,
                              const std::vector<std::string>& values, bool scalar);

  std::string path_;
  core::Comm comm_;
  hid_t file_ = H5I_INVALID_HID;
  bool writing_ = false;
  bool committed_ = false;
  bool broken_ = false;  // a write failed (see close())
};

/// \brief The partial-file name used while `path` is being written (`path + ".part"`).
[[nodiscard]] std::string partial_name(const std::string& path);

}  // namespace fluctus::io
