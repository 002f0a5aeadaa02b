// Builds and runs a tiny simulation through the installed fluctus API and
// checks what it produced: the step count, the output file, and the noise
// probe's variance against its exact value.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fluctus/core/comm.hpp>
#include <fluctus/core/config.hpp>
#include <fluctus/core/version.hpp>
#include <fluctus/sim/noise_probe.hpp>
#include <fluctus/sim/simulation.hpp>

// Fails the program (and so the CTest test) with the condition's text.
#define CONSUMER_CHECK(cond)                                           \
  do {                                                                 \
    if (!(cond)) {                                                     \
      std::fprintf(stderr, "consumer: check failed: %s\n", #cond);     \
      return 1;                                                        \
    }                                                                  \
  } while (0)

int main(int argc, char** argv) {
  fluctus::core::MpiSession mpi(&argc, &argv);
  const auto dir = std::filesystem::temp_directory_path() / "fluctus_consumer_out";
  auto deck = fluctus::core::Config::from_string(
      "[run]\nsteps = 20\ndt = 1.0\n[grid]\ncells = [16, 16, 16]\nlength = [16.0, 16.0, 16.0]\n"
      "[output]\ndir = \"" + dir.string() + "\"\n[log]\nlevel = \"quiet\"\n[noise_probe]\n",
      "consumer.toml");
  fluctus::sim::Simulation s(std::move(deck), fluctus::core::Comm::world());
  s.run();
  CONSUMER_CHECK(s.step_count() == 20);
  CONSUMER_CHECK(std::filesystem::exists(s.output_path(20)));
  double variance = 0;
  for (const auto& [name, value] : s.observables())
    if (name == "noise_probe.variance") variance = value;
  // 4096 cells: the spatial variance of one step scatters by ~4% around 1/7 − 1/4096.
  const double exact = fluctus::sim::NoiseProbe::exact_variance(3, 1, 1.0) - 1.0 / 4096;
  CONSUMER_CHECK(std::abs(variance - exact) < 0.2 * exact);
  std::filesystem::remove_all(dir);
  std::printf("consumer: ok (fluctus %s)\n", fluctus::kVersion);
  return 0;
}
