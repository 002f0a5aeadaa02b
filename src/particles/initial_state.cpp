/// \file initial_state.cpp
/// \brief Uniform Maxwellian initial particles.
#include "fluctus/particles/initial_state.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "fluctus/core/error.hpp"

namespace fluctus::particles {

std::size_t init_maxwellian(ParticleStore& store, const core::Grid& cells,
                            const MaxwellianInit& init, double mass, const core::Rng& rng) {
  if (!(init.particles_per_cell >= 0.0) || !(init.k_B_T >= 0.0) || !(mass > 0.0))
    throw Error(ErrorKind::kConfig, "particles.init",
                "particles_per_cell and k_B_T must be >= 0 and the mass > 0");
  const auto n = static_cast<std::size_t>(
      std::llround(init.particles_per_cell * static_cast<double>(cells.num_cells())));
  const std::size_t first = store.size();
  store.resize(first + n);
  const double sigma = std::sqrt(init.k_B_T / mass);
  // Blocks of particles through the vectorised Rng fill (bitwise the scalar calls).
  constexpr std::size_t kBatch = 1024;
  std::vector<double> u(3 * kBatch), g(3 * kBatch);
  for (std::size_t b = 0; b < n; b += kBatch) {
    const std::size_t m = std::min(kBatch, n - b);
    const std::uint64_t id0 = init.first_id + b;
    rng.fill_uniform(core::RngPurpose::kParticleInit, id0, m, 3, 0, 0, u.data(), kBatch);
    rng.fill_normal(core::RngPurpose::kParticleInit, id0, m, 3, 0, 1, g.data(), kBatch);
    for (int d = 0; d < 3; ++d) {
      double* x = store.x(d);
      double* v = store.v(d);
      const double lo = cells.origin(d), len = cells.length(d);
      const double mean = init.velocity[static_cast<std::size_t>(d)];
      for (std::size_t i = 0; i < m; ++i) {
        const double xi = lo + len * u[static_cast<std::size_t>(d) * kBatch + i];
        // lo + len * U can round up onto the top face; keep [lo, lo + len).
        x[first + b + i] = std::min(xi, std::nextafter(lo + len, lo));
        v[first + b + i] = mean + sigma * g[static_cast<std::size_t>(d) * kBatch + i];
      }
    }
    for (std::size_t i = 0; i < m; ++i) {
      store.id()[first + b + i] = id0 + i;
      store.species()[first + b + i] = init.species;
    }
  }
  return n;
}

}  // namespace fluctus::particles
