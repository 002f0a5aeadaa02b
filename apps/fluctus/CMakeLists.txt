# The driver: a thin shell over fluctus::sim.
add_executable(fluctus_app main.cpp)
set_target_properties(fluctus_app PROPERTIES OUTPUT_NAME fluctus)
target_link_libraries(fluctus_app PRIVATE fluctus::fluctus fluctus_warnings fluctus_sanitizers)
install(TARGETS fluctus_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# `ninja reference` regenerates the key tables of docs/input-reference.md.
add_custom_target(reference
  COMMAND ${CMAKE_COMMAND} -DFLUCTUS=$<TARGET_FILE:fluctus_app> -DDOC=${PROJECT_SOURCE_DIR}/docs/input-reference.md
          -P ${PROJECT_SOURCE_DIR}/cmake/UpdateReference.cmake
  DEPENDS fluctus_app VERBATIM COMMENT "Regenerating docs/input-reference.md")
