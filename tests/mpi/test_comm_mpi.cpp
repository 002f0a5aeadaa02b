// Comm::agree on 1, 2 and 4 ranks: an error thrown on some ranks only reaches
// every rank as the same collective Error (the lowest failing rank's); no
// error, no throw. The walled one-cell-per-rank layout fails on every rank.
#include <gtest/gtest.h>

#include <new>
#include <stdexcept>
#include <string>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/error.hpp"

using namespace fluctus;
using core::Comm;

namespace {

// The error every rank gets from `comm.agree(f)`; an empty message if none.
template <class F>
Error agreed(const Comm& comm, F&& f) {
  try {
    comm.agree(std::forward<F>(f));
  } catch (const Error& e) {
    return e;
  }
  return Error(ErrorKind::kRuntime, "", "");
}

}  // namespace

TEST(CommAgree, NoErrorNoThrow) {
  const Comm world = Comm::world();
  int calls = 0;
  EXPECT_NO_THROW(world.agree([&] { ++calls; }));
  EXPECT_EQ(calls, 1);
}

TEST(CommAgree, AnErrorOnTheLastRankReachesEveryRank) {
  const Comm world = Comm::world();
  const int last = world.size() - 1;
  const Error e = agreed(world, [&] {
    if (world.rank() == last) throw Error(ErrorKind::kConfig, "deck.toml:3", "bad on rank " + std::to_string(last));
  });
  EXPECT_TRUE(e.collective());
  EXPECT_EQ(e.kind(), ErrorKind::kConfig);
  EXPECT_EQ(e.where(), "deck.toml:3");
  EXPECT_EQ(e.message(), "bad on rank " + std::to_string(last));
}

TEST(CommAgree, TheLowestFailingRankSpeaks) {
  const Comm world = Comm::world();
  const Error e = agreed(world, [&] {
    if (world.rank() > 0 || world.size() == 1)
      throw Error(ErrorKind::kIo, "f.h5", "rank " + std::to_string(world.rank()));
  });
  EXPECT_TRUE(e.collective());
  EXPECT_EQ(e.kind(), ErrorKind::kIo);
  EXPECT_EQ(e.message(), world.size() == 1 ? "rank 0" : "rank 1");
}

TEST(CommAgree, ForeignExceptionsBecomeErrors) {
  const Comm world = Comm::world();
  const Error e = agreed(world, [&] {
    if (world.rank() == 0) throw std::logic_error("oops");
  });
  EXPECT_TRUE(e.collective());
  EXPECT_EQ(e.kind(), ErrorKind::kRuntime);
  EXPECT_EQ(e.message(), "internal error: oops");
  const Error m = agreed(world, [&] {
    if (world.rank() == world.size() - 1) throw std::bad_alloc();
  });
  EXPECT_EQ(m.message(), "out of memory");
}

TEST(CommAgree, AgreementsOnAnotherCommunicatorDoNotMix) {
  // The decomposition's communicator carries its own control duplicate.
  const Comm world = Comm::world();
  const core::Grid grid({4 * world.size(), 1, 1}, {1.0, 1.0, 1.0});
  const core::Decomposition dec(grid, world, {true, true, true});
  const Error e = agreed(dec.comm(), [&] {
    if (dec.rank() == 0) throw Error(ErrorKind::kNumerical, "cell (0,0,0)", "negative density");
  });
  EXPECT_TRUE(e.collective());
  EXPECT_EQ(e.message(), "negative density");
  EXPECT_DOUBLE_EQ(dec.comm().sum(1.0), double(world.size()));
}

TEST(CommAgree, WalledOneCellPerRankFailsOnEveryRank) {
  // Ghost width 2 with one cell per rank along a walled x: the first rank has
  // no low neighbour, but must refuse the layout as the others do.
  const Comm world = Comm::world();
  if (world.size() == 1) GTEST_SKIP() << "needs 2 ranks along x";
  const core::Grid grid({world.size(), 1, 1}, {1.0, 1.0, 1.0});
  const core::Decomposition dec(grid, world, {false, true, true});
  bool threw = false;
  try {
    (void)dec.layout(2);
  } catch (const Error& e) {
    threw = true;
    EXPECT_NE(e.message().find("exceeds the 1 cells per rank along x"), std::string::npos) << e.message();
  }
  EXPECT_TRUE(threw);
  EXPECT_EQ(world.sum(std::int64_t{threw}), std::int64_t{world.size()});
}
