// Which instruction set the kernels run with.
//
// A portable x86-64 build (MMISM_PORTABLE=ON) compiles every kernel of this folder three times --
// AVX-512 (F/BW/DQ/VL + FMA), AVX2 + FMA and the x86-64 baseline (SSE2) -- and picks one level
// for the whole process once, at load, from cpuid; MMISM_ISA=avx512|avx2|sse can only lower it.
// A value that is unknown or asks for more than the CPU has is not honoured: the process keeps
// the best level the CPU supports and says so once on stderr ("mmism: MMISM_ISA=..."), and
// isa_note() returns that line for `mmism info` / `mmism bench`. (Load time has nobody to throw
// to, and a kernel library must not end its host process.) Everything outside src/kernels stays
// at the baseline ISA. Native builds (-march=native) and other architectures have one variant.
// docs/performance.md ("Portable builds") has the numbers and tools/cmake/isa_dispatch.cmake the
// build.
#pragma once
#include <string>

namespace mmism {
namespace kern {

enum class Isa { Sse = 0, Avx2 = 1, Avx512 = 2 };  // the dispatch levels, lowest first

const char* isa_name(Isa isa);  // "sse", "avx2", "avx512"

// The level MMISM_ISA=`request` selects on a CPU whose best level is `best` (request null or
// empty: `best`). On an unknown value or one above `best`, returns `best` and sets *note to the
// reason; otherwise clears *note.
Isa isa_choose(const char* request, Isa best, std::string* note);

// The level this process runs (decided on the first call, made at load in a dispatching build).
// Builds without dispatch report the level they were compiled for.
Isa isa_level();
// One line for `mmism info`: the level and how it was chosen, e.g. "avx512 (runtime dispatch,
// CPU best avx512)" or "avx512 (compiled for this CPU, -march=native)".
std::string isa_summary();
// Empty, or why MMISM_ISA was not honoured.
const std::string& isa_note();

// Floats per SIMD packet of the kernel variant that actually runs: 16, 8 or 4 on x86-64 (a test
// checks it against isa_level(), proving the calls reach the chosen variant).
int kernel_packet_floats();

}  // namespace kern
}  // namespace mmism
