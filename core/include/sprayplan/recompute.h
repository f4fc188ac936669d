#pragma once
// The run checks its own thickness the way anyone holding the mesh, guns.csv and report.json
// would (SPEC §6): at a deterministic subset of the points, every gun is tried (no cone query,
// no pair set), θ by std::acos, the tables by their own linear interpolation, occlusion by a
// separate robust ray cast from the gun to the point. A disagreement beyond the tolerance is
// a warning in report.json: it means the fast path and the model as written part ways.

#include <cstdint>
#include <vector>

#include "sprayplan/coating.h"
#include "sprayplan/deposition.h"
#include "sprayplan/mesh.h"

namespace sprayplan {

class SurfaceQuery;

struct RecomputeOptions {
  Index points = 200;  // how many points are recomputed (spread evenly over the ids)
  double hit_tolerance_mm = 1e-3;
};

struct RecomputeSummary {
  Index points = 0;
  double max_abs_diff_over_target = 0;  // max |program − recomputed| / target
  Index worst_point = -1;
  double seconds = 0;
};

RecomputeSummary recompute_check(const SurfaceQuery& workpiece, const DepositionModel& model, const GunState& guns,
                                 const Points& positions, const Points& normals, const Eigen::VectorXd& target_mm,
                                 const Eigen::VectorXd& thickness_mm, const RecomputeOptions& options = {});

}  // namespace sprayplan
