#pragma once
// The figures of a plant's quality sheet, over a point set whose points stand for equal areas
// (Turk's distribution): the share of the coated area inside a ± tolerance band around the
// target, above it and below it; and, on masked surface (target 0), the deposit in µm.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct ToleranceBand {
  double tolerance_pct = 0;
  Index points = 0;  // counted: reachable and not masked
  double area_mm2 = 0;
  double inside = 0, above = 0, below = 0;  // shares of that area; they add up to 1
};

struct MaskDeposit {
  Index points = 0;
  double area_mm2 = 0;
  double tolerance_um = 0;
  double mean_um = 0, max_um = 0, p95_um = 0;
  double above_tolerance = 0;  // share of the masked area whose deposit exceeds the tolerance
  double volume_mm3 = 0;       // deposited on the masked area
};

/// Over the points with counted[i] != 0; |A − S| ≤ p·S is inside (p = tolerance_pct/100).
ToleranceBand tolerance_band(const Eigen::VectorXd& thickness_mm, const Eigen::VectorXd& target_mm,
                             const std::vector<std::uint8_t>& counted, double tolerance_pct, double area_per_point_mm2);

/// Over the points with masked[i] != 0.
MaskDeposit mask_deposit(const Eigen::VectorXd& thickness_mm, const std::vector<std::uint8_t>& masked,
                         double tolerance_um, double area_per_point_mm2);

/// mm³ of dried film to grams at a density in g/cm³.
inline double grams(double volume_mm3, double density_g_per_cm3) { return volume_mm3 * 1e-3 * density_g_per_cm3; }

}  // namespace sprayplan
