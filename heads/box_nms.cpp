#include "heads/box_nms.h"

#include <algorithm>

namespace mmism {

double aabb_iou(const double lo_a[3], const double hi_a[3], const double lo_b[3], const double hi_b[3]) {
  double i[3];
  for (int k = 0; k < 3; ++k) i[k] = std::max(0.0, std::min(hi_a[k], hi_b[k]) - std::max(lo_a[k], lo_b[k]));
  const double inter = (i[0] * i[1]) * i[2];
  const double va = ((hi_a[0] - lo_a[0]) * (hi_a[1] - lo_a[1])) * (hi_a[2] - lo_a[2]);
  const double vb = ((hi_b[0] - lo_b[0]) * (hi_b[1] - lo_b[1])) * (hi_b[2] - lo_b[2]);
  return inter / ((va + vb) - inter);
}

void nms_same_class(const DecodedProposal* props, const std::vector<int>& candidates,
                    double iou_threshold, std::vector<int>& keep, std::vector<int>& order,
                    std::vector<char>& suppressed, std::vector<double>& bounds) {
  keep.clear();
  order.assign(candidates.begin(), candidates.end());
  // A total order (index breaks ties), so std::sort is deterministic and allocates nothing.
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (props[a].objectness != props[b].objectness) return props[a].objectness > props[b].objectness;
    return a < b;
  });
  const int n = int(order.size());
  suppressed.assign(n, 0);
  bounds.resize(size_t(n) * 6);
  for (int a = 0; a < n; ++a) box_corner_bounds(props[order[a]].box, &bounds[a * 6], &bounds[a * 6 + 3]);
  for (int a = 0; a < n; ++a) {
    if (suppressed[a]) continue;
    const int i = order[a];
    keep.push_back(i);
    for (int b = a + 1; b < n; ++b) {
      const int j = order[b];
      if (!suppressed[b] && props[j].label == props[i].label &&
          aabb_iou(&bounds[a * 6], &bounds[a * 6 + 3], &bounds[b * 6], &bounds[b * 6 + 3]) > iou_threshold)
        suppressed[b] = 1;
    }
  }
}

}  // namespace mmism
