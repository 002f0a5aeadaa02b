// Golden-state test of the DSMC engine: a hash of every particle's bits (cell
// by cell, each cell in id order) after 50 steps of stream + sort + collide,
// compared with recorded values. Any change to the sort, streaming or
// collision code that alters a single bit of a single particle, or puts one in
// another cell, changes the hash (the storage order within a cell is not
// hashed). The values were recorded with the in-place cycle-leader sort
// (commit 6039a0f) and stayed the same through the in-place window sort, the
// dropped id ordering pass and the batched Philox draws; they were
// re-recorded when the azimuth's cos and sin became the octant-reduced
// unit_circle (the same angle to within an ulp, other last bits), and again
// when unit_circle's sin and cos became inline polynomials instead of libm's
// sincos (within two ulps of it: other last bits), and when those
// polynomials were evaluated by Estrin's scheme instead of Horner's (the
// same worst error, other last bits). Two boxes:
// closed specular (the benchmark's case) and a mixed one (periodic x, diffuse
// walls along y, specular z) that sends particles across the whole box
// through the periodic wrap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <numbers>
#include <vector>

#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/ntc_hard_sphere.hpp"

namespace fluctus::particles {
namespace {

// FNV-1a over the bytes of the value.
template <class T>
void mix(std::uint64_t& h, const T& value) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  for (const unsigned char c : b) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
}

std::uint64_t state_hash(const Dsmc& dsmc) {
  const ParticleStore& s = dsmc.store();
  std::uint64_t h = 0xcbf29ce484222325ull;
  std::vector<std::uint32_t> order(s.size());
  for (std::size_t c = 0; c < s.num_cells(); ++c) {
    s.cell_id_order(c, order.data());
    for (std::uint32_t k = 0; k < s.cell_count(c); ++k) {
      const std::uint32_t i = order[k];
      for (int d = 0; d < 3; ++d) mix(h, s.x(d)[i]);
      for (int d = 0; d < 3; ++d) mix(h, s.v(d)[i]);
      mix(h, s.id()[i]);
      mix(h, s.species()[i]);
    }
  }
  mix(h, dsmc.collision_totals().collisions);
  mix(h, dsmc.collision_totals().candidates);
  return h;
}

std::uint64_t run(const DomainBoundaries& bc) {
  constexpr double kPerCell = 10.0, kLambda = 2.0;
  const core::Grid cells({7, 6, 5}, {7.0, 6.0, 5.0});
  DsmcParams p;
  p.n_eff = 1.0 / (std::sqrt(2.0) * std::numbers::pi * kLambda) / kPerCell;
  const core::Rng rng(7);
  Dsmc dsmc(cells, bc, p, std::make_unique<NtcHardSphere>(p, cells), rng);
  MaxwellianInit init;
  init.particles_per_cell = kPerCell;
  init.first_id = 1000;
  init_maxwellian(dsmc.store(), cells, init, p.mass, rng);
  const double dt = 0.3 * kLambda / std::sqrt(8.0 / std::numbers::pi);
  for (int s = 0; s < 50; ++s) dsmc.step(dt);
  return state_hash(dsmc);
}

TEST(DsmcStateHash, ClosedSpecularBoxMatchesReference) {
  const std::uint64_t h = run(DomainBoundaries::all(FaceBoundary::specular()));
  EXPECT_EQ(h, 0x29621ffc307e144full) << std::hex << "hash 0x" << h;
}

TEST(DsmcStateHash, MixedBoundariesMatchReference) {
  DomainBoundaries bc = DomainBoundaries::all(FaceBoundary::specular());
  bc.face[0] = {FaceBoundary::periodic(), FaceBoundary::periodic()};
  bc.face[1] = {FaceBoundary::diffuse(1.0), FaceBoundary::diffuse(2.0, {0.0, 0.0, 0.5})};
  const std::uint64_t h = run(bc);
  EXPECT_EQ(h, 0x4f812b23ded89672ull) << std::hex << "hash 0x" << h;
}

}  // namespace
}  // namespace fluctus::particles
