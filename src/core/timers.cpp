#include "fluctus/core/timers.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace fluctus::core {

std::size_t Timers::phase(const std::string& name) {
  const auto it = std::find(names_.begin(), names_.end(), name);
  if (it != names_.end()) return static_cast<std::size_t>(it - names_.begin());
  names_.push_back(name);
  seconds_.push_back(0.0);
  return names_.size() - 1;
}

double Timers::seconds(const std::string& name) const {
  const auto it = std::find(names_.begin(), names_.end(), name);
  return it == names_.end() ? 0.0 : seconds_[static_cast<std::size_t>(it - names_.begin())];
}

std::string Timers::table(Comm comm, double total_seconds) const {
  // Phase names come from rank 0 so every rank reduces the same list in the same order.
  std::string joined;
  for (const auto& n : names_) joined += n + '\n';
  joined = comm.broadcast(joined, 0);
  std::vector<std::string> names;
  std::istringstream in(joined);
  for (std::string n; std::getline(in, n);) names.push_back(n);
  // "a.b" is a part of phase "a": list it under its parent, indented.
  std::sort(names.begin(), names.end());

  std::ostringstream out;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%-24s %12s %12s %12s %8s\n", "phase", "min [s]", "avg [s]", "max [s]", "% total");
  out << buf;
  const double total = comm.max(total_seconds);
  for (const auto& n : names) {
    const double s = seconds(n);
    const double lo = comm.min(s), hi = comm.max(s), avg = comm.sum(s) / comm.size();
    const auto dot = n.rfind('.');
    const bool part = dot != std::string::npos && std::binary_search(names.begin(), names.end(), n.substr(0, dot));
    const std::string label = part ? "  " + n.substr(dot) : n;
    std::snprintf(buf, sizeof buf, "%-24s %12.4f %12.4f %12.4f %8.1f\n", label.c_str(), lo, avg, hi,
                  total > 0 ? 100.0 * avg / total : 0.0);
    out << buf;
  }
  std::snprintf(buf, sizeof buf, "%-24s %12s %12.4f\n", "total (wall)", "", total);
  out << buf;
  return out.str();
}

}  // namespace fluctus::core
