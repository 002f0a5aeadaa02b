// Unit tests of ParticleStore: the counting sort (every particle in its cell's
// range, stable within a cell, cell_id_order listing a cell in id order), that reordering keeps each particle's values
// together, capacity without per-step allocation, the initial Maxwellian and
// the sampled hydrodynamic fields. The checks are functions returning an
// AssertionResult, and each is shown to reject a deliberately corrupted store.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <set>
#include <tuple>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/core/rng.hpp"
#include "fluctus/particles/dsmc.hpp"
#include "fluctus/particles/initial_state.hpp"
#include "fluctus/particles/particle_store.hpp"
#include "fluctus/particles/sampling.hpp"

namespace fluctus::particles {
namespace {

using Values = std::tuple<double, double, double, double, double, double, int>;

std::map<std::uint64_t, Values> by_id(const ParticleStore& s) {
  std::map<std::uint64_t, Values> m;
  for (std::size_t i = 0; i < s.size(); ++i)
    m[s.id()[i]] = {s.x(0)[i], s.x(1)[i], s.x(2)[i], s.v(0)[i], s.v(1)[i], s.v(2)[i], s.species()[i]};
  return m;
}

// Every particle lies in its cell's range, the ranges tile [0, N), and
// cell_id_order lists the slots of each cell in increasing id order.
testing::AssertionResult sorted_by_cell(const ParticleStore& s, const CellIndexer& idx) {
  if (s.cell_begin(0) != 0 || s.cell_end(s.num_cells() - 1) != s.size())
    return testing::AssertionFailure() << "cell ranges do not cover the particles";
  std::vector<std::uint32_t> order;
  for (std::size_t c = 0; c < s.num_cells(); ++c) {
    if (s.cell_begin(c) > s.cell_end(c)) return testing::AssertionFailure() << "cell " << c << " has a negative range";
    for (std::uint32_t p = s.cell_begin(c); p < s.cell_end(c); ++p)
      if (idx.cell_of(s.x(0)[p], s.x(1)[p], s.x(2)[p]) != c)
        return testing::AssertionFailure() << "particle " << p << " (id " << s.id()[p] << ") is not in cell " << c;
    // Strictly increasing ids over slots of the range: each slot once (ids are unique).
    order.assign(s.cell_count(c), 0);
    s.cell_id_order(c, order.data());
    for (std::size_t k = 0; k < order.size(); ++k) {
      if (order[k] < s.cell_begin(c) || order[k] >= s.cell_end(c))
        return testing::AssertionFailure() << "cell_id_order of cell " << c << " leaves its range";
      if (k > 0 && s.id()[order[k]] <= s.id()[order[k - 1]])
        return testing::AssertionFailure() << "cell_id_order of cell " << c << " not increasing at " << k;
    }
  }
  return testing::AssertionSuccess();
}

std::map<std::uint64_t, std::size_t> slots(const ParticleStore& s) {
  std::map<std::uint64_t, std::size_t> m;
  for (std::size_t i = 0; i < s.size(); ++i) m[s.id()[i]] = i;
  return m;
}

// The sort is stable: within a cell the particles keep their previous relative order.
testing::AssertionResult stable(const std::map<std::uint64_t, std::size_t>& before, const ParticleStore& s) {
  for (std::size_t c = 0; c < s.num_cells(); ++c)
    for (std::uint32_t p = s.cell_begin(c) + 1; p < s.cell_end(c); ++p)
      if (before.at(s.id()[p]) <= before.at(s.id()[p - 1]))
        return testing::AssertionFailure() << "cell " << c << " changed the order of ids " << s.id()[p - 1]
                                           << " and " << s.id()[p];
  return testing::AssertionSuccess();
}

testing::AssertionResult same_particles(const std::map<std::uint64_t, Values>& before, const ParticleStore& s) {
  const auto after = by_id(s);
  if (after.size() != before.size() || after.size() != s.size())
    return testing::AssertionFailure() << "particle count or ids changed";
  for (const auto& [id, v] : before) {
    const auto it = after.find(id);
    if (it == after.end()) return testing::AssertionFailure() << "id " << id << " lost";
    if (it->second != v) return testing::AssertionFailure() << "values of id " << id << " changed";
  }
  return testing::AssertionSuccess();
}

// A box of 5 x 4 x 3 cells with particles of scrambled ids at random places.
struct Fixture {
  core::Grid grid{{5, 4, 3}, {5.0, 2.0, 6.0}, {-1.0, 0.5, 2.0}};
  CellIndexer idx{grid};
  ParticleStore store{static_cast<std::size_t>(grid.num_cells())};
  core::Rng rng{2024};

