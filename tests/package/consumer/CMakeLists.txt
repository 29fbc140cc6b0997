# A separate project that uses an installed mmism through find_package (tests/package).
cmake_minimum_required(VERSION 3.18)
project(mmism_consumer CXX)
find_package(mmism REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE mmism::mmism)
