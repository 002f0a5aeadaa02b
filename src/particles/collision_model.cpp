/// \file collision_model.cpp
/// \brief The collision model registry and its built-in entries.
#include "fluctus/particles/collision_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "fluctus/core/error.hpp"
#include "fluctus/particles/isotropic_dsmc.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"
#include "fluctus/particles/stochastic_hard_spheres.hpp"

namespace fluctus::particles {

void CollisionModelRegistry::add(const std::string& name, Factory factory) {
  if (!factory) throw Error("CollisionModelRegistry::add: empty factory for '" + name + "'");
  if (!factories_.emplace(name, std::move(factory)).second)
    throw Error("CollisionModelRegistry::add: collision model '" + name + "' registered twice");
}

std::unique_ptr<CollisionModel> CollisionModelRegistry::create(const std::string& name,
                                                               const DsmcParams& params,
                                                               const core::Grid& cells) const {
  const auto it = factories_.find(name);
  if (it == factories_.end()) {
    std::string known;
    for (const auto& [n, f] : factories_) known += (known.empty() ? "" : ", ") + n;
    throw Error(ErrorKind::kConfig, "particles.collision_model",
                "unknown collision model '" + name + "' (known: " + known + ")");
  }
  return it->second(params, cells);
}

std::vector<std::string> CollisionModelRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [n, f] : factories_) out.push_back(n);
  return out;
}

double hard_sphere_time_step(double n, double k_B_T, double mass, double sigma2, double dt_over_tau) {
  const double lambda = 1.0 / (std::sqrt(2.0) * std::numbers::pi * n * sigma2);
  const double v = std::sqrt(8.0 * k_B_T / (std::numbers::pi * mass));
  return dt_over_tau * lambda / v;
}

CollisionVirial sum_over_ranks(const CollisionVirial& local, const core::Comm& comm) {
  std::vector<double> w(local.w.begin(), local.w.end());
  comm.sum_in_place(w);
  CollisionVirial out = local;
  std::copy(w.begin(), w.end(), out.w.begin());
  return out;
}

void register_builtin_collision_models(CollisionModelRegistry& registry) {
  registry.add("dsmc", [](const DsmcParams& p, const core::Grid& cells) {
    return std::make_unique<NtcHardSphere>(p, cells);
  });
  registry.add("idsmc", [](const DsmcParams& p, const core::Grid& cells) {
    return std::make_unique<IsotropicDsmc>(p, cells);
  });
  registry.add("shsd", [](const DsmcParams& p, const core::Grid& cells) {
    return std::make_unique<StochasticHardSpheres>(p, cells);
  });
}

}  // namespace fluctus::particles