  void fill(std::size_t n) {
    for (std::size_t p = 0; p < n; ++p) {
      std::array<double, 3> x{}, v{};
      for (int d = 0; d < 3; ++d) {
        x[d] = grid.origin(d) + grid.length(d) * rng.uniform(core::RngPurpose::kTest, p, 0, 0, d);
        v[d] = rng.normal(core::RngPurpose::kTest, p, 0, 1, d);
      }
      // Ids in a scrambled order (a bijection of [0, n) for odd multipliers mod 2^k >= n).
      store.add(x, v, (p * 2654435761u) % 4096u, static_cast<std::uint8_t>(p % 3));
    }
  }
};

TEST(ParticleStore, CountingSortPutsEveryParticleInItsCellStably) {
  Fixture f;
  f.fill(1000);
  const auto before = by_id(f.store);
  const auto was = slots(f.store);
  f.store.sort_by_cell(f.idx);
  EXPECT_TRUE(f.store.sorted());
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
  EXPECT_TRUE(stable(was, f.store));
  EXPECT_TRUE(same_particles(before, f.store));
  std::size_t total = 0;
  for (std::size_t c = 0; c < f.store.num_cells(); ++c) total += f.store.cell_count(c);
  EXPECT_EQ(total, 1000u);
}

// The sort uses cells recorded by the caller (the streaming loop) and never a
// stale record: a non-const position access or an add forgets it.
TEST(ParticleStore, RecordedCellsAreUsedAndForgottenWhenPositionsMayChange) {
  Fixture f;
  f.fill(500);
  const auto before = by_id(f.store);
  const auto record = [&f](bool true_cells) {
    const ParticleStore& cs = f.store;
    std::uint32_t* cell = f.store.cell_buffer();
    for (std::size_t i = 0; i < cs.size(); ++i)
      cell[i] = true_cells ? f.idx.cell_of(cs.x(0)[i], cs.x(1)[i], cs.x(2)[i]) : 0u;
    f.store.record_cells();
  };
  record(true);
  f.store.sort_by_cell(f.idx);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
  EXPECT_TRUE(same_particles(before, f.store));
  // A wrong record (everyone in cell 0) is used as given: the check rejects it.
  record(false);
  f.store.sort_by_cell(f.idx);
  EXPECT_FALSE(sorted_by_cell(f.store, f.idx));
  EXPECT_EQ(f.store.cell_count(0), 500u);
  // ... but not after x() was handed out for writing, nor after an add.
  record(false);
  (void)f.store.x(1);
  f.store.sort_by_cell(f.idx);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
  record(false);
  f.store.add({0.0, 1.0, 3.0}, {0.0, 0.0, 0.0}, 9999);
  f.store.sort_by_cell(f.idx);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
  // The sort consumes the record: a second sort recomputes the cells.
  record(true);
  f.store.sort_by_cell(f.idx);
  f.store.sort_by_cell(f.idx);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
}

TEST(ParticleStore, SortAfterMovingKeepsOrderAndValues) {
  Fixture f;
  f.fill(2000);
  f.store.sort_by_cell(f.idx);
  // Move everyone (periodically) a little: most stay, some change cells; the
  // re-sort must keep the stored order within each cell.
  for (int rep = 0; rep < 5; ++rep) {
    for (std::size_t i = 0; i < f.store.size(); ++i)
      for (int d = 0; d < 3; ++d) {
        double& x = f.store.x(d)[i];
        x += 0.3 * f.store.v(d)[i];
        const double lo = f.grid.origin(d), len = f.grid.length(d);
        x = lo + std::fmod(std::fmod(x - lo, len) + len, len);
        if (x >= lo + len) x = lo;
      }
    const auto before = by_id(f.store);
    const auto was = slots(f.store);
    f.store.sort_by_cell(f.idx);
    EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
    EXPECT_TRUE(stable(was, f.store));
    EXPECT_TRUE(same_particles(before, f.store));
  }
}

TEST(ParticleStore, ChecksRejectCorruptedStores) {
  // The checks above must be able to fail: swap one particle's velocity, put a
  // particle in the wrong range, reverse two particles of a cell.
  Fixture f;
  f.fill(500);
  const auto before = by_id(f.store);
  const auto was = slots(f.store);
  f.store.sort_by_cell(f.idx);
  ASSERT_TRUE(sorted_by_cell(f.store, f.idx));
  ASSERT_TRUE(stable(was, f.store));
  std::swap(f.store.v(1)[3], f.store.v(1)[400]);
  EXPECT_FALSE(same_particles(before, f.store));
  std::swap(f.store.v(1)[3], f.store.v(1)[400]);
  ASSERT_TRUE(same_particles(before, f.store));
  // Two particles of different cells exchange positions: the cell check fails.
  std::size_t a = f.store.cell_begin(0), b = f.store.cell_begin(f.store.num_cells() - 1);
  std::swap(f.store.x(0)[a], f.store.x(0)[b]);
  EXPECT_FALSE(sorted_by_cell(f.store, f.idx));
  std::swap(f.store.x(0)[a], f.store.x(0)[b]);
  // Two particles of one cell exchange slots: still sorted, but not stably.
  std::size_t c = 0;
  while (f.store.cell_count(c) < 2) ++c;
  const std::size_t p = f.store.cell_begin(c), q = p + 1;
  for (int d = 0; d < 3; ++d) std::swap(f.store.x(d)[p], f.store.x(d)[q]);
  for (int d = 0; d < 3; ++d) std::swap(f.store.v(d)[p], f.store.v(d)[q]);
  std::swap(f.store.id()[p], f.store.id()[q]);
  std::swap(f.store.species()[p], f.store.species()[q]);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
  EXPECT_FALSE(stable(was, f.store));
}

// The in-place pass after a sort: most particles move a little (the window),
// a few jump from the first cells to the last (far ahead: the side list) and
// from the last to the first (far behind); every particle must keep its
// values and land in its cell, in its previous order.
TEST(ParticleStore, ResortAfterSmallAndFarMovesIsExact) {
  Fixture f;
  const std::size_t n = 4000;  // the fixture's ids are unique below 4096
  f.fill(n);
  f.store.sort_by_cell(f.idx);
  ASSERT_TRUE(sorted_by_cell(f.store, f.idx));
  for (int round = 0; round < 3; ++round) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int d = 0; d < 3; ++d) {
        const double lo = f.grid.origin(d), hi = lo + f.grid.length(d);
        double& x = f.store.x(d)[i];
        x += 0.3 * f.grid.dx(d) * (f.rng.uniform(core::RngPurpose::kTest, i, round + 1, 2, d) - 0.5);
        x = std::clamp(x, lo, std::nextafter(hi, lo));
      }
      // One in 50: to the far corner of the box (first cells <-> last cells).
      if (i % 50 == 7)
        for (int d = 0; d < 3; ++d) {
          const double lo = f.grid.origin(d), hi = lo + f.grid.length(d);
          double& x = f.store.x(d)[i];
          x = hi - (x - lo) - 1e-9;
          x = std::clamp(x, lo, std::nextafter(hi, lo));
        }
    }
    const auto before = by_id(f.store);
    const auto was = slots(f.store);
    f.store.sort_by_cell(f.idx);
    EXPECT_TRUE(sorted_by_cell(f.store, f.idx)) << "round " << round;
    EXPECT_TRUE(stable(was, f.store)) << "round " << round;
    EXPECT_TRUE(same_particles(before, f.store)) << "round " << round;
  }
}

