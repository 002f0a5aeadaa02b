/// \file probe_support.hpp
/// \brief What the diagnostic components share (internal to src/sim): deck
/// lists of comma-separated names and the run attributes of their result files.
#pragma once

#include <string>
#include <vector>

#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/units.hpp"
#include "fluctus/io/h5_file.hpp"

namespace fluctus::sim::detail {

/// \brief "a, b,c" → {"a", "b", "c"}, each trimmed of blanks; empty parts are
/// kept (a trailing comma or an empty string gives one), for the caller to reject.
[[nodiscard]] std::vector<std::string> split_list(const std::string& s);

/// \brief Writes io::write_run_attributes of the run (deck, its source, ranks,
/// seed, units, run.name) on the root of `file` (collective).
void write_run_attributes(io::H5File& file, const core::Config& config, const core::Decomposition& dec,
                          const core::UnitSystem& units);

}  // namespace fluctus::sim::detail
