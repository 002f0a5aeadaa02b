/// \file output.hpp
/// \brief Field output files in the openPMD 1.1.0 layout, one file per output step.
///
/// A field file `<dir>/<prefix>_<step padded to 8>.h5` holds one iteration:
///
///     /                      openPMD="1.1.0", openPMDextension=0 (uint32),
///                            basePath="/data/%T/", meshesPath="meshes/",
///                            iterationEncoding="fileBased",
///                            iterationFormat="<prefix>_%T.h5", software,
///                            softwareVersion, date, + fluctus run attributes
///                            (write_run_attributes)
///     /data/<step>/          time, dt, timeUnitSI (doubles)
///     /data/<step>/meshes/<record>   float64 dataset, shape (nz, ny, nx) of
///                            global_extent(centering), C order, with geometry=
///                            "cartesian", dataOrder="C", axisLabels=["z","y","x"],
///                            gridSpacing, gridGlobalOffset (z,y,x), gridUnitSI,
///                            unitDimension (7 doubles), unitSI, timeOffset=0,
///                            position (z,y,x: 0.5 cell-centred, 0 along a
///                            staggered direction)
///
/// Every record is a scalar mesh record (one dataset). No particle species are
/// written, so particlesPath is omitted as openPMD allows. The step in the
/// group name is not padded; the one in the file name is.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/field.hpp"
#include "fluctus/core/units.hpp"
#include "fluctus/core/version.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fluctus::io {

/// \brief What every fluctus output file records about the run that made it,
/// so that the result can be rerun.
struct RunInfo {
  std::string software = "fluctus";
  std::string version = kVersion;
  std::string git_commit = kGitCommit;
  std::string deck;         ///< the resolved TOML deck, as text
  std::string deck_source;  ///< file the deck was read from
  int ranks = 0;            ///< rank count of the run (0: the file's communicator size)
  std::uint32_t seed = 0;   ///< the key of every random number
  core::UnitSystem units;   ///< reduced units and their SI scale
  std::string file_prefix = "fluctus";  ///< field files are <prefix>_<step>.h5
};

/// \brief `<dir>/<prefix>_<step padded to 8 digits>.h5`.
[[nodiscard]] std::string field_file_path(const std::string& dir, const std::string& prefix,
                                          std::int64_t step);
/// \brief `/data/<step>` (openPMD basePath with %T = step).
[[nodiscard]] std::string iteration_path(std::int64_t step);
/// \brief `/data/<step>/meshes/<record>`.
[[nodiscard]] std::string mesh_path(std::int64_t step, const std::string& record_name);

/// \brief The current local time in openPMD's format "YYYY-MM-DD HH:MM:SS +ZZZZ".
[[nodiscard]] std::string openpmd_date();

/// \brief Writes the fluctus run attributes on `object`: software,
/// softwareVersion, date (rank 0's clock), gitCommit, ranks (int64), seed
/// (uint32), deck, deckSource, unitSystem and the SI factors lengthUnitSI,
/// massUnitSI, timeUnitSI, temperatureUnitSI (1 in reduced units). Collective.
void write_run_attributes(H5File& file, const RunInfo& info, const std::string& object = "/");
/// \brief The openPMD root attributes of a field file plus write_run_attributes on "/". Collective.
void write_root_attributes(H5File& file, const RunInfo& info);
/// \brief What write_run_attributes stored (missing attributes keep their defaults).
[[nodiscard]] RunInfo read_run_info(const H5File& file, const std::string& object = "/");

/// \brief Creates /data/<step> with the openPMD iteration attributes time, dt
/// (time units) and timeUnitSI. Collective.
void write_iteration(H5File& file, std::int64_t step, double time, double dt,
                     double time_unit_SI = 1.0);

/// \brief Writes component `component` of `field` as the openPMD scalar mesh
/// record /data/<step>/meshes/<record_name> (one collective hyperslab write)
/// with its mesh attributes, and the iteration attributes of /data/<step>.
/// `unit_SI` converts the values to SI. gridUnitSI and timeUnitSI are taken
/// from the root attributes lengthUnitSI and timeUnitSI when
/// write_root_attributes has been called (1 otherwise). Collective.
void write_mesh(H5File& file, std::int64_t step, double time, double dt,
                const std::string& record_name, const core::Field& field, int component,
                const core::Decomposition& decomposition, std::array<double, 7> unit_dimension,
                double unit_SI);

/// \brief Reads this rank's owned part of a record written by write_mesh into
/// `component` of `field` (any rank count may have written it).
/// \throws Error(kIo) if the record is missing or its position or shape does
/// not match the field's centering.
void read_mesh(const H5File& file, std::int64_t step, const std::string& record_name,
               core::Field& field, int component, const core::Decomposition& decomposition);

/// \brief The steps stored under /data, ascending.
[[nodiscard]] std::vector<std::int64_t> iterations(const H5File& file);

/// \brief The openPMD `position` of a centering, in (z, y, x) order.
[[nodiscard]] std::vector<double> openpmd_position(const core::Centering& centering);

}  // namespace fluctus::io