// A box big enough for the sort's window (the fixture's 60 cells only ever
// take the cycle walk): small moves, far ones (which wait in the heap), a
// complete reshuffle (back to the cycle walk) and particles added between
// sorts.
TEST(ParticleStore, SteadyStateSortsAreExactAndStable) {
  const core::Grid grid{{12, 12, 12}, {12.0, 12.0, 12.0}, {0.0, 0.0, 0.0}};
  const CellIndexer idx{grid};
  ParticleStore store{static_cast<std::size_t>(grid.num_cells())};
  const core::Rng rng{77};
  constexpr std::size_t n = 12000;
  for (std::size_t p = 0; p < n; ++p) {
    std::array<double, 3> x{}, v{};
    for (int d = 0; d < 3; ++d) {
      x[d] = 12.0 * rng.uniform(core::RngPurpose::kTest, p, 0, 0, d);
      v[d] = rng.normal(core::RngPurpose::kTest, p, 0, 1, d);
    }
    store.add(x, v, (p * 2654435761u) % 16384u);
  }
  store.sort_by_cell(idx);
  ASSERT_TRUE(sorted_by_cell(store, idx));
  for (std::uint32_t round = 1; round <= 8; ++round) {
    const bool reshuffle = round == 5;
    for (std::size_t i = 0; i < store.size(); ++i)
      for (int d = 0; d < 3; ++d) {
        double& x = store.x(d)[i];
        const double u = rng.uniform(core::RngPurpose::kTest, store.id()[i], round, 1, d);
        if (reshuffle) {
          x = 12.0 * u;
        } else if (i % 400 == 3) {
          x = 12.0 - x;  // to the far corner: past the window
        } else {
          x += 0.6 * (u - 0.5);
        }
        x = std::clamp(x, 0.0, std::nextafter(12.0, 0.0));
      }
    if (round == 7)
      for (std::uint32_t k = 0; k < 50; ++k)
        store.add({0.5 + 0.2 * k, 6.5, 11.9}, {0.0, 0.0, 0.0}, 20000 + k);
    const auto before = by_id(store);
    const auto was = slots(store);
    store.sort_by_cell(idx);
    EXPECT_TRUE(sorted_by_cell(store, idx)) << "round " << round;
    if (round != 7) {
      EXPECT_TRUE(stable(was, store)) << "round " << round;  // (the added ones have no old slot)
    }
    EXPECT_TRUE(same_particles(before, store)) << "round " << round;
  }
}

