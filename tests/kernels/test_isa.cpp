// The ISA level of the kernels (src/kernels/isa.h): how MMISM_ISA is read, and that the kernel
// calls reach the variant of the level the process reports. ctest runs this binary with
// MMISM_ISA unset, =avx2 and =sse (and tools/test under qemu as older CPUs).
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "src/kernels/isa.h"

namespace mmism {
namespace kern {
namespace {

TEST(KernelsIsa, UnsetOrEmptyRequestTakesTheCpuBest) {
  std::string note = "stale";
  EXPECT_EQ(isa_choose(nullptr, Isa::Avx512, &note), Isa::Avx512);
  EXPECT_EQ(note, "");
  EXPECT_EQ(isa_choose("", Isa::Avx2, &note), Isa::Avx2);
  EXPECT_EQ(note, "");
}

TEST(KernelsIsa, RequestCanOnlyGoDown) {
  std::string note;
  EXPECT_EQ(isa_choose("sse", Isa::Avx512, &note), Isa::Sse);
  EXPECT_EQ(note, "");
  EXPECT_EQ(isa_choose("avx2", Isa::Avx512, &note), Isa::Avx2);
  EXPECT_EQ(isa_choose("avx512", Isa::Avx512, &note), Isa::Avx512);
  EXPECT_EQ(note, "");
  EXPECT_EQ(isa_choose("avx512", Isa::Avx2, &note), Isa::Avx2);
  EXPECT_EQ(note, "MMISM_ISA=avx512: this CPU lacks AVX-512 F/BW/DQ/VL; using avx2");
  EXPECT_EQ(isa_choose("avx2", Isa::Sse, &note), Isa::Sse);
  EXPECT_EQ(note, "MMISM_ISA=avx2: this CPU lacks AVX2 + FMA; using sse");
}

TEST(KernelsIsa, UnknownRequestKeepsTheCpuBestAndSaysWhy) {
  std::string note;
  for (const char* bad : {"AVX2", "avx", "sse4.2", " sse", "native"}) {
    EXPECT_EQ(isa_choose(bad, Isa::Avx2, &note), Isa::Avx2) << bad;
    EXPECT_EQ(note, std::string("MMISM_ISA=") + bad +
                        ": unknown level (expected avx512, avx2 or sse); using avx2");
  }
}

TEST(KernelsIsa, CallsReachTheVariantOfTheReportedLevel) {
  const int packet[] = {4, 8, 16};  // floats per packet at sse, avx2, avx512
  EXPECT_EQ(kernel_packet_floats(), packet[int(isa_level())]) << isa_summary();
}

TEST(KernelsIsa, HonoursAValidRequest) {
  const char* request = std::getenv("MMISM_ISA");
  if (!request || !*request || !isa_note().empty()) GTEST_SKIP() << "no request to honour: " << isa_note();
  EXPECT_STREQ(isa_name(isa_level()), request);
}

// tools/test-isa says which level the CPU (a qemu model) must get without MMISM_ISA.
TEST(KernelsIsa, CpuGetsTheExpectedLevel) {
  const char* expected = std::getenv("MMISM_TEST_EXPECT_ISA");
  if (!expected) GTEST_SKIP() << "MMISM_TEST_EXPECT_ISA unset";
  EXPECT_STREQ(isa_name(isa_level()), expected) << isa_summary();
}

}  // namespace
}  // namespace kern
}  // namespace mmism
