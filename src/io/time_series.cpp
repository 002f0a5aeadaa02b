#include "fluctus/io/time_series.hpp"

#include <algorithm>
#include <limits>

#include "fluctus/core/error.hpp"

namespace fluctus::io {

namespace {
constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();
}

TimeSeries::TimeSeries() : names_{"step", "time"}, columns_(2) {}

TimeSeries::TimeSeries(const std::vector<std::string>& observables) : TimeSeries() {
  for (const auto& n : observables) add_column(n);
}

int TimeSeries::index_of(const std::string& name) const {
  const auto it = std::find(names_.begin(), names_.end(), name);
  return it == names_.end() ? -1 : static_cast<int>(it - names_.begin());
}

bool TimeSeries::has_column(const std::string& name) const { return index_of(name) >= 0; }

void TimeSeries::add_column(const std::string& name) {
  // Column names become dataset names: no empty names, no path separators.
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    throw Error(ErrorKind::kRuntime, "TimeSeries", "invalid column name '" + name + "'");
  if (has_column(name))
    throw Error(ErrorKind::kRuntime, "TimeSeries", "column '" + name + "' exists already");
  names_.push_back(name);
  columns_.emplace_back(num_rows(), kMissing);
}

void TimeSeries::add_row(std::int64_t step, double time, const std::vector<double>& values) {
  if (values.size() + 2 != names_.size())
    throw Error(ErrorKind::kRuntime, "TimeSeries",
                "row of " + std::to_string(values.size()) + " observables, the series has " +
                    std::to_string(names_.size() - 2));
  columns_[0].push_back(static_cast<double>(step));
  columns_[1].push_back(time);
  for (std::size_t i = 0; i < values.size(); ++i) columns_[i + 2].push_back(values[i]);
}

void TimeSeries::add_named_row(std::int64_t step, double time,
                               const std::vector<std::pair<std::string, double>>& values) {
  std::vector<double> row(names_.size() - 2, kMissing);
  for (const auto& [name, v] : values) {
    if (name == "step" || name == "time")
      throw Error(ErrorKind::kRuntime, "TimeSeries", "observable named '" + name + "' is reserved");
    int c = index_of(name);
    if (c < 0) {
      add_column(name);
      row.push_back(kMissing);
      c = static_cast<int>(names_.size()) - 1;
    }
    row[static_cast<std::size_t>(c - 2)] = v;
  }
  add_row(step, time, row);
}

void TimeSeries::truncate_after(std::int64_t step) {
  std::size_t keep = 0;
  while (keep < num_rows() && columns_[0][keep] <= static_cast<double>(step)) ++keep;
  for (auto& c : columns_) c.resize(keep);
}

const std::vector<double>& TimeSeries::column(const std::string& name) const {
  const int c = index_of(name);
  if (c < 0) throw Error(ErrorKind::kRuntime, "TimeSeries", "no column '" + name + "'");
  return columns_[static_cast<std::size_t>(c)];
}

void TimeSeries::write(H5File& file, const std::string& group) const {
  file.create_group(group);
  file.write_attribute(group, "columns", names_);
  file.write_attribute(group, "rows", static_cast<std::int64_t>(num_rows()));
  for (std::size_t c = 0; c < names_.size(); ++c) {
    const std::string ds = group + "/" + names_[c];
    file.create_series(ds);
    file.append_series(ds, columns_[c]);
  }
}

TimeSeries TimeSeries::read(const H5File& file, const std::string& group) {
  if (!file.exists(group) || !file.has_attribute(group, "columns"))
    throw Error(ErrorKind::kIo, file.path(), "no time series in " + group);
  const std::vector<std::string> names = file.read_attribute_strings(group, "columns");
  if (names.size() < 2 || names[0] != "step" || names[1] != "time")
    throw Error(ErrorKind::kIo, file.path(),
                "time series in " + group + " does not start with the columns step, time");
  TimeSeries ts;
  for (std::size_t c = 2; c < names.size(); ++c) ts.add_column(names[c]);
  for (std::size_t c = 0; c < names.size(); ++c) {
    ts.columns_[c] = file.read_vector_double(group + "/" + names[c]);
    if (ts.columns_[c].size() != ts.columns_[0].size())
      throw Error(ErrorKind::kIo, file.path(),
                  "time series column " + group + "/" + names[c] + " has " +
                      std::to_string(ts.columns_[c].size()) + " rows, step has " +
                      std::to_string(ts.columns_[0].size()));
  }
  return ts;
}

void write_diagnostics_file(const std::string& path, const TimeSeries& series, const RunInfo& info,
                            core::Comm comm) {
  H5File f = H5File::create(path, comm);
  write_run_attributes(f, info, "/");
  series.write(f, "/diagnostics");
  f.commit();
}

}  // namespace fluctus::io
