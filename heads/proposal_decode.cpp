#include "heads/proposal_decode.h"

#include <algorithm>
#include <cmath>

namespace mmism {
namespace {

// First maximum of n values.
int argmax(const float* v, int n) {
  int b = 0;
  for (int i = 1; i < n; ++i)
    if (v[i] > v[b]) b = i;
  return b;
}

}  // namespace

int proposal_channels(int nh, int ns, int nc) { return 5 + 2 * nh + 4 * ns + nc; }

void decode_proposals(const float* scores, int64_t ld, const float* agg_xyz, int P, int nh,
                      const std::vector<std::array<float, 3>>& mean_sizes, int nc,
                      DecodedProposal* out) {
  const int ns = int(mean_sizes.size());
  const int o = 5 + 2 * nh;
  for (int i = 0; i < P; ++i) {
    const float* s = scores + i * ld;
    DecodedProposal& d = out[i];
    const double s0 = s[0], s1 = s[1], mx = std::max(s0, s1);
    const double e0 = std::exp(s0 - mx), e1 = std::exp(s1 - mx);
    d.objectness = e1 / (e0 + e1);
    for (int k = 0; k < 3; ++k) d.box.center[k] = double(agg_xyz[i * 3 + k]) + double(s[2 + k]);
    const int hb = argmax(s + 5, nh);
    double h = hb * (2.0 * M_PI / nh) + double(s[5 + nh + hb]) * (M_PI / nh);
    // (-pi, pi] as det3d.py: fmod(h + pi, 2pi), <= 0 -> + 2pi, then - pi.
    h = std::fmod(h + M_PI, 2.0 * M_PI);
    if (h <= 0.0) h += 2.0 * M_PI;
    d.box.heading = h - M_PI;
    const int sc = argmax(s + o, ns);
    for (int k = 0; k < 3; ++k)
      d.box.size[k] = double(mean_sizes[sc][k]) * (1.0 + double(s[o + ns + 3 * sc + k]));
    d.label = argmax(s + o + 4 * ns, nc);
  }
}

}  // namespace mmism
