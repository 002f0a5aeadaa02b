/// \file checkpoint.hpp
/// \brief Checkpoint files for restart, and the rotation that keeps the last K.
///
/// A checkpoint of step N is `<dir>/checkpoint_<N padded to 8>.h5`, written
/// under `.part` and renamed on commit:
///
///     /                         run attributes (write_run_attributes)
///     /checkpoint               format="fluctus-checkpoint", formatVersion=1,
///                               step (int64), time, dt (doubles), seed (uint32),
///                               ranks (int64), deck (string)
///     /checkpoint/<component>/  whatever the component saves through the
///                               H5File API: fields (write_field, any rank count
///                               can read them back), vectors, attributes, and
///                               per-rank gathered data (write_gathered, read
///                               back on the same rank count)
///     /checkpoint/diagnostics/  the diagnostics TimeSeries (write_series)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"
#include "fluctus/io/time_series.hpp"

namespace fluctus::io {

/// \brief The state of the run a checkpoint was taken from.
struct CheckpointInfo {
  std::int64_t step = 0;
  double time = 0.0;       ///< simulated time (time units)
  double dt = 0.0;         ///< time step (time units)
  std::uint32_t seed = 0;  ///< the key of every random number
  int ranks = 0;           ///< ranks of the writing run (set by the writer from its communicator)
  std::string deck;        ///< resolved TOML deck of the run
  /// Identity of the run (sim: a hash of the deck keys that change the
  /// physics); empty if none. A rotation deletes only checkpoints of its run id.
  std::string run_id;
};

/// \brief `<dir>/checkpoint_<step padded to 8 digits>.h5`.
[[nodiscard]] std::string checkpoint_path(const std::string& dir, std::int64_t step);
/// \brief The step of a path named like checkpoint_path, or -1 if it is not one.
[[nodiscard]] std::int64_t checkpoint_step(const std::string& path);
/// \brief Complete checkpoint files in `dir` (`checkpoint_<digits>.h5`; no
/// `.part` files), by ascending step. Local (no communication).
[[nodiscard]] std::vector<std::string> list_checkpoints(const std::string& dir);

/// \brief Writes one checkpoint. Construction creates the partial file and
/// the /checkpoint attributes; components then save under group(name);
/// commit() makes the file final. Destroying an uncommitted writer removes
/// the partial file. Every call is collective.
class CheckpointWriter {
 public:
  /// \param info  step, time, dt, seed, deck (ranks is taken from `comm`)
  /// \param run   run attributes written on "/"
  CheckpointWriter(const std::string& dir, const CheckpointInfo& info, const RunInfo& run,
                   core::Comm comm);

  /// \brief The open file, for components to save into.
  [[nodiscard]] H5File& file() { return file_; }
  /// \brief `/checkpoint/<component>`, created on first use.
  [[nodiscard]] std::string group(const std::string& component);
  /// \brief Saves the diagnostics series under /checkpoint/diagnostics.
  void write_series(const TimeSeries& series);
  /// \brief Closes and renames the file; returns its final path.
  std::string commit();
  [[nodiscard]] const std::string& path() const { return file_.path(); }
  [[nodiscard]] const CheckpointInfo& info() const { return info_; }

 private:
  CheckpointInfo info_;
  H5File file_;
};

/// \brief A checkpoint opened for restart.
class CheckpointReader {
 public:
  CheckpointReader(H5File file, CheckpointInfo info) : file_(std::move(file)), info_(std::move(info)) {}

  [[nodiscard]] const H5File& file() const { return file_; }
  [[nodiscard]] const CheckpointInfo& info() const { return info_; }
  [[nodiscard]] const std::string& path() const { return file_.path(); }
  /// \brief `/checkpoint/<component>`. \throws Error(kIo) if the checkpoint has no such component.
  [[nodiscard]] std::string group(const std::string& component) const;
  [[nodiscard]] bool has(const std::string& component) const;
  /// \brief The diagnostics series saved by CheckpointWriter::write_series (empty if none).
  [[nodiscard]] TimeSeries read_series() const;

 private:
  H5File file_;
  CheckpointInfo info_;
};

/// \brief Opens a checkpoint and reads its /checkpoint attributes. Collective.
/// \throws Error(kIo, path, ...) with "cannot restart: checkpoint file does not
/// exist", "cannot restart: not an HDF5 file, so not a fluctus checkpoint" or
/// "cannot restart: not a fluctus checkpoint (no /checkpoint group with
/// format=fluctus-checkpoint)". Data gathered per rank names the rank count
/// when it is read back on another one (H5File::read_gathered).
[[nodiscard]] CheckpointReader open_checkpoint(const std::string& path, core::Comm comm);

/// \brief Keeps the last `keep` checkpoints of a run in a directory: add()
/// records a new file and deletes the oldest (lowest step) beyond `keep`,
/// never the file just added. Picks up the checkpoints of the same run id
/// already in the directory, so a restarted run keeps obeying the rule, and
/// never deletes another run's (another run id, or none). With an empty
/// `run_id` every checkpoint of the directory counts. Call from every rank;
/// rank 0 lists and deletes.
class CheckpointRotation {
 public:
  /// \throws Error(kConfig) if keep < 1.
  CheckpointRotation(std::string dir, int keep, core::Comm comm = core::Comm::world(), std::string run_id = {});
  /// \brief Records `path` (a committed checkpoint) and prunes. Collective.
  void add(const std::string& path);
  /// \brief The checkpoints kept, by ascending step.
  [[nodiscard]] const std::vector<std::string>& files() const { return files_; }
  [[nodiscard]] int keep() const { return keep_; }

 private:
  std::string dir_;
  int keep_;
  core::Comm comm_;
  std::vector<std::string> files_;
};

/// \brief The run id of a checkpoint file (empty if it has none or cannot be
/// read). Not collective: this rank opens the file alone.
[[nodiscard]] std::string checkpoint_run_id(const std::string& path);

}  // namespace fluctus::io
