#include "fluctus/io/output.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <ctime>

#include "fluctus/core/error.hpp"

namespace fluctus::io {

namespace {

void check_record_name(const H5File& file, const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    throw Error(ErrorKind::kIo, file.path(), "invalid mesh record name '" + name + "'");
}

/// A root attribute written by write_run_attributes, or 1 if there is none.
double root_factor(const H5File& file, const std::string& name) {
  return file.has_attribute("/", name) ? file.read_attribute_double("/", name) : 1.0;
}

}  // namespace

std::string field_file_path(const std::string& dir, const std::string& prefix, std::int64_t step) {
  char digits[32];
  std::snprintf(digits, sizeof digits, "%08lld", static_cast<long long>(step));
  return (dir.empty() ? std::string() : dir + "/") + prefix + "_" + digits + ".h5";
}

std::string iteration_path(std::int64_t step) { return "/data/" + std::to_string(step); }

std::string mesh_path(std::int64_t step, const std::string& record_name) {
  return iteration_path(step) + "/meshes/" + record_name;
}

std::string openpmd_date() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char buf[64];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S %z", &local);
  return std::string(buf, n);
}

std::vector<double> openpmd_position(const core::Centering& centering) {
  // A staggered value sits on the low face of its cell (position 0), a
  // cell-centred one in the middle (0.5); file order is (z, y, x).
  std::vector<double> p(3);
  for (int d = 0; d < 3; ++d) p[static_cast<std::size_t>(2 - d)] = centering.stagger[d] ? 0.0 : 0.5;
  return p;
}

void write_run_attributes(H5File& file, const RunInfo& info, const std::string& object) {
  // Attributes must be identical on every rank: take rank 0's clock.
  const std::string date = file.comm().broadcast(openpmd_date());
  const int ranks = info.ranks > 0 ? info.ranks : file.comm().size();
  file.write_attribute(object, "software", info.software);
  file.write_attribute(object, "softwareVersion", info.version);
  file.write_attribute(object, "date", date);
  file.write_attribute(object, "gitCommit", info.git_commit);
  file.write_attribute(object, "ranks", static_cast<std::int64_t>(ranks));
  file.write_attribute(object, "seed", info.seed);
  file.write_attribute(object, "deck", info.deck);
  file.write_attribute(object, "deckSource", info.deck_source);
  file.write_attribute(object, "unitSystem", info.units.name());
  file.write_attribute(object, "lengthUnitSI", info.units.length_unit_SI());
  file.write_attribute(object, "massUnitSI", info.units.mass_unit_SI());
  file.write_attribute(object, "timeUnitSI", info.units.time_SI());
  file.write_attribute(object, "temperatureUnitSI", info.units.temperature_unit_SI());
}

void write_root_attributes(H5File& file, const RunInfo& info) {
  file.write_attribute("/", "openPMD", "1.1.0");
  file.write_attribute("/", "openPMDextension", std::uint32_t{0});
  file.write_attribute("/", "basePath", "/data/%T/");
  file.write_attribute("/", "meshesPath", "meshes/");
  file.write_attribute("/", "iterationEncoding", "fileBased");
  file.write_attribute("/", "iterationFormat", info.file_prefix + "_%T.h5");
  write_run_attributes(file, info, "/");
}

RunInfo read_run_info(const H5File& file, const std::string& object) {
  RunInfo info;
  auto str = [&](const char* name, std::string& out) {
    if (file.has_attribute(object, name)) out = file.read_attribute_string(object, name);
  };
  auto num = [&](const char* name, double& out) {
    if (file.has_attribute(object, name)) out = file.read_attribute_double(object, name);
  };
  str("software", info.software);
  str("softwareVersion", info.version);
  str("gitCommit", info.git_commit);
  str("deck", info.deck);
  str("deckSource", info.deck_source);
  if (file.has_attribute(object, "ranks")) info.ranks = static_cast<int>(file.read_attribute_int(object, "ranks"));
  if (file.has_attribute(object, "seed"))
    info.seed = static_cast<std::uint32_t>(file.read_attribute_int(object, "seed"));
  // Only the SI scale that defines the system is stored back; "reduced"
  // (all factors 1) leaves UnitSystem's defaults.
  std::string system;
  str("unitSystem", system);
  if (system != "reduced" && !system.empty()) {
    num("lengthUnitSI", info.units.length_SI);
    num("massUnitSI", info.units.mass_SI);
    num("temperatureUnitSI", info.units.temperature_SI);
  }
  if (file.has_attribute("/", "iterationFormat")) {
    const std::string fmt = file.read_attribute_string("/", "iterationFormat");
    const std::size_t at = fmt.rfind("_%T");
    if (at != std::string::npos) info.file_prefix = fmt.substr(0, at);
  }
  return info;
}

void write_iteration(H5File& file, std::int64_t step, double time, double dt, double time_unit_SI) {
  const std::string it = iteration_path(step);
  file.create_group(it + "/meshes");
  file.write_attribute(it, "time", time);
  file.write_attribute(it, "dt", dt);
  file.write_attribute(it, "timeUnitSI", time_unit_SI);
}

void write_mesh(H5File& file, std::int64_t step, double time, double dt,
                const std::string& record_name, const core::Field& field, int component,
                const core::Decomposition& decomposition, std::array<double, 7> unit_dimension,
                double unit_SI) {
  check_record_name(file, record_name);
  write_iteration(file, step, time, dt, root_factor(file, "timeUnitSI"));
  const std::string path = mesh_path(step, record_name);
  file.write_field(path, field, component, decomposition);
  const core::Grid& g = decomposition.grid();
  file.write_attribute(path, "geometry", "cartesian");
  file.write_attribute(path, "dataOrder", "C");
  file.write_attribute(path, "axisLabels", std::vector<std::string>{"z", "y", "x"});
  file.write_attribute(path, "gridSpacing", std::vector<double>{g.dx(2), g.dx(1), g.dx(0)});
  file.write_attribute(path, "gridGlobalOffset", std::vector<double>{g.origin(2), g.origin(1), g.origin(0)});
  file.write_attribute(path, "gridUnitSI", root_factor(file, "lengthUnitSI"));
  file.write_attribute(path, "unitDimension",
                       std::vector<double>(unit_dimension.begin(), unit_dimension.end()));
  file.write_attribute(path, "unitSI", unit_SI);
  file.write_attribute(path, "timeOffset", 0.0);
  file.write_attribute(path, "position", openpmd_position(field.layout().centering));
}

void read_mesh(const H5File& file, std::int64_t step, const std::string& record_name,
               core::Field& field, int component, const core::Decomposition& decomposition) {
  check_record_name(file, record_name);
  const std::string path = mesh_path(step, record_name);
  if (!file.exists(path)) throw Error(ErrorKind::kIo, file.path(), "no mesh record " + path);
  if (file.has_attribute(path, "position") &&
      file.read_attribute_doubles(path, "position") != openpmd_position(field.layout().centering))
    throw Error(ErrorKind::kIo, file.path(),
                "mesh record " + path + " has another centering than the field it is read into");
  file.read_field(path, field, component, decomposition);
}

std::vector<std::int64_t> iterations(const H5File& file) {
  std::vector<std::int64_t> steps;
  if (!file.exists("/data")) return steps;
  for (const std::string& name : file.children("/data")) {
    std::int64_t s = 0;
    const auto [end, ec] = std::from_chars(name.data(), name.data() + name.size(), s);
    if (ec == std::errc() && end == name.data() + name.size()) steps.push_back(s);
  }
  std::sort(steps.begin(), steps.end());
  return steps;
}

}  // namespace fluctus::io
