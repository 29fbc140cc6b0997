// Decoding of the proposal channels (docs/model.md §8.9, det3d.py decode_proposals), in
// float64 from the float32 scores. Layout (VoteNet decode_scores): [0:2] objectness logits,
// [2:5] centre offset, NH heading scores, NH normalised heading residuals, NS size scores,
// 3*NS normalised size residuals (cluster-major), NC class scores.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "src/geometry/oriented_box.h"

namespace mmism {

struct DecodedProposal {
  OrientedBox box;
  int label = 0;
  double objectness = 0;
};

int proposal_channels(int num_heading_bin, int num_size_cluster, int num_class);

// scores: P rows of stride ld; agg_xyz: P x 3; mean_sizes: NS (dx, dy, dz).
void decode_proposals(const float* scores, int64_t ld, const float* agg_xyz, int P,
                      int num_heading_bin, const std::vector<std::array<float, 3>>& mean_sizes,
                      int num_class, DecodedProposal* out);

}  // namespace mmism
