# The driver: a thin shell over fluctus::sim.
add_executable(fluctus_app main.cpp)
set_target_properties(fluctus_app PROPERTIES OUTPUT_NAME fluctus)
target_link_libraries(fluctus_app PRIVATE fluctus::fluctus fluctus_warnings fluctus_sanitizers)
install(TARGETS fluctus_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
