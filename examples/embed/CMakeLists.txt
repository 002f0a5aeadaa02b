# A program that runs a simulation through the fluctus C++ API (see docs/user-guide.md).
add_executable(fluctus_embed_example embed.cpp)
target_link_libraries(fluctus_embed_example PRIVATE fluctus::fluctus fluctus_warnings fluctus_sanitizers)
