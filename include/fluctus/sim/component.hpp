/// \file component.hpp
/// \brief What a solver or diagnostic plugs into the Simulation with: one
/// Component per deck section, built by name from a Registry.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fluctus/core/config.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/log.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/core/timers.hpp"
#include "fluctus/core/units.hpp"

namespace fluctus::io {
class H5File;
}

namespace fluctus::sim {

class Component;

/// \brief What a component is built from: the validated deck and the shared
/// grid, decomposition, random numbers, units, log and timers of the run.
struct ComponentContext {
  const core::Config& config;
  const core::Decomposition& decomposition;
  const core::Rng& rng;
  const core::UnitSystem& units;
  const core::Log& log;
  core::Timers& timers;
  /// \brief The components built so far, in deck order (those of the sections
  /// before this one), for diagnostics that observe a solver; the vector
  /// outlives the component. nullptr outside a Simulation.
  const std::vector<std::unique_ptr<Component>>* components = nullptr;
};

/// \brief A numerical fault found by a component's state check.
struct Fault {
  std::string where;    ///< e.g. "step 120, cell (3, 4, 0)"
  std::string message;  ///< e.g. "negative density -1.2e-3"
};

/// \brief A field the component writes to every output file.
struct OutputField {
  std::string name;                     ///< dataset name under meshes/
  const core::Field* field = nullptr;   ///< the distributed field
  int component = 0;                    ///< which component of `field`
  std::array<double, 7> unit_dimension{};  ///< openPMD exponents (L, M, T, I, theta, N, J)
};

/// \brief One piece of a simulation: a solver, a particle engine, a diagnostic.
/// Virtual calls happen once per step (whole sweeps), never per cell.
class Component {
 public:
  virtual ~Component() = default;

  /// \brief The deck section the component was built from.
  [[nodiscard]] virtual std::string name() const = 0;
  /// \brief Advances the component's state from `step` to `step + 1` (time `time` to `time + dt`).
  virtual void advance(std::int64_t step, double time, double dt) = 0;
  /// \brief Scalar observables (global values; may be collective), appended to `out`
  /// as (name, value). They appear on progress lines and in the diagnostics time series.
  virtual void observables(std::vector<std::pair<std::string, double>>& out) const = 0;
  /// \brief Fields to write at output steps.
  [[nodiscard]] virtual std::vector<OutputField> output_fields() const = 0;
  /// \brief Writes everything needed to continue bitwise under `group` of a checkpoint.
  virtual void save(io::H5File& file, const std::string& group) const = 0;
  /// \brief Restores what save() wrote.
  virtual void restore(const io::H5File& file, const std::string& group) = 0;
  /// \brief Checks the state after a step (local; the Simulation reduces over ranks).
  [[nodiscard]] virtual std::optional<Fault> check(std::int64_t step) const = 0;
  /// \brief The time step this component asks for when the deck gives run.dt = 0
  /// (e.g. from a CFL number); collective. None: no preference.
  [[nodiscard]] virtual std::optional<double> suggested_dt() const { return std::nullopt; }
  /// \brief Writes the component's own result files (besides its output
  /// fields) at every field output, the final state's included; collective.
  /// Returns the paths written (rank 0's view). Most components have none.
  virtual std::vector<std::string> write_files(std::int64_t /*step*/, double /*time*/) { return {}; }
};

/// \brief How to declare and build one kind of component.
struct ComponentType {
  std::string name;  ///< deck section that selects it, e.g. "noise_probe"
  std::string doc;   ///< one sentence for the reference docs
  std::function<void(core::Schema&)> declare;  ///< declares the section and its keys
  std::function<std::unique_ptr<Component>(const ComponentContext&)> make;
  /// \brief Deck sections this component reads as its own parts (the hybrid's
  /// [continuum] and [particles]): when its section is present, the Simulation
  /// builds no component of their own for them.
  std::vector<std::string> absorbs{};
};

/// \brief The component types a Simulation can build, selected by deck section.
/// Filled explicitly at start-up (register_builtin_components), never by static
/// initialisers.
class Registry {
 public:
  /// \brief Adds a type; throws Error if the name is taken.
  void add(ComponentType type);
  [[nodiscard]] const ComponentType* find(const std::string& name) const;
  [[nodiscard]] const std::vector<ComponentType>& types() const { return types_; }

 private:
  std::vector<ComponentType> types_;
};

/// \brief Adds fluctus's own components (today: noise_probe).
void register_builtin_components(Registry& registry);

/// \brief A registry holding the built-in components.
[[nodiscard]] Registry builtin_registry();

}  // namespace fluctus::sim
