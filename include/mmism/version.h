// The mmism version these headers belong to. tests/model checks these numbers against the CMake
// project version, so the two cannot drift apart; mmism::version() is the library's own.
#pragma once

#define MMISM_VERSION_MAJOR 0
#define MMISM_VERSION_MINOR 1
#define MMISM_VERSION_PATCH 0
#define MMISM_VERSION_STRING "0.1.0"

// Marks what the shared library exports (it is built with hidden visibility, MMISM_SHARED=ON).
#if defined(_WIN32)
#define MMISM_API
#else
#define MMISM_API __attribute__((visibility("default")))
#endif
