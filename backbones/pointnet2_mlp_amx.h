// An AMX path for the point MLP layers (Intel AMX-BF16, checked at run time; everything else
// uses the AVX-512 FP32 kernel of pointnet2_mlp.cpp).
//
// Precision: FP32 is emulated with three BF16 parts per value ("bf16x3"): x = h + m + l, each a
// round-to-nearest BF16 of the remainder, so h + m + l carries 24 mantissa bits. A product is
// taken as hh + hm + mh + mm + hl + lh (the dropped terms are below 2^-24 relative) with FP32
// accumulation in the tile unit: the error stays at FP32 rounding level (ARCHITECTURE.md §10's
// 1e-4 bound has ~100x headroom), at ~2x the FP32 FMA throughput of the AVX-512 kernel.
#pragma once
#include <cstdint>
#include <vector>

namespace mmism {

// True when the CPU has AMX-TILE + AMX-BF16 + AVX512-BF16, the OS grants the tile state, and
// MMISM_NO_AMX is not set. Decided once per process.
bool amx_available();

// Three BF16 planes of a rows x K matrix (element (r, k) at plane[r * ld + k]).
struct BF16Split {
  uint16_t *h = nullptr, *m = nullptr, *l = nullptr;
  int64_t ld = 0;
};

// Splits rows x K floats (stride ldx) into `out`, columns K..Kp zeroed (Kp % 32 == 0).
void split_bf16(const float* x, int64_t ldx, int rows, int K, int Kp, BF16Split out);

// Output of one AMX layer.
struct AmxOut {
  enum Kind { F32, Split, Pool } kind = F32;
  float* y = nullptr;  // F32: rows x out_pad, stride ldy
  int64_t ldy = 0;
  BF16Split ys;        // Split: the next layer's input planes (ld >= out_pad)
  const int32_t* owner = nullptr;  // Pool: pooled row of each 8-row group
  float* pooled = nullptr;         // Pool: max(pooled, act(y)) per owner row (ReLU layers)
  int64_t ldp = 0;
};

// The weights of one layer packed for TDPBF16PS: three parts, 16-column blocks, 32-deep K
// chunks in the VNNI pair layout.
class AmxLinear {
 public:
  AmxLinear() = default;
  // weight: out x in row-major (BN folded); bias: out_pad values.
  AmxLinear(int in, int out, int out_pad, const std::vector<float>& weight, const float* bias, bool relu);
  bool empty() const { return packed_.empty(); }
  int k_padded() const { return kp_; }
  // X: rows x kp planes; rows % 32 == 0.
  void run(const BF16Split& X, int rows, const AmxOut& out) const;

 private:
  int in_ = 0, out_ = 0, out_pad_ = 0, kp_ = 0;
  bool relu_ = false;
  std::vector<uint16_t> packed_;  // [part][out_pad/16][kp/32][16][16][2] (tile loads need no alignment)
  std::vector<float> bias_;
};

}  // namespace mmism
