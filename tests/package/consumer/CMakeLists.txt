# An outside project using an installed fluctus.
cmake_minimum_required(VERSION 3.20)
project(fluctus_consumer LANGUAGES C CXX)
find_package(fluctus 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE fluctus::fluctus)
