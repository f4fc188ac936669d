#pragma once
// Process settings to the flow rate Q of SPEC §2, for a user without a calibration
// (docs/calibration.md):
//   Q [mm³/s] = feed [ml/min] · 1000/60 · solids [volume fraction] · transfer efficiency.
// Q is the rate of dried film volume that reaches a flat panel square to the gun: the feed is
// the wet paint the gun pumps, the volume solids the share of it left after drying, and the
// transfer efficiency here the share of the solids that stays on such a panel (bounce, dry
// spray lost to the booth). Overspray past a part's edges and the impact angle are not part of
// it: the model computes those itself (report.json totals, ζ).

#include <string>

namespace sprayplan {

struct ProcessSettings {
  double feed_rate_ml_per_min = 0;    // wet paint through the gun; 0: Q is given directly
  double solids_volume_fraction = 0;  // volume solids in (0, 1], from the paint's data sheet
  double transfer_efficiency = 1;     // in (0, 1], at normal impact on a panel

  bool given() const { return feed_rate_ml_per_min != 0; }
  /// With given(): every field in range; without: the others at their defaults.
  bool validate(std::string* error) const;
  double flow_rate_mm3_per_s() const {
    return feed_rate_ml_per_min * (1000.0 / 60.0) * solids_volume_fraction * transfer_efficiency;
  }
};

}  // namespace sprayplan
