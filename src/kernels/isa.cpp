// The ISA level of the kernels (src/kernels/isa.h). Compiled once, at the baseline ISA: it runs
// before anything knows what the CPU has.
#include "src/kernels/isa.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace mmism {
namespace kern {
namespace {

// The best level this CPU (and its OS: libgcc checks the XSAVE state too) runs. The features
// are exactly the -m flags of the variants (tools/cmake/isa_dispatch.cmake).
[[maybe_unused]] Isa cpu_best() {
#if defined(__x86_64__) && defined(MMISM_ISA_DISPATCH)
  __builtin_cpu_init();  // may run before libgcc's own constructor
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
    return Isa::Avx512;
  return avx2 ? Isa::Avx2 : Isa::Sse;
#else
  return Isa::Sse;
#endif
}

// What the one kernel variant of a build without dispatch was compiled for.
[[maybe_unused]] Isa compiled_level() {
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
  return Isa::Avx512;
#elif defined(__AVX2__) && defined(__FMA__)
  return Isa::Avx2;
#else
  return Isa::Sse;
#endif
}

struct Choice {
  Isa level = Isa::Sse;
  std::string note;
  Choice() {
#ifdef MMISM_ISA_DISPATCH
    level = isa_choose(std::getenv("MMISM_ISA"), cpu_best(), &note);
#else
    level = compiled_level();
    const char* request = std::getenv("MMISM_ISA");
    if (request && *request)
      note = std::string("MMISM_ISA=") + request +
             " is ignored: this build has no runtime ISA dispatch";
#endif
    if (!note.empty()) std::fprintf(stderr, "mmism: %s\n", note.c_str());
  }
};

const Choice& choice() {
  static const Choice c;
  return c;
}

}  // namespace

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::Avx512: return "avx512";
    case Isa::Avx2: return "avx2";
    case Isa::Sse: break;
  }
  return "sse";
}

Isa isa_choose(const char* request, Isa best, std::string* note) {
  note->clear();
  if (!request || !*request) return best;
  for (Isa isa : {Isa::Sse, Isa::Avx2, Isa::Avx512}) {
    if (std::strcmp(request, isa_name(isa)) != 0) continue;
    if (int(isa) <= int(best)) return isa;
    *note = std::string("MMISM_ISA=") + request + ": this CPU lacks " +
            (isa == Isa::Avx512 ? "AVX-512 F/BW/DQ/VL" : "AVX2 + FMA") + "; using " + isa_name(best);
    return best;
  }
  *note = std::string("MMISM_ISA=") + request +
          ": unknown level (expected avx512, avx2 or sse); using " + isa_name(best);
  return best;
}

Isa isa_level() { return choice().level; }

const std::string& isa_note() { return choice().note; }

std::string isa_summary() {
  std::string s = isa_name(isa_level());
#ifdef MMISM_ISA_DISPATCH
  s += std::string(" (runtime dispatch, CPU best ") + isa_name(cpu_best()) + ")";
#elif defined(__x86_64__)
  s += " (compiled in: no runtime dispatch)";
#else
  s = "baseline (compiled in: no runtime dispatch on this architecture)";
#endif
  return s;
}

}  // namespace kern
}  // namespace mmism
