// A sim::Hybrid built from deck text outside a Simulation, for the hybrid's
// regression and MPI tests: the test drives advance() itself and may break
// the HybridDeck on purpose before the component is built.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/log.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/core/timers.hpp"
#include "fluctus/core/units.hpp"
#include "fluctus/sim/hybrid.hpp"
#include "fluctus/sim/simulation.hpp"

namespace fluctus::test {

struct HybridCase {
  core::Config config;
  std::unique_ptr<core::Decomposition> dec;
  core::Rng rng;
  core::UnitSystem units;
  core::Log log;
  core::Timers timers;
  std::unique_ptr<sim::Hybrid> hybrid;
  double dt = 0.0;

  /// \param edit changes the deck read from `text` before the component is built
  explicit HybridCase(const std::string& text, const std::function<void(sim::HybridDeck&)>& edit = {},
                      core::Comm comm = core::Comm::world())
      : config(core::Config::from_string(text, "hybrid_test.toml")),
        rng(0),
        log(comm, core::LogLevel::kQuiet) {
    core::Schema s;
    sim::declare_core_keys(s);
    sim::declare_continuum_keys(s);
    sim::declare_particles_keys(s);
    sim::declare_hybrid_keys(s);
    config.validate(s);
    rng = core::Rng(static_cast<std::uint32_t>(config.get_int("run.seed")));
    dt = config.get_double("run.dt");
    dec = std::make_unique<core::Decomposition>(
        core::Grid(config.get_int3("grid.cells"), config.get_double3("grid.length"), config.get_double3("grid.origin")),
        comm, config.get_bool3("grid.periodic"), config.get_int3("grid.ranks"));
    sim::HybridDeck deck = sim::read_hybrid_keys(config, *dec);
    if (edit) edit(deck);
    const sim::ComponentContext ctx{config, *dec, rng, units, log, timers, nullptr};
    hybrid = std::make_unique<sim::Hybrid>(ctx, deck);
  }

  /// \brief Steps [from, to) of length dt.
  void run(std::int64_t from, std::int64_t to) {
    for (std::int64_t s = from; s < to; ++s) hybrid->advance(s, static_cast<double>(s) * dt, dt);
  }
};

}  // namespace fluctus::test
