#include "fluctus/io/checkpoint.hpp"

#include <hdf5.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <system_error>

#include "fluctus/core/error.hpp"

namespace fluctus::io {

namespace {

constexpr const char* kGroup = "/checkpoint";
constexpr const char* kFormat = "fluctus-checkpoint";
constexpr std::int64_t kFormatVersion = 1;
constexpr const char* kPrefix = "checkpoint_";
constexpr const char* kSuffix = ".h5";

void check_component_name(const std::string& path, const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    throw Error(ErrorKind::kIo, path, "invalid checkpoint component name '" + name + "'");
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + '\n';
  return s;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) v.push_back(line);
  return v;
}

}  // namespace

std::string checkpoint_path(const std::string& dir, std::int64_t step) {
  char digits[32];
  std::snprintf(digits, sizeof digits, "%08lld", static_cast<long long>(step));
  return (dir.empty() ? std::string() : dir + "/") + kPrefix + digits + kSuffix;
}

std::int64_t checkpoint_step(const std::string& path) {
  const std::string name = std::filesystem::path(path).filename().string();
  const std::string prefix = kPrefix, suffix = kSuffix;
  if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return -1;
  const char* first = name.data() + prefix.size();
  const char* last = name.data() + name.size() - suffix.size();
  std::int64_t step = -1;
  const auto [end, ec] = std::from_chars(first, last, step);
  if (ec != std::errc() || end != last || step < 0) return -1;
  return step;
}

std::vector<std::string> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<std::int64_t, std::string>> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string name = entry.path().filename().string();
    const std::int64_t s = checkpoint_step(name);
    if (s >= 0) found.emplace_back(s, (dir.empty() ? std::string() : dir + "/") + name);
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  out.reserve(found.size());
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

// ------------------------------------------------------------------ writer --

CheckpointWriter::CheckpointWriter(const std::string& dir, const CheckpointInfo& info,
                                   const RunInfo& run, core::Comm comm)
    : info_(info), file_(H5File::create(checkpoint_path(dir, info.step), comm)) {
  info_.ranks = comm.size();
  RunInfo r = run;
  r.ranks = info_.ranks;
  write_run_attributes(file_, r, "/");
  file_.create_group(kGroup);
  file_.write_attribute(kGroup, "format", kFormat);
  file_.write_attribute(kGroup, "formatVersion", kFormatVersion);
  file_.write_attribute(kGroup, "step", info_.step);
  file_.write_attribute(kGroup, "time", info_.time);
  file_.write_attribute(kGroup, "dt", info_.dt);
  file_.write_attribute(kGroup, "seed", info_.seed);
  file_.write_attribute(kGroup, "ranks", static_cast<std::int64_t>(info_.ranks));
  file_.write_attribute(kGroup, "deck", info_.deck);
  if (!info_.run_id.empty()) file_.write_attribute(kGroup, "runId", info_.run_id);
}

std::string CheckpointWriter::group(const std::string& component) {
  check_component_name(file_.path(), component);
  const std::string g = std::string(kGroup) + "/" + component;
  file_.create_group(g);
  return g;
}

void CheckpointWriter::write_series(const TimeSeries& series) {
  series.write(file_, group("diagnostics"));
}

std::string CheckpointWriter::commit() {
  file_.commit();
  return file_.path();
}

// ------------------------------------------------------------------ reader --

std::string CheckpointReader::group(const std::string& component) const {
  check_component_name(file_.path(), component);
  const std::string g = std::string(kGroup) + "/" + component;
  if (!file_.exists(g))
    throw Error(ErrorKind::kIo, file_.path(), "checkpoint has no component '" + component + "'");
  return g;
}

bool CheckpointReader::has(const std::string& component) const {
  check_component_name(file_.path(), component);
  return file_.exists(std::string(kGroup) + "/" + component);
}

TimeSeries CheckpointReader::read_series() const {
  if (!has("diagnostics")) return TimeSeries();
  return TimeSeries::read(file_, group("diagnostics"));
}

