// Embedding fluctus: build a simulation from a deck held in a string, step it
// by hand and read the observables between steps. Build it inside the fluctus
// tree (target fluctus_embed_example) or against an installed fluctus with
// find_package(fluctus) and target_link_libraries(... fluctus::fluctus).
#include <cstdio>
#include <exception>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/config.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/sim/noise_probe.hpp"
#include "fluctus/sim/simulation.hpp"

int main(int argc, char** argv) {
  using namespace fluctus;
  core::MpiSession mpi(&argc, &argv);
  const core::Comm world = core::Comm::world();
  try {
    core::Config deck = core::Config::from_string(R"(
      [run]
      steps = 50
      dt = 1.0
      [grid]
      cells = [16, 16, 16]
      length = [16.0, 16.0, 16.0]
      [output]
      dir = "out/embed"
      [log]
      level = "quiet"
      [noise_probe]
      passes = 1
    )", "embedded deck");
    deck.set("run.seed=7");  // the same overrides the command line offers
    sim::Simulation s(std::move(deck), world);

    double variance = 0;
    for (int n = 0; n < 50; ++n) {
      s.step();
      for (const auto& [name, value] : s.observables())
        if (name == "noise_probe.variance") variance += value / 50;
    }
    if (world.is_root())
      std::printf("mean cell variance over 50 steps: %.5f (exact: %.5f)\n", variance,
                  sim::NoiseProbe::exact_variance(3, 1, 1.0));
  } catch (const std::exception& e) {
    if (world.is_root()) std::fprintf(stderr, "embed: %s\n", e.what());
    return 1;
  }
  return 0;
}
