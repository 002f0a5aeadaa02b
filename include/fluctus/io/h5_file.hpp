/// \file h5_file.hpp
/// \brief An HDF5 file opened collectively by every rank of a communicator
/// (MPI-IO), written under a temporary name and renamed when complete.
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
/// Every call is collective unless it says otherwise. Paths inside the file are
/// absolute ("/data/100/meshes/rho"); missing parent groups are created.
class H5File {
 public:
  /// \brief Creates (truncates) a file for writing.
  [[nodiscard]] static H5File create(const std::string& path, core::Comm comm);
  /// \brief Opens an existing file read-only.
  [[nodiscard]] static H5File open(const std::string& path, core::Comm comm);

  H5File(H5File&& o) noexcept;
  H5File& operator=(H5File&& o) noexcept;
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;
  ~H5File();

  /// \brief Closes the file and moves it to its final name.
  void commit();

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] core::Comm comm() const { return comm_; }
  [[nodiscard]] hid_t id() const { return file_; }
  [[nodiscard]] bool exists(const std::string& object_path) const;

  void create_group(const std::string& group_path);

  // Attributes on a group or dataset (which must exist). Same value on every rank.
  void write_attribute(const std::string& object, const std::string& name, double value);
  void write_attribute(const std::string& object, const std::string& name, std::int64_t value);
  void write_attribute(const std::string& object, const std::string& name, const std::string& value);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<double>& values);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<std::string>& values);
  [[nodiscard]] double read_attribute_double(const std::string& object, const std::string& name) const;
  [[nodiscard]] std::int64_t read_attribute_int(const std::string& object, const std::string& name) const;
  [[nodiscard]] std::string read_attribute_string(const std::string& object,
                                                  const std::string& name) const;
  [[nodiscard]] std::vector<double> read_attribute_doubles(const std::string& object,
                                                           const std::string& name) const;

  /// \brief Writes component `c` of a distributed field as a dataset of the
  /// global shape (z, y, x) = decomposition.global_extent(centering), C order;
  /// each rank writes its owned part with one collective hyperslab write.
  void write_field(const std::string& dataset, const core::Field& f, int c,
                   const core::Decomposition& decomposition);
  /// \brief Reads this rank's owned part of a dataset written by write_field.
  void read_field(const std::string& dataset, core::Field& f, int c,
                  const core::Decomposition& decomposition) const;

  /// \brief A small replicated 1-D dataset (the values of rank 0 are written).
  void write_vector(const std::string& dataset, const std::vector<double>& values);
  void write_vector(const std::string& dataset, const std::vector<std::int64_t>& values);
  [[nodiscard]] std::vector<double> read_vector_double(const std::string& dataset) const;
  [[nodiscard]] std::vector<std::int64_t> read_vector_int(const std::string& dataset) const;
  /// \brief A 1-D dataset gathered from every rank in rank order (per-rank data of any length).
  void write_gathered(const std::string& dataset, const std::vector<double>& local);
  /// \brief This rank's part of a gathered dataset (needs the same rank count as the writer).
  [[nodiscard]] std::vector<double> read_gathered(const std::string& dataset) const;

  /// \brief Creates an extendable 1-D dataset (chunked, unlimited) of doubles.
  void create_series(const std::string& dataset);
  /// \brief Appends values to an extendable dataset made by create_series.
  void append_series(const std::string& dataset, const std::vector<double>& values);

 private:
  H5File(std::string path, core::Comm comm, hid_t file, bool writing);
  void close() noexcept;

  std::string path_;
  core::Comm comm_;
  hid_t file_ = H5I_INVALID_HID;
  bool writing_ = false;
  bool committed_ = false;
};

/// \brief The partial-file name used while `path` is being written.
[[nodiscard]] std::string partial_name(const std::string& path);

}  // namespace fluctus::io
