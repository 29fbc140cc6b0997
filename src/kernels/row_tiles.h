// Internal (kernel .cpp files only): the walk of a row-blocked conv across one output row.
#pragma once
#include <cstddef>
#include <cstring>
#include <type_traits>

namespace mmism {
namespace kern {

// Covers R output rows of width ow with tiles of V packets of P columns: whole tiles, then the
// last 1..V packets with the final one ending at ow (it overlaps the tile before and writes the
// same values again); a row narrower than one packet goes through a stack buffer (the caller's
// input rows must have a packet of slack to read). tile(std::integral_constant<int, n>, xs, d)
// computes n packets starting at columns xs[0..n-1] of the rows d[0..R-1].
template <int R, int V, int P, class Tile>
inline void for_each_row_tile(int ow, float* const* dst, Tile&& tile) {
  static_assert(V >= 1 && V <= 4, "tiles of 1 to 4 packets");
  using One = std::integral_constant<int, 1>;
  int xs[4];
  if (ow < P) {
    alignas(64) float tmp[R][P];
    float* t[R];
    for (int r = 0; r < R; ++r) t[r] = tmp[r];
    xs[0] = 0;
    tile(One{}, xs, t);
    for (int r = 0; r < R; ++r) std::memcpy(dst[r], tmp[r], sizeof(float) * size_t(ow));
    return;
  }
  int x = 0;
  for (; ow - x > V * P; x += V * P) {
    for (int v = 0; v < V; ++v) xs[v] = x + v * P;
    tile(std::integral_constant<int, V>{}, xs, dst);
  }
  const int n = (ow - x + P - 1) / P;  // 1 .. V
  for (int v = 0; v < n - 1; ++v) xs[v] = x + v * P;
  xs[n - 1] = ow - P;
  if (n == 1) {
    tile(One{}, xs, dst);
  } else if constexpr (V >= 2) {
    if (n == 2) {
      tile(std::integral_constant<int, 2>{}, xs, dst);
    } else if constexpr (V >= 3) {
      if (n == 3)
        tile(std::integral_constant<int, 3>{}, xs, dst);
      else
        tile(std::integral_constant<int, V>{}, xs, dst);
    }
  }
}

}  // namespace kern
}  // namespace mmism
