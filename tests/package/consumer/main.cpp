// Builds and runs a tiny simulation through the installed fluctus API.
#include <cstdio>
#include <filesystem>

#include <fluctus/core/comm.hpp>
#include <fluctus/core/config.hpp>
#include <fluctus/core/version.hpp>
#include <fluctus/sim/simulation.hpp>

int main(int argc, char** argv) {
  fluctus::core::MpiSession mpi(&argc, &argv);
  const auto dir = std::filesystem::temp_directory_path() / "fluctus_consumer_out";
  auto deck = fluctus::core::Config::from_string(
      "[run]\nsteps = 4\ndt = 1.0\n[grid]\ncells = [8, 8, 1]\nlength = [8.0, 8.0, 1.0]\n"
      "[output]\ndir = \"" + dir.string() + "\"\n[log]\nlevel = \"quiet\"\n[noise_probe]\n",
      "consumer.toml");
  fluctus::sim::Simulation s(std::move(deck), fluctus::core::Comm::world());
  s.run();
  std::filesystem::remove_all(dir);
  if (s.step_count() != 4) return 1;
  std::printf("consumer: ok (fluctus %s)\n", fluctus::kVersion);
  return 0;
}
