# A separate project that uses an installed mmism through find_package alone (tests/package).
cmake_minimum_required(VERSION 3.18)
project(mmism_consumer C CXX)
find_package(mmism 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE mmism::mmism mmism::io)
add_executable(consumer_c main.c)
target_link_libraries(consumer_c PRIVATE mmism::mmism)
