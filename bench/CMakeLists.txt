# Google Benchmark kernels (FLUCTUS_ENABLE_BENCH=ON). Build them in a Release
# tree; run e.g. `bench/bench_rng --benchmark_min_time=0.5`.
find_package(benchmark REQUIRED)
find_package(GSL REQUIRED)

# Random numbers: Rng::fill_normal / fill_uniform / normal against GSL's
# Mersenne twister + ziggurat, in normals per second.
add_executable(bench_rng bench_rng.cpp)
target_link_libraries(bench_rng PRIVATE fluctus::fluctus benchmark::benchmark GSL::gsl
                                        Random123::Random123 fluctus_warnings)

# Halo exchange of a 64³ field: `mpirun -n 2 bench/bench_halo`.
add_executable(bench_halo bench_halo.cpp)
target_link_libraries(bench_halo PRIVATE fluctus::fluctus benchmark::benchmark fluctus_warnings)

# LLNS cell-updates per second (collocated and staggered) with the breakdown: `mpirun -n 2 bench/bench_llns`.
add_executable(bench_llns bench_llns.cpp)
target_link_libraries(bench_llns PRIVATE fluctus::fluctus benchmark::benchmark fluctus_warnings)

# DSMC particle-steps per second in a closed specular box (10^5-10^7 particles, 1 rank):
# `bench/bench_dsmc --benchmark_min_time=2`.
add_executable(bench_dsmc bench_dsmc.cpp)
target_link_libraries(bench_dsmc PRIVATE fluctus::fluctus benchmark::benchmark fluctus_warnings)

# Grid-free idsmc / shsd particle-steps per second at 10^5 particles: `bench/bench_idsmc --benchmark_min_time=2`.
add_executable(bench_idsmc bench_idsmc.cpp)
target_link_libraries(bench_idsmc PRIVATE fluctus::fluctus benchmark::benchmark fluctus_warnings)

# Samples per second of the multi-tau correlator against its maximum lag (constant): `bench/bench_multi_tau`.
add_executable(bench_multi_tau bench_multi_tau.cpp)
target_link_libraries(bench_multi_tau PRIVATE fluctus::fluctus benchmark::benchmark fluctus_warnings)
