#include "fluctus/core/log.hpp"

#include <cstdio>
#include <iostream>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

LogLevel parse_log_level(std::string_view name) {
  if (name == "quiet") return LogLevel::kQuiet;
  if (name == "info") return LogLevel::kInfo;
  if (name == "debug") return LogLevel::kDebug;
  throw Error(ErrorKind::kConfig, "log.level", "unknown log level '" + std::string(name) + "'");
}

Log::Log(Comm comm, LogLevel level) : Log(comm, level, std::cout, std::cerr) {}
Log::Log(Comm comm, LogLevel level, std::ostream& out, std::ostream& err)
    : comm_(comm), level_(level), out_(&out), err_(&err) {}

void Log::info(std::string_view message) const {
  if (level_ >= LogLevel::kInfo && comm_.is_root()) *out_ << message << '\n' << std::flush;
}
void Log::debug(std::string_view message) const {
  if (level_ >= LogLevel::kDebug && comm_.is_root()) *out_ << message << '\n' << std::flush;
}
void Log::warn(std::string_view message) const {
  if (comm_.is_root()) *err_ << "warning: " << message << '\n' << std::flush;
}

Progress::Progress(const Log& log, std::int64_t every, std::int64_t first_step, std::int64_t last_step)
    : log_(&log),
      every_(every),
      first_step_(first_step),
      last_step_(last_step),
      start_(std::chrono::steady_clock::now()),
      last_(start_),
      last_step_printed_(first_step) {}

std::string Progress::format(std::int64_t step, double time, double wall_per_step, double eta_s,
                             const std::vector<std::pair<std::string, double>>& observables) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "progress step=%lld time=%.6e wall_per_step=%.3e steps_per_s=%.4g eta_s=%.4g",
                static_cast<long long>(step), time, wall_per_step,
                wall_per_step > 0 ? 1.0 / wall_per_step : 0.0, eta_s);
  std::string line = buf;
  for (const auto& [name, value] : observables) {
    std::snprintf(buf, sizeof buf, " %s=%.10e", name.c_str(), value);
    line += buf;
  }
  return line;
}

void Progress::report(std::int64_t step, double time,
                      const std::vector<std::pair<std::string, double>>& observables) {
  const auto now = std::chrono::steady_clock::now();
  const double since_last = std::chrono::duration<double>(now - last_).count();
  const std::int64_t steps = step - last_step_printed_;
  // The slowest rank sets the pace.
  const double wall = log_->comm().max(steps > 0 ? since_last / double(steps) : 0.0);
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double done = double(step - first_step_);
  const double eta = log_->comm().max(done > 0 ? elapsed / done * double(last_step_ - step) : 0.0);
  log_->info(format(step, time, wall, eta, observables));
  last_ = now;
  last_step_printed_ = step;
}

}  // namespace fluctus::core
