#pragma once
// Uniform spatial hashing (paper §4.1): points are bucketed by the grid cell they lie in, so the
// neighbours within one cell size of a point are found by looking at 27 cells instead of all
// points. Build is O(n log n); a query is O(points in the 27 cells). Cells live in an
// open-addressing table and the points in cell order, so a query touches contiguous memory.

#include <cmath>
#include <cstdint>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

class SpatialHash {
 public:
  /// cell_mm: the cell edge; queries must use a radius no larger than it.
  explicit SpatialHash(double cell_mm) : cell_(cell_mm) {}

  void build(const Points& points);

  /// Calls fn(j, distance²) for every point j with |p_j − p| < radius (radius ≤ cell size).
  /// Adds the number of distance tests made to *tests (a per-thread counter, so queries may run
  /// in parallel).
  template <class Fn>
  void for_each_within(const Eigen::Vector3d& p, double radius, Fn&& fn, std::uint64_t* tests) const {
    if (slots_.empty()) return;
    const double r2 = radius * radius;
    const std::int64_t cx = coord(p.x()), cy = coord(p.y()), cz = coord(p.z());
    std::uint64_t count = 0;
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const Slot* s = find(key(cx + dx, cy + dy, cz + dz));
          if (!s) continue;
          for (std::uint32_t k = s->begin; k < s->end; ++k) {
            const double ex = xyz_[3 * k] - p.x(), ey = xyz_[3 * k + 1] - p.y(), ez = xyz_[3 * k + 2] - p.z();
            const double d2 = ex * ex + ey * ey + ez * ez;
            ++count;
            if (d2 < r2) fn(order_[k], d2);
          }
        }
    if (tests) *tests += count;
  }

  double cell_size() const { return cell_; }

 private:
  struct Slot {
    std::uint64_t key;
    std::uint32_t begin, end;
  };
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  std::int64_t coord(double x) const { return static_cast<std::int64_t>(std::floor(x / cell_)); }
  static std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z) {
    // 21 bits a coordinate: ±10^6 cells, far beyond any workpiece at millimetre cells.
    constexpr std::int64_t kOffset = 1 << 20;
    return (static_cast<std::uint64_t>(x + kOffset) & 0x1FFFFF) |
           ((static_cast<std::uint64_t>(y + kOffset) & 0x1FFFFF) << 21) |
           ((static_cast<std::uint64_t>(z + kOffset) & 0x1FFFFF) << 42);
  }
  static std::uint64_t mix(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    return k ^ (k >> 33);
  }
  const Slot* find(std::uint64_t k) const {
    for (std::uint64_t h = mix(k) & mask_;; h = (h + 1) & mask_) {
      const Slot& s = slots_[h];
      if (s.key == k) return &s;
      if (s.key == kEmpty) return nullptr;
    }
  }

  double cell_;
  std::vector<Index> order_;  // point indices in cell order
  std::vector<double> xyz_;   // positions in cell order
  std::vector<Slot> slots_;
  std::uint64_t mask_ = 0;
};

}  // namespace sprayplan
