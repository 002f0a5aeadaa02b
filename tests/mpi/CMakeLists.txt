fluctus_add_test(test_mpi_decomposition SOURCES test_decomposition.cpp LABELS mpi RANKS 1 2 4)
fluctus_add_test(test_mpi_rng SOURCES test_rng_mpi.cpp LABELS mpi RANKS 1 2)
fluctus_add_test(test_mpi_io SOURCES test_io_mpi.cpp LABELS mpi RANKS 1 2)
fluctus_add_test(test_mpi_simulation SOURCES test_simulation_mpi.cpp LABELS mpi RANKS 1 2 4)