CheckpointReader open_checkpoint(const std::string& path, core::Comm comm) {
  // Rank 0 decides, so every rank throws the same error (or none does).
  std::string verdict;
  if (comm.is_root()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      verdict = "cannot restart: checkpoint file does not exist";
    } else {
      H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
      if (H5Fis_hdf5(path.c_str()) <= 0) verdict = "cannot restart: not an HDF5 file, so not a fluctus checkpoint";
    }
  }
  verdict = comm.broadcast(verdict);
  if (!verdict.empty()) throw Error(ErrorKind::kIo, path, verdict);

  H5File f = H5File::open(path, comm);
  if (!f.exists(kGroup) || !f.has_attribute(kGroup, "format") ||
      f.read_attribute_string(kGroup, "format") != kFormat)
    throw Error(ErrorKind::kIo, path,
                "cannot restart: not a fluctus checkpoint (no /checkpoint group with format=" +
                    std::string(kFormat) + ")");
  const std::int64_t version = f.read_attribute_int(kGroup, "formatVersion");
  if (version != kFormatVersion)
    throw Error(ErrorKind::kIo, path,
                "cannot restart: checkpoint format version " + std::to_string(version) +
                    ", this fluctus reads version " + std::to_string(kFormatVersion));
  CheckpointInfo info;
  info.step = f.read_attribute_int(kGroup, "step");
  info.time = f.read_attribute_double(kGroup, "time");
  info.dt = f.read_attribute_double(kGroup, "dt");
  info.seed = static_cast<std::uint32_t>(f.read_attribute_int(kGroup, "seed"));
  info.ranks = static_cast<int>(f.read_attribute_int(kGroup, "ranks"));
  info.deck = f.read_attribute_string(kGroup, "deck");
  if (f.has_attribute(kGroup, "runId")) info.run_id = f.read_attribute_string(kGroup, "runId");
  return CheckpointReader(std::move(f), std::move(info));
}

// ---------------------------------------------------------------- rotation --

std::string checkpoint_run_id(const std::string& path) {
  try {
#if FLUCTUS_HAVE_MPI
    const H5File f = H5File::open(path, core::Comm(MPI_COMM_SELF));
#else
    const H5File f = H5File::open(path, core::Comm::world());
#endif
    return f.has_attribute(kGroup, "runId") ? f.read_attribute_string(kGroup, "runId") : std::string();
  } catch (const Error&) {
    return {};
  }
}

CheckpointRotation::CheckpointRotation(std::string dir, int keep, core::Comm comm, std::string run_id)
    : dir_(std::move(dir)), keep_(keep), comm_(comm) {
  if (keep_ < 1)
    throw Error(ErrorKind::kConfig, "CheckpointRotation",
                "keep must be at least 1, not " + std::to_string(keep_));
  // Checkpoints of an earlier part of this run (before a restart) in the
  // same directory count towards `keep`; another run's are not ours to delete.
  std::vector<std::string> mine;
  if (comm_.is_root())
    for (std::string& f : list_checkpoints(dir_))
      if (run_id.empty() || checkpoint_run_id(f) == run_id) mine.push_back(std::move(f));
  files_ = split_lines(comm_.broadcast(comm_.is_root() ? join(mine) : std::string()));
}

void CheckpointRotation::add(const std::string& path) {
  const std::int64_t step = checkpoint_step(path);
  if (step < 0)
    throw Error(ErrorKind::kIo, path, "not a checkpoint file name (checkpoint_<step>.h5)");
  // A rewritten step replaces its entry.
  files_.erase(std::remove_if(files_.begin(), files_.end(),
                              [&](const std::string& f) { return checkpoint_step(f) == step; }),
               files_.end());
  files_.push_back(path);
  std::sort(files_.begin(), files_.end(), [](const std::string& a, const std::string& b) {
    return checkpoint_step(a) < checkpoint_step(b);
  });
  std::string err;
  // The oldest first, never the one just written (a restarted run's later
  // checkpoints of its first part sort after it and go once they are surplus).
  for (auto it = files_.begin(); static_cast<int>(files_.size()) > keep_ && it != files_.end();) {
    if (*it == path) {
      ++it;
      continue;
    }
    if (comm_.is_root() && err.empty()) {
      std::error_code ec;
      std::filesystem::remove(*it, ec);
      if (ec) err = "cannot delete old checkpoint " + *it + ": " + ec.message();
    }
    it = files_.erase(it);
  }
  err = comm_.broadcast(err);
  if (!err.empty()) throw Error(ErrorKind::kIo, dir_, err);
}

}  // namespace fluctus::io
