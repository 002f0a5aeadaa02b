find_package(GTest REQUIRED)
include(GoogleTest)

set(FLUCTUS_MPIEXEC "${MPIEXEC_EXECUTABLE}")
set(FLUCTUS_MPI_FLAGS --oversubscribe --allow-run-as-root ${MPIEXEC_PREFLAGS})

# fluctus_add_test(NAME SOURCES files... LABELS labels... [RANKS n...] [TIMEOUT s])
# One executable per NAME, linked to the library and the MPI-aware gtest main.
# With RANKS, one CTest test per rank count, `NAME_np<N>`, run under mpiexec.
add_library(fluctus_test_main STATIC support/gtest_mpi_main.cpp)
target_link_libraries(fluctus_test_main PUBLIC fluctus::fluctus GTest::gtest fluctus_warnings fluctus_sanitizers)
target_include_directories(fluctus_test_main PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(fluctus_test_main PUBLIC
  FLUCTUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FLUCTUS_BINARY_DIR="${PROJECT_BINARY_DIR}")

function(fluctus_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LABELS;RANKS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE fluctus_test_main)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  if(T_RANKS AND FLUCTUS_ENABLE_MPI)
    foreach(np IN LISTS T_RANKS)
      add_test(NAME ${name}_np${np}
               COMMAND ${FLUCTUS_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${np} ${FLUCTUS_MPI_FLAGS}
                       $<TARGET_FILE:${name}>)
      set_tests_properties(${name}_np${np} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
                           PROCESSORS ${np})
    endforeach()
  else()
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

add_subdirectory(unit)
add_subdirectory(regression)
if(FLUCTUS_ENABLE_MPI)
  add_subdirectory(mpi)
endif()
add_subdirectory(package)

# The driver, end to end (exit codes, messages, files, restart; 1 and 2 ranks).
add_test(NAME test_driver
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/driver/test_driver.sh $<TARGET_FILE:fluctus_app>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/driver_work ${FLUCTUS_MPIEXEC})
set_tests_properties(test_driver PROPERTIES LABELS "unit;mpi" TIMEOUT 300 PROCESSORS 2)
# The driver where it used to hang, crash or lose data: one-rank failures,
# a full disk, long paths, bad physics, restarts (1 and 2 ranks).
add_test(NAME test_driver_reliability
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/driver/test_reliability.sh $<TARGET_FILE:fluctus_app>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/reliability_work ${FLUCTUS_MPIEXEC})
set_tests_properties(test_driver_reliability PROPERTIES LABELS "mpi" TIMEOUT 600 PROCESSORS 2)

# The Python post-processing package (python/) on a real run of the driver.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME test_python_reader COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_reader.py $<TARGET_FILE:fluctus_app> ${CMAKE_CURRENT_BINARY_DIR}/python_work)
  set_tests_properties(test_python_reader PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;MPLBACKEND=Agg")
  add_test(NAME test_python_vacf COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_vacf.py $<TARGET_FILE:fluctus_app> ${CMAKE_CURRENT_BINARY_DIR}/python_vacf_work)
  set_tests_properties(test_python_vacf PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;MPLBACKEND=Agg")
endif()
