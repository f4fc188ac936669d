#include "sprayplan/spatial_hash.h"

#include <algorithm>
#include <bit>
#include <numeric>

namespace sprayplan {

void SpatialHash::build(const Points& points) {
  const Index n = static_cast<Index>(points.rows());
  std::vector<std::uint64_t> keys(static_cast<size_t>(n));
  for (Index i = 0; i < n; ++i) keys[i] = key(coord(points(i, 0)), coord(points(i, 1)), coord(points(i, 2)));
  order_.resize(static_cast<size_t>(n));
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(), [&](Index a, Index b) { return keys[a] < keys[b]; });
  xyz_.resize(3 * static_cast<size_t>(n));
  std::uint64_t cells = 0;
  for (Index k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) xyz_[3 * static_cast<size_t>(k) + c] = points(order_[k], c);
    if (k == 0 || keys[order_[k]] != keys[order_[k - 1]]) ++cells;
  }
  const std::uint64_t capacity = std::bit_ceil(std::max<std::uint64_t>(16, 2 * cells));
  mask_ = capacity - 1;
  slots_.assign(capacity, Slot{kEmpty, 0, 0});
  for (std::uint32_t k = 0; k < static_cast<std::uint32_t>(n);) {
    std::uint32_t e = k;
    while (e < static_cast<std::uint32_t>(n) && keys[order_[e]] == keys[order_[k]]) ++e;
    const std::uint64_t kk = keys[order_[k]];
    std::uint64_t h = mix(kk) & mask_;
    while (slots_[h].key != kEmpty) h = (h + 1) & mask_;
    slots_[h] = Slot{kk, k, e};
    k = e;
  }
}

}  // namespace sprayplan
