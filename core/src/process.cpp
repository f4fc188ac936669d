#include "sprayplan/process.h"

#include <cmath>
#include <sstream>

namespace sprayplan {

bool ProcessSettings::validate(std::string* error) const {
  std::ostringstream why;
  auto fraction = [](double v) { return v > 0 && v <= 1; };
  if (!given()) {
    if (solids_volume_fraction != 0 || transfer_efficiency != 1)
      why << "solids_volume_fraction and transfer_efficiency need feed_rate_ml_per_min (they scale the feed into Q)";
  } else if (!(feed_rate_ml_per_min > 0) || !std::isfinite(feed_rate_ml_per_min) || feed_rate_ml_per_min > 1e5) {
    why << "feed_rate_ml_per_min must be a positive number of ml/min up to 1e5, got " << feed_rate_ml_per_min;
  } else if (!fraction(solids_volume_fraction)) {
    why << "solids_volume_fraction must lie in (0, 1] (volume solids as a fraction, 0.45 for 45 %), got "
        << solids_volume_fraction;
  } else if (!fraction(transfer_efficiency)) {
    why << "transfer_efficiency must lie in (0, 1] (a fraction, 0.7 for 70 %), got " << transfer_efficiency;
  }
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

}  // namespace sprayplan
