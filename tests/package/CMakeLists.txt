# Installs fluctus into a temporary prefix, then configures, builds and runs a
# small outside project that finds it with find_package(fluctus).
add_test(NAME test_package_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_test
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_package_test.cmake)
set_tests_properties(test_package_consumer PROPERTIES LABELS unit TIMEOUT 300)
