#include "fluctus/core/error.hpp"
#include "fluctus/sim/component.hpp"
#include "fluctus/sim/continuum.hpp"
#include "fluctus/sim/correlator_probe.hpp"
#include "fluctus/sim/hybrid.hpp"
#include "fluctus/sim/noise_probe.hpp"
#include "fluctus/sim/particles.hpp"
#include "fluctus/sim/structure_factor_probe.hpp"

namespace fluctus::sim {

void Registry::add(ComponentType type) {
  if (find(type.name) != nullptr) throw Error("Registry: component type '" + type.name + "' registered twice");
  types_.push_back(std::move(type));
}

const ComponentType* Registry::find(const std::string& name) const {
  for (const auto& t : types_)
    if (t.name == name) return &t;
  return nullptr;
}

void register_builtin_components(Registry& registry) {
  registry.add(NoiseProbe::type());
  registry.add(Continuum::type());
  registry.add(StructureFactorProbe::type());
  registry.add(Particles::type());
  registry.add(CorrelatorProbe::type());
  registry.add(Hybrid::type());
}

Registry builtin_registry() {
  Registry r;
  register_builtin_components(r);
  return r;
}

}  // namespace fluctus::sim