// Particles marked with drop_at_sort leave at the sort; the others keep
// their values and order. Marks whose recorded cells were forgotten throw.
TEST(ParticleStore, DropAtSortRemovesTheMarkedOnly) {
  Fixture f;
  f.fill(3000);
  f.store.sort_by_cell(f.idx);
  const ParticleStore& view = f.store;
  std::map<std::uint64_t, Values> keep = by_id(f.store);
  const auto was = slots(f.store);
  std::uint32_t* cell = f.store.cell_buffer();
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < view.size(); ++i) {
    cell[i] = f.idx.cell_of(view.x(0)[i], view.x(1)[i], view.x(2)[i]);
    if (i % 7 == 2) {
      f.store.drop_at_sort(i);
      keep.erase(view.id()[i]);
      ++dropped;
    }
  }
  f.store.record_cells();
  f.store.sort_by_cell(f.idx);
  EXPECT_EQ(f.store.size(), 3000 - dropped);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx));
  EXPECT_TRUE(stable(was, f.store));
  EXPECT_TRUE(same_particles(keep, f.store));

  f.store.drop_at_sort(0);
  f.store.record_cells();
  (void)f.store.x(0);  // positions taken for writing: the recorded cells are forgotten
  EXPECT_THROW(f.store.sort_by_cell(f.idx), fluctus::Error);
  // clear() forgets the marks with the particles.
  f.store.drop_at_sort(0);
  f.store.clear();
  f.fill(100);
  EXPECT_NO_THROW(f.store.sort_by_cell(f.idx));
  EXPECT_EQ(f.store.size(), 100u);
}

