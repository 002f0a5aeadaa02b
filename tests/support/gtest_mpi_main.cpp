// GoogleTest main for every fluctus test: initialises MPI, lets only rank 0
// print, and makes a test fail on every rank if it failed on any.
#include <gtest/gtest.h>

#include "fluctus/core/comm.hpp"

namespace {
// Silences the default printer on ranks other than 0.
class QuietListener : public testing::EmptyTestEventListener {};
}  // namespace

int main(int argc, char** argv) {
  fluctus::core::MpiSession mpi(&argc, &argv);
  testing::InitGoogleTest(&argc, argv);
  const fluctus::core::Comm world = fluctus::core::Comm::world();
  if (world.rank() != 0) {
    auto& listeners = testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
    listeners.Append(new QuietListener);
  }
  const int local = RUN_ALL_TESTS();
  // Any rank's failure fails the whole test.
  return world.any(local != 0) ? 1 : 0;
}
