// Top-k against a stable descending sort (ties: lower index first), crafted with many ties.
#include <gtest/gtest.h>

#include "src/kernels/topk.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using namespace kernel_test;

TEST(KernelsTopk, StableTieBreak) {
  for (const char* name : {"ties", "all", "one", "flat"}) {
    SCOPED_TRACE(name);
    const std::vector<float> v = golden_vec(std::string("topk_") + name + "_in");
    const std::vector<int64_t> ref_idx = read_npy(golden_path(std::string("topk_") + name + "_idx")).to_int();
    const std::vector<float> ref_val = golden_vec(std::string("topk_") + name + "_val");
    const int n = int(v.size()), k = int(ref_idx.size());
    std::vector<int> idx(k, -1), scratch(n);
    std::vector<float> vals(k, -1.f);
    topk(v.data(), n, k, idx.data(), vals.data(), scratch.data());
    for (int i = 0; i < k; ++i) {
      EXPECT_EQ(idx[i], ref_idx[i]) << "rank " << i;
      EXPECT_EQ(vals[i], ref_val[i]) << "rank " << i;
    }
  }
}

TEST(KernelsTopk, RejectsBadK) {
  std::vector<float> v(5, 1.f);
  std::vector<int> idx(6), scratch(5);
  std::vector<float> vals(6);
  EXPECT_THROW(topk(v.data(), 5, 6, idx.data(), vals.data(), scratch.data()), std::invalid_argument);
}

}  // namespace
}  // namespace mmism