// cell_id_order on ids above 2^32 (whose low words alone would order them
// wrongly), in cells of up to 8, 16, 32 and more than 32 particles.
TEST(ParticleStore, CellIdOrderWithWideIds) {
  for (const std::size_t n : {std::size_t{300}, std::size_t{700}, std::size_t{1500}, std::size_t{2500}}) {
    Fixture f;
    f.fill(n);
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t& id = f.store.id()[i];
      if (i % 3 == 0) id += std::uint64_t{5} << 40;
      else if (i % 3 == 1) id += std::uint64_t{1} << 32;
    }
    f.store.sort_by_cell(f.idx);
    EXPECT_TRUE(sorted_by_cell(f.store, f.idx)) << n << " particles";
  }
  // Ids below 2^32 are ranked by their low words; one wide id added later
  // (by add, not through id()) must bring back the full compare: its low word
  // is below every other id's.
  Fixture f;
  f.fill(400);
  f.store.sort_by_cell(f.idx);
  ASSERT_TRUE(sorted_by_cell(f.store, f.idx));
  for (std::uint32_t k = 0; k < 16; ++k)
    f.store.add({f.grid.origin(0) + 0.1, f.grid.origin(1) + 0.1, f.grid.origin(2) + 0.1}, {0.0, 0.0, 0.0},
                (std::uint64_t{1} << 32) + k);
  f.store.sort_by_cell(f.idx);
  EXPECT_TRUE(sorted_by_cell(f.store, f.idx)) << "wide ids added after a sort of narrow ones";
  // ... and one set by set_id (how the Migrator writes its arrivals).
  Fixture g;
  g.fill(400);
  g.store.sort_by_cell(g.idx);
  ASSERT_TRUE(sorted_by_cell(g.store, g.idx));
  for (std::size_t i = 0; i < 400; i += 7) g.store.set_id(i, (std::uint64_t{1} << 32) + i);
  g.store.sort_by_cell(g.idx);
  EXPECT_TRUE(sorted_by_cell(g.store, g.idx)) << "wide ids set after a sort of narrow ones";
}

// Every version of the rank kernel behind cell_id_order (64-bit ids, low
// 32-bit words, and the AVX-512 one where the CPU has it) lists 1 to 32
// random unique ids in increasing order, offset by b.
TEST(ParticleStore, EveryRankKernelOrdersIds) {
  const core::Rng rng(77);
  std::printf("[store] AVX-512 rank kernel %s\n", detail::rank_ids_have_avx512() ? "tested" : "not available here");
  for (std::uint32_t n = 1; n <= 32; ++n) {
    for (std::uint32_t trial = 0; trial < 20; ++trial) {
      std::set<std::uint64_t> unique;
      std::uint32_t k = 0;
      while (unique.size() < n)
        unique.insert(static_cast<std::uint64_t>(rng.uniform(core::RngPurpose::kTest, n, trial, 0, k++) * 4294967296.0));
      std::vector<std::uint64_t> ids(unique.begin(), unique.end());
      std::rotate(ids.begin(), ids.begin() + trial % n, ids.end());
      std::reverse(ids.begin(), ids.begin() + (trial * 7) % (n + 1));
      const std::uint32_t b = 1000 + trial;
      for (const bool low : {false, true}) {
        for (const bool avx : {false, true}) {
          std::vector<std::uint32_t> order(n, 0);
          detail::rank_ids(ids.data(), n, b, order.data(), low, avx);
          for (std::uint32_t r = 0; r < n; ++r) {
            ASSERT_GE(order[r], b);
            ASSERT_LT(order[r], b + n);
            if (r > 0) {
              ASSERT_LT(ids[order[r - 1] - b], ids[order[r] - b]) << n << " ids, low words " << low << ", avx512 " << avx;
            }
          }
        }
      }
    }
  }
}

