# Physics observables against theory, with statistical error bars.
fluctus_add_test(test_llns_deterministic SOURCES test_llns_deterministic.cpp LABELS regression)
fluctus_add_test(test_llns_equilibrium SOURCES test_llns_equilibrium.cpp LABELS regression TIMEOUT 600)
fluctus_add_test(test_llns_conservation SOURCES test_llns_conservation.cpp LABELS regression)
