// Exact discrete equilibrium theory (placeholder test while the library builds).
#include <gtest/gtest.h>

#include "fluctus/analysis/discrete_theory.hpp"
#include "fluctus/analysis/landau_placzek.hpp"

TEST(DiscreteTheory, Builds) { SUCCEED(); }