TEST(ParticleStore, CapacityIsReusedAndBytesPerParticleCounted) {
  Fixture f;
  f.store.reserve(3000);
  f.fill(3000);
  // The sort permutes in place: the arrays never move, nothing is allocated
  // once the window has grown.
  std::array<const void*, 8> before{};
  for (int d = 0; d < 3; ++d) before[static_cast<std::size_t>(d)] = f.store.x(d);
  for (int d = 0; d < 3; ++d) before[static_cast<std::size_t>(d + 3)] = f.store.v(d);
  before[6] = f.store.id();
  before[7] = f.store.species();
  for (int s = 0; s < 3; ++s) f.store.sort_by_cell(f.idx);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(f.store.x(d), before[static_cast<std::size_t>(d)]);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(f.store.v(d), before[static_cast<std::size_t>(d + 3)]);
  EXPECT_EQ(static_cast<const void*>(f.store.id()), before[6]);
  EXPECT_EQ(static_cast<const void*>(f.store.species()), before[7]);
  EXPECT_EQ(ParticleStore::kBytesPerSlot, 61u);
  // 61 B per slot + 4 B offsets (62 of them: the cells' starts, the end,
  // the end of the dropped) for 60 cells, capacity == size, the window of an
  // unchanged order (the smallest reach, 64 slots: a 32-bit word each, in
  // the same scratch as the 62 counters, so 64 words) and the pool's first
  // 64 entries (64 B each, and a 32-bit free-list word each).
  EXPECT_NEAR(f.store.bytes_per_particle(), 61.0 + (4.0 * 62 + 4.0 * 64 + 64 * (64.0 + 4.0)) / 3000.0, 1e-12);
  f.store.remove(0);
  EXPECT_EQ(f.store.size(), 2999u);
  EXPECT_FALSE(f.store.sorted());
}

// A window widened for one sort (the particles of the first five cells moved
// ten cells on, several hundred slots ahead), and the pool of those waiting,
// are given back by the next sort of a steady order, so that the memory does
// not keep a start-up high-water mark.
TEST(ParticleStore, WideWindowIsGivenBack) {
  Fixture f;
  f.store.reserve(3000);
  f.fill(3000);
  f.store.sort_by_cell(f.idx);
  f.store.sort_by_cell(f.idx);
  const double steady = f.store.bytes_per_particle();
  // Cell 15 of the 5 x 4 x 3 grid is (0, 3, 0): its centre.
  const std::array<double, 3> centre{f.grid.origin(0) + 0.5 * f.grid.dx(0), f.grid.origin(1) + 3.5 * f.grid.dx(1),
                                     f.grid.origin(2) + 0.5 * f.grid.dx(2)};
  for (std::uint32_t p = 0; p < f.store.cell_end(4); ++p)
    for (int d = 0; d < 3; ++d) f.store.x(d)[p] = centre[static_cast<std::size_t>(d)];
  f.store.sort_by_cell(f.idx);
  ASSERT_TRUE(sorted_by_cell(f.store, f.idx));
  const double wide = f.store.bytes_per_particle();
  EXPECT_GT(wide, steady + 4.0 * 512 / 3000.0) << "the window did not widen (reach of at least 512 slots)";
  f.store.sort_by_cell(f.idx);
  const double after = f.store.bytes_per_particle();
  std::printf("[store] bytes per particle: steady %.4f, wide window %.4f, next sort %.4f\n", steady, wide, after);
  EXPECT_NEAR(after, steady, 1e-12) << "the wide window or the pool it needed was kept";
}

TEST(ParticleStore, CellIndexerClampsTheBoxFaces) {
  const core::Grid g({4, 2, 1}, {4.0, 1.0, 1.0});
  const CellIndexer idx(g);
  EXPECT_EQ(idx.cell_of(0.0, 0.0, 0.0), 0u);
  EXPECT_EQ(idx.cell_of(3.999, 0.99, 0.5), 7u);
  EXPECT_EQ(idx.cell_of(4.0, 1.0, 1.0), 7u);    // on the top faces
  EXPECT_EQ(idx.cell_of(-1e-300, 0.5, 0.5), 4u);  // just below the low face
  EXPECT_EQ(idx.cell_of(1.5, 0.2, 0.0), 1u);
}

