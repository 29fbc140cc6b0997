// Greedy per-class NMS of det3d.py nms_same_class (docs/model.md §8.9): candidates ordered
// by objectness descending (ties -> lower index); a kept box suppresses later boxes of the same
// class whose IoU of the axis-aligned bounds of the 8 oriented corners exceeds the threshold;
// IoU = inter / ((volA + volB) - inter), inter = (ix*iy)*iz, float64.
#pragma once
#include <vector>

#include "heads/proposal_decode.h"

namespace mmism {

double aabb_iou(const double lo_a[3], const double hi_a[3], const double lo_b[3], const double hi_b[3]);

// candidates: proposal indices; keep: kept indices, highest objectness first. scratch buffers
// are reused across calls (cleared here).
void nms_same_class(const DecodedProposal* props, const std::vector<int>& candidates,
                    double iou_threshold, std::vector<int>& keep, std::vector<int>& order,
                    std::vector<char>& suppressed, std::vector<double>& bounds);

}  // namespace mmism
