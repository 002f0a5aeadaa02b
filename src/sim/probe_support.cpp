#include "probe_support.hpp"

#include <sstream>

#include "fluctus/io/output.hpp"

namespace fluctus::sim::detail {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, ',')) out.push_back(trim(part));
  if (s.empty() || s.back() == ',') out.emplace_back();
  return out;
}

void write_run_attributes(io::H5File& file, const core::Config& config, const core::Decomposition& dec,
                          const core::UnitSystem& units) {
  io::RunInfo info;
  info.deck = config.resolved_toml();
  info.deck_source = config.source_name();
  info.ranks = dec.size();
  info.seed = static_cast<std::uint32_t>(config.get_int("run.seed"));
  info.units = units;
  info.file_prefix = config.get_string("run.name");
  io::write_run_attributes(file, info);
}

}  // namespace fluctus::sim::detail