TEST(InitialState, MaxwellianHasTheAskedMomentsAndIsReproducible) {
  const core::Grid g({10, 10, 10}, {10.0, 10.0, 10.0});
  const core::Rng rng(7);
  ParticleStore s(g.num_cells());
  MaxwellianInit init;
  init.particles_per_cell = 20;
  init.k_B_T = 2.0;
  init.velocity = {0.5, -1.0, 0.0};
  const double m = 2.0;
  ASSERT_EQ(init_maxwellian(s, g, init, m, rng), 20000u);
  // 2e4 samples per component: mean to sigma/sqrt(N) = 0.007, variance to sqrt(2/N) = 1%.
  for (int d = 0; d < 3; ++d) {
    double sum = 0, sum2 = 0, xs = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      sum += s.v(d)[i];
      xs += s.x(d)[i];
    }
    const double mean = sum / s.size();
    for (std::size_t i = 0; i < s.size(); ++i) sum2 += (s.v(d)[i] - mean) * (s.v(d)[i] - mean);
    EXPECT_NEAR(mean, init.velocity[d], 5 * std::sqrt(init.k_B_T / m / s.size()));
    EXPECT_NEAR(sum2 / s.size(), init.k_B_T / m, 5 * std::sqrt(2.0 / s.size()) * init.k_B_T / m);
    EXPECT_NEAR(xs / s.size(), 5.0, 5 * 10.0 / std::sqrt(12.0 * s.size()));
  }
  ParticleStore t(g.num_cells());
  init_maxwellian(t, g, init, m, rng);
  for (std::size_t i = 0; i < s.size(); ++i) {
    ASSERT_EQ(s.v(2)[i], t.v(2)[i]);
    ASSERT_EQ(s.x(1)[i], t.x(1)[i]);
  }
}

TEST(Sampling, CellSumsOfKnownParticles) {
  const core::Grid g({2, 1, 1}, {2.0, 1.0, 0.5});  // cell volume 0.5
  ParticleStore s(2);
  s.add({0.2, 0.5, 0.1}, {1.0, 0.0, 0.0}, 0);
  s.add({0.7, 0.5, 0.1}, {0.0, 2.0, 0.0}, 1);
  s.add({1.5, 0.5, 0.1}, {1.0, 1.0, 1.0}, 2);
  s.sort_by_cell(CellIndexer(g));
  core::Field f = make_hydro_field(g);
  const double m = 2.0, neff = 3.0, w = neff * m / 0.5;
  sample_hydro(s, g, m, neff, f);
  EXPECT_DOUBLE_EQ(f(0, 0, 0, 0), 2 * w);
  EXPECT_DOUBLE_EQ(f(1, 0, 0, 0), w * 1.0);
  EXPECT_DOUBLE_EQ(f(2, 0, 0, 0), w * 2.0);
  EXPECT_DOUBLE_EQ(f(3, 0, 0, 0), 0.0);
  EXPECT_DOUBLE_EQ(f(4, 0, 0, 0), 0.5 * w * 5.0);
  EXPECT_DOUBLE_EQ(f(0, 1, 0, 0), w);
  EXPECT_DOUBLE_EQ(f(4, 1, 0, 0), 0.5 * w * 3.0);
  HydroSampler h(g, m, neff);
  h.accumulate(s);
  s.v(0)[0] = 3.0;  // particle id 0 stays first in cell 0
  h.accumulate(s);
  EXPECT_EQ(h.samples(), 2);
  const core::Field a = h.average();
  EXPECT_DOUBLE_EQ(a(1, 0, 0, 0), w * 2.0);
  EXPECT_DOUBLE_EQ(h.mean_count(0), 2.0);
  EXPECT_DOUBLE_EQ(h.mean_count(1), 1.0);
}

TEST(Refine, RefinesActiveDirectionsOnly) {
  const core::Grid hydro({8, 4, 1}, {8.0, 4.0, 1.0}, {1.0, 0.0, 0.0});
  const core::Grid p = refine(hydro, {2, 3, 4});
  EXPECT_EQ(p.cells(), (std::array<int, 3>{16, 12, 1}));
  EXPECT_DOUBLE_EQ(p.origin(0), 1.0);
  EXPECT_DOUBLE_EQ(p.length(2), 1.0);
}

}  // namespace
}  // namespace fluctus::particles
