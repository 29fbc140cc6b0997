# Cross-compiling the inference core for ARM64 (Debian's g++-aarch64-linux-gnu):
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=tools/cmake/aarch64-linux-gnu.cmake \
#         -DMMISM_PORTABLE=ON -DMMISM_BUILD_IO=OFF -DMMISM_BUILD_TESTS=OFF -DMMISM_BUILD_BENCH=OFF
#   cmake --build build-arm64 --target mmism
# tools/cross-arm64 does this and also builds and runs the core's tests under qemu.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# The core's dependencies are header-only (Eigen, nlohmann-json): their host CMake configs serve.
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# Tests run through user-mode qemu (Debian's qemu-user-static) with the cross toolchain's
# loader and libraries: add_test commands get this prefix.
find_program(MMISM_QEMU_AARCH64 qemu-aarch64-static)
if(MMISM_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${MMISM_QEMU_AARCH64} -L /usr/aarch64-linux-gnu)
endif()
