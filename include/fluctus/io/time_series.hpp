/// \file time_series.hpp
/// \brief Diagnostics time series: named columns of doubles kept in memory and
/// written as extendable HDF5 datasets.
///
/// Design: the diagnostics file `<dir>/<run.name>_diagnostics.h5` is rewritten whole from
/// memory at each output, through H5File's partial-name + rename path, so a
/// killed run never leaves a truncated file; the checkpoint holds the same
/// TimeSeries (CheckpointWriter::write_series) so a restarted run continues it.
/// Layout of a written series (group `g`, default "/diagnostics"):
///
///     g                 attributes columns = ["step", "time", obs...] (strings),
///                       rows (int64)
///     g/<column>        float64, shape (rows,), maxshape (unlimited,), chunked
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"

namespace fluctus::io {

/// \brief Rows of (step, time, observables...) in memory, replicated on every rank.
class TimeSeries {
 public:
  /// \brief The two fixed columns, "step" and "time".
  TimeSeries();
  /// \brief The fixed columns followed by `observables`, in that order.
  explicit TimeSeries(const std::vector<std::string>& observables);

  /// \brief Registers an observable column. Rows added earlier get NaN in it.
  /// \throws Error if the name is taken, empty, or contains '/'.
  void add_column(const std::string& name);
  /// \brief True if a column of that name exists.
  [[nodiscard]] bool has_column(const std::string& name) const;
  /// \brief Appends a row; `values` holds one value per observable, in column order.
  void add_row(std::int64_t step, double time, const std::vector<double>& values);
  /// \brief Appends a row from (name, value) pairs, registering new names as
  /// columns; observables that are absent get NaN.
  void add_named_row(std::int64_t step, double time,
                     const std::vector<std::pair<std::string, double>>& values);
  /// \brief Same as add_named_row. (A one-element braced list is ambiguous
  /// between the add_row overloads: spell out the vector type then.)
  void add_row(std::int64_t step, double time,
               const std::vector<std::pair<std::string, double>>& values) {
    add_named_row(step, time, values);
  }
  /// \brief Drops every row with a step greater than `step` (restart from an earlier state).
  void truncate_after(std::int64_t step);

  [[nodiscard]] std::size_t num_rows() const { return columns_.empty() ? 0 : columns_[0].size(); }
  [[nodiscard]] std::size_t num_columns() const { return names_.size(); }
  /// \brief Column names: "step", "time", then the observables.
  [[nodiscard]] const std::vector<std::string>& names() const { return names_; }
  /// \brief The values of a column. \throws Error if there is no such column.
  [[nodiscard]] const std::vector<double>& column(const std::string& name) const;

  /// \brief Writes every column as an extendable dataset under `group` (created). Collective.
  void write(H5File& file, const std::string& group = "/diagnostics") const;
  /// \brief Reads a series written by write(). Collective.
  /// \throws Error(kIo) when the group is missing or its columns disagree in length.
  [[nodiscard]] static TimeSeries read(const H5File& file, const std::string& group = "/diagnostics");

  friend bool operator==(const TimeSeries&, const TimeSeries&) = default;

 private:
  [[nodiscard]] int index_of(const std::string& name) const;

  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;
};

/// \brief Writes `path` (e.g. `<dir>/<run.name>_diagnostics.h5`) from scratch: the run
/// attributes on "/" and the series under "/diagnostics", through the
/// partial-name + rename path. Collective.
void write_diagnostics_file(const std::string& path, const TimeSeries& series, const RunInfo& info,
                            core::Comm comm);

}  // namespace fluctus::io
