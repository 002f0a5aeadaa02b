add_executable(fluctus_app main.cpp)
