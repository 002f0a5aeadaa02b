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

void Progress::add_observable(std::string name, std::function<double()> value) {
  names_.push_back(std::move(name));
  values_.push_back(std::move(value));
}

std::vector<double> Progress::evaluate() const {
  std::vector<double> v;
  v.reserve(values_.size());
  for (const auto& f : values_) v.push_back(f());
  return v;
}

std::string Progress::format(std::int64_t step, double time, double wall_per_step, double eta_s,
                             const std::vector<double>& values) const {
  char buf[256];
  std::snprintf(buf, sizeof buf, "progress step=%lld time=%.6e wall_per_step=%.3e steps_per_s=%.4g eta_s=%.1f",
                static_cast<long long>(step), time, wall_per_step,
                wall_per_step > 0 ? 1.0 / wall_per_step : 0.0, eta_s);
  std::string line = buf;
  for (std::size_t i = 0; i < names_.size() && i < values.size(); ++i) {
    std::snprintf(buf, sizeof buf, " %s=%.10e", names_[i].c_str(), values[i]);
    line += buf;
  }
  return line;
}

void Progress::after_step(std::int64_t step, double time) {
  if (every_ <= 0) return;
  if (step % every_ != 0 && step != last_step_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since_last = std::chrono::duration<double>(now - last_).count();
  const std::int64_t steps = step - last_step_printed_;
  // Wall time per step is the maximum over ranks: the slowest rank sets the pace.
  const double wall = log_->comm().max(steps > 0 ? since_last / double(steps) : 0.0);
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double done = double(step - first_step_);
  const double eta = done > 0 ? elapsed / done * double(last_step_ - step) : 0.0;
  const std::vector<double> values = evaluate();
  log_->info(format(step, time, wall, log_->comm().max(eta), values));
  last_ = now;
  last_step_printed_ = step;
}

}  // namespace fluctus::core
