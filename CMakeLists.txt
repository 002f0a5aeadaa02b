cmake_minimum_required(VERSION 3.20)
project(fluctus VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Fluctuating hydrodynamics and hybrid particle-continuum (AMAR) fluids")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(FeatureSummary)

option(FLUCTUS_ENABLE_MPI "Build with MPI (parallel HDF5, domain decomposition)" ON)
option(FLUCTUS_ENABLE_TESTS "Build the GoogleTest unit, regression and MPI tests" ON)
option(FLUCTUS_ENABLE_BENCH "Build the Google Benchmark kernels under bench/" OFF)
option(FLUCTUS_ENABLE_SANITIZERS "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
add_feature_info(MPI FLUCTUS_ENABLE_MPI "domain decomposition and parallel HDF5")
add_feature_info(Tests FLUCTUS_ENABLE_TESTS "CTest suites: unit, regression, mpi")
add_feature_info(Bench FLUCTUS_ENABLE_BENCH "Google Benchmark kernels")
add_feature_info(Sanitizers FLUCTUS_ENABLE_SANITIZERS "ASan + UBSan")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# --- dependencies (all from Debian's packages; scripts/setup installs them) ---
if(FLUCTUS_ENABLE_MPI)
  find_package(MPI 3.0 REQUIRED COMPONENTS C)
  set(HDF5_PREFER_PARALLEL TRUE)
endif()
find_package(HDF5 1.10 REQUIRED COMPONENTS C)
if(FLUCTUS_ENABLE_MPI AND NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "fluctus: FLUCTUS_ENABLE_MPI=ON needs parallel HDF5 (Debian: libhdf5-openmpi-dev)")
elseif(NOT FLUCTUS_ENABLE_MPI AND HDF5_IS_PARALLEL)
  message(FATAL_ERROR "fluctus: FLUCTUS_ENABLE_MPI=OFF needs a serial HDF5 (Debian: libhdf5-dev), "
                      "but CMake found the parallel one (${HDF5_C_INCLUDE_DIRS}); set HDF5_ROOT to a serial HDF5")
endif()
find_package(tomlplusplus 3 REQUIRED)
find_package(Random123 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(FFTW REQUIRED)
set_package_properties(HDF5 PROPERTIES TYPE REQUIRED PURPOSE "field, diagnostics and checkpoint files")
set_package_properties(tomlplusplus PROPERTIES TYPE REQUIRED PURPOSE "input decks")

# --- per-target compile settings ---
add_library(fluctus_warnings INTERFACE)
target_compile_options(fluctus_warnings INTERFACE -Wall -Wextra -Wpedantic)
add_library(fluctus_sanitizers INTERFACE)
if(FLUCTUS_ENABLE_SANITIZERS)
  target_compile_options(fluctus_sanitizers INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(fluctus_sanitizers INTERFACE -fsanitize=address,undefined)
endif()
install(TARGETS fluctus_warnings fluctus_sanitizers EXPORT fluctusTargets)

add_subdirectory(src)
add_subdirectory(apps/fluctus)
add_subdirectory(examples/embed)

if(FLUCTUS_ENABLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FLUCTUS_ENABLE_BENCH)
  add_subdirectory(bench)
endif()

# --- installed CMake package: fluctus::fluctus ---
set(FLUCTUS_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/fluctus")
install(EXPORT fluctusTargets NAMESPACE fluctus:: DESTINATION "${FLUCTUS_INSTALL_CMAKEDIR}")
configure_package_config_file(cmake/fluctusConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/fluctusConfig.cmake"
  INSTALL_DESTINATION "${FLUCTUS_INSTALL_CMAKEDIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/fluctusConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fluctusConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/fluctusConfigVersion.cmake"
              cmake/FindRandom123.cmake
              cmake/FindFFTW.cmake
        DESTINATION "${FLUCTUS_INSTALL_CMAKEDIR}")
install(DIRECTORY examples/ DESTINATION "${CMAKE_INSTALL_DATADIR}/fluctus/examples"
        FILES_MATCHING PATTERN "*.toml")

feature_summary(WHAT ENABLED_FEATURES DISABLED_FEATURES PACKAGES_FOUND)
