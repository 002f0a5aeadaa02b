# The fluctus library: one target, fluctus::fluctus, with sources listed by name.
find_package(Git QUIET)
set(FLUCTUS_GIT_COMMIT "unknown")
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" rev-parse --short=12 HEAD
                  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}" OUTPUT_VARIABLE FLUCTUS_GIT_COMMIT
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT FLUCTUS_GIT_COMMIT)
    set(FLUCTUS_GIT_COMMIT "unknown")
  endif()
endif()
if(FLUCTUS_ENABLE_MPI)
  set(FLUCTUS_HAVE_MPI 1)
else()
  set(FLUCTUS_HAVE_MPI 0)
endif()
configure_file("${PROJECT_SOURCE_DIR}/include/fluctus/core/version.hpp.in"
               "${PROJECT_BINARY_DIR}/include/fluctus/core/version.hpp" @ONLY)

add_library(fluctus
  analysis/discrete_theory.cpp
  analysis/staggered_theory.cpp
  analysis/landau_placzek.cpp
  analysis/linear_stochastic_rk3.cpp
  analysis/structure_factor.cpp
  analysis/dynamic_structure_factor.cpp
  analysis/hnc.cpp
  analysis/multi_tau_correlator.cpp
  core/comm.cpp
  core/config.cpp
  core/decomposition.cpp
  core/face_set.cpp
  core/field.cpp
  core/grid.cpp
  core/huge_pages.cpp
  core/log.cpp
  core/poisson.cpp
  core/rng.cpp
  core/timers.cpp
  core/units.cpp
  io/h5_file.cpp
  io/xdmf.cpp
  io/time_series.cpp
  io/checkpoint.cpp
  io/output.cpp
  llns/boundary.cpp
  llns/collocated_rk3.cpp
  llns/flux_register.cpp
  llns/params.cpp
  llns/staggered_rk3.cpp
  llns/initial_state.cpp
  particles/particle_store.cpp particles/boundary.cpp particles/collision_model.cpp particles/ntc_hard_sphere.cpp particles/sampling.cpp particles/initial_state.cpp particles/dsmc.cpp
  particles/face_tally.cpp particles/face_source.cpp particles/stress_sampler.cpp particles/chapman_enskog.cpp
  particles/particle_domain.cpp particles/migration.cpp
  particles/cell_list.cpp particles/isotropic_dsmc.cpp particles/stochastic_hard_spheres.cpp
  structures/bead.cpp structures/piston.cpp structures/structure_set.cpp
  coupling/amar_coupler.cpp
  coupling/conservation.cpp
  coupling/hybrid_params.cpp
  coupling/reservoir.cpp
  sim/registry.cpp
  sim/simulation.cpp
  sim/noise_probe.cpp
  sim/continuum.cpp
  sim/continuum_deck.cpp
  sim/hybrid.cpp
  sim/hybrid_deck.cpp
  sim/structure_factor_probe.cpp
  sim/correlator_probe.cpp
  sim/probe_support.cpp
  sim/particles_deck.cpp
  sim/particle_engine.cpp
  sim/particles.cpp
)
add_library(fluctus::fluctus ALIAS fluctus)
set_target_properties(fluctus PROPERTIES EXPORT_NAME fluctus POSITION_INDEPENDENT_CODE ON)
target_compile_features(fluctus PUBLIC cxx_std_20)
target_include_directories(fluctus PUBLIC
  "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>"
  "$<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(fluctus
  PUBLIC hdf5::hdf5 tomlplusplus::tomlplusplus
  PRIVATE Random123::Random123 fluctus_warnings fluctus_sanitizers)
target_link_libraries(fluctus PUBLIC Eigen3::Eigen)  # the analysis headers use Eigen types
target_link_libraries(fluctus PRIVATE FFTW::fftw3)
if(FLUCTUS_ENABLE_MPI)
  target_link_libraries(fluctus PUBLIC MPI::MPI_C)
  target_link_libraries(fluctus PRIVATE FFTW::fftw3_mpi)
  # The C API only: keep mpi.h from pulling in the deprecated C++ bindings.
  target_compile_definitions(fluctus PUBLIC OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()
# The random-number kernels are the continuum's hot loop: -O3 for the batched
# Philox and ziggurat passes, and no FMA contraction, so the doubles they
# produce are the same on every machine and build.
set_source_files_properties(core/rng.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=off")
# The LLNS flux kernels: `#pragma omp simd` (no OpenMP runtime) marks the row
# loops whose arrays are distinct, so they vectorise; sqrt need not set errno
# (nothing reads it), so it can be vectorised too; the kernels are cloned per
# ISA (SSE2/AVX2/AVX-512) and, without FMA contraction, every clone gives the
# same doubles as the scalar code.
set_source_files_properties(llns/collocated_rk3.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;-fno-math-errno;-ffp-contract=off")
# The particle streaming loop: the same treatment (omp simd, ISA clones, no
# FMA contraction, so every clone moves particles to the same doubles).
set_source_files_properties(particles/boundary.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;-ffp-contract=off")
# The NTC sweep: sqrt need not set errno (nothing reads it), so it is a single
# instruction with no branch to a library call; no FMA contraction, so its
# AVX-512 kernel gives the doubles of the scalar loop.
set_source_files_properties(particles/ntc_hard_sphere.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")

install(TARGETS fluctus EXPORT fluctusTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/fluctus" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp")
install(FILES "${PROJECT_BINARY_DIR}/include/fluctus/core/version.hpp"
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fluctus/core)
