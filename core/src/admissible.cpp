#include "sprayplan/admissible.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

#include "sprayplan/keep_out.h"
#include "sprayplan/stopwatch.h"
#include "sprayplan/surface_query.h"

namespace sprayplan {

DistanceIntervals DistanceIntervals::select(const std::vector<Index>& keep) const {
  DistanceIntervals out;
  if (empty()) return out;
  out.lo_mm.resize(static_cast<Index>(keep.size()));
  out.hi_mm.resize(static_cast<Index>(keep.size()));
  for (size_t k = 0; k < keep.size(); ++k) {
    out.lo_mm[static_cast<Index>(k)] = lo_mm[keep[k]];
    out.hi_mm[static_cast<Index>(k)] = hi_mm[keep[k]];
  }
  return out;
}

bool AdmissibilityOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(distance_min_mm > 0) || !std::isfinite(distance_min_mm))
    why << "distance_min_mm must be a positive number of mm, got " << distance_min_mm;
  else if (!(distance_max_mm >= distance_min_mm) || !std::isfinite(distance_max_mm))
    why << "distance_max_mm must be >= distance_min_mm (" << distance_min_mm << "), got " << distance_max_mm;
  else if (!(clearance_mm >= 0) || !std::isfinite(clearance_mm) || clearance_mm >= distance_min_mm)
    why << "clearance_mm must lie in [0, distance_min_mm = " << distance_min_mm
        << ") (a gun at d_min must be able to clear its own base), got " << clearance_mm;
  else if (!(start_offset_mm > 0 && start_offset_mm < distance_min_mm))
    why << "start_offset_mm must lie in (0, distance_min_mm), got " << start_offset_mm;
  else if (!(step_min_mm > 0 && step_min_mm < distance_min_mm))
    why << "step_min_mm must lie in (0, distance_min_mm), got " << step_min_mm;
  else if (!(max_tilt_deg >= 0 && max_tilt_deg <= 80))
    why << "max_tilt_deg must lie in [0, 80] degrees, got " << max_tilt_deg;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

namespace {

/// The longest admissible run along one direction: [lo, hi], lo > hi when there is none.
std::pair<double, double> interval_along(const SurfaceQuery& query, const Eigen::Vector3d& b, const Eigen::Vector3d& nj,
                                         const AdmissibilityOptions& o, bool off_surface) {
  const double c = o.clearance_mm;
  // Float coordinates are exact to about 6e-8 of their magnitude: a self-hit lies nearer.
  const double t_near = off_surface ? 0.0 : std::max(o.start_offset_mm, 4e-7 * b.cwiseAbs().maxCoeff());
  double free = query.first_hit(b, nj, t_near, o.distance_max_mm + c + 1);
  if (o.keep_out) free = std::min(free, o.keep_out->entry(b, nj, o.distance_max_mm + c + 1));
  const double top = std::min(o.distance_max_mm, free - c);
  double best_lo = o.distance_min_mm, best_hi = o.distance_min_mm - 1;  // empty
  if (top >= o.distance_min_mm) {
    if (c <= 0) {
      best_lo = o.distance_min_mm, best_hi = top;
    } else {
      double d = o.distance_min_mm, run_lo = 0, run_hi = 0;
      bool in_run = false;
      auto close_run = [&] {
        if (in_run && run_hi - run_lo > best_hi - best_lo) best_lo = run_lo, best_hi = run_hi;
        in_run = false;
      };
      for (;;) {
        const double reach = c + (top - d) + 1;  // farther than that changes nothing below
        const double dist = query.distance(b + d * nj, reach);
        double step;
        if (dist >= c) {
          if (!in_run) in_run = true, run_lo = d;
          // Every d' with |d' − d| ≤ D − c keeps the clearance (D is 1-Lipschitz in d).
          run_hi = std::min(top, d + (dist - c));
          step = std::max(dist - c, o.step_min_mm);
        } else {
          close_run();
          step = std::max(c - dist, o.step_min_mm);
        }
        if (d >= top) break;
        d = std::min(top, d + step);
      }
      close_run();
    }
  }
  return {best_lo, best_hi};
}

}  // namespace

DistanceIntervals admissible_intervals(const SurfaceQuery& query, const Points& base, const Points& dir,
                                       const AdmissibilityOptions& o, AdmissibilitySummary* summary,
                                       const std::vector<std::uint8_t>* off_surface) {
  const auto t0 = Clock::now();
  const Index n = static_cast<Index>(base.rows());
  DistanceIntervals out;
  out.lo_mm.resize(n);
  out.hi_mm.resize(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (Index j = 0; j < n; ++j) {
    const bool off = off_surface && static_cast<size_t>(j) < off_surface->size() && (*off_surface)[j];
    const auto [lo, hi] = interval_along(query, base.row(j).transpose(), dir.row(j).transpose(), o, off);
    out.lo_mm[j] = lo;
    out.hi_mm[j] = hi;
  }
  if (summary) {
    summary->guns = n;
    summary->dropped = summary->shortened = 0;
    const double full = o.distance_max_mm - o.distance_min_mm;
    for (Index j = 0; j < n; ++j) {
      if (out.lo_mm[j] > out.hi_mm[j])
        ++summary->dropped;
      else if (out.hi_mm[j] - out.lo_mm[j] < full - 1e-9)
        ++summary->shortened;
    }
    summary->seconds = seconds_since(t0);
  }
  return out;
}

Index reaim_blocked_guns(const SurfaceQuery& query, const Points& base, Points& dir, DistanceIntervals& iv,
                         const AdmissibilityOptions& o, const std::vector<std::uint8_t>* off_surface) {
  if (!(o.max_tilt_deg > 0)) return 0;
  std::vector<Index> blocked;
  for (Index j = 0; j < iv.size(); ++j)
    if (iv.lo_mm[j] > iv.hi_mm[j]) blocked.push_back(j);
  const int rings = std::max(1, static_cast<int>(std::ceil(o.max_tilt_deg / 15 - 1e-9)));
  Index found = 0;
#pragma omp parallel for schedule(dynamic, 8) reduction(+ : found)
  for (size_t k = 0; k < blocked.size(); ++k) {
    const Index j = blocked[k];
    const Eigen::Vector3d b = base.row(j).transpose(), n = dir.row(j).transpose();
    const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
    const bool off = off_surface && static_cast<size_t>(j) < off_surface->size() && (*off_surface)[j];
    double best_len = -1, best_lo = 0, best_hi = -1;
    Eigen::Vector3d best_dir = n;
    for (int ring = 1; ring <= rings && best_len < 0; ++ring) {
      // Rings outwards: a smaller tilt with room beats a larger one with more.
      const double tilt = std::min(o.max_tilt_deg, 15.0 * ring) * std::numbers::pi / 180;
      for (int a = 0; a < 8; ++a) {
        const double phi = a * std::numbers::pi / 4;
        const Eigen::Vector3d t =
            (std::cos(tilt) * n + std::sin(tilt) * (std::cos(phi) * u + std::sin(phi) * v)).normalized();
        const auto [lo, hi] = interval_along(query, b, t, o, off);
        if (lo <= hi && hi - lo > best_len) best_len = hi - lo, best_lo = lo, best_hi = hi, best_dir = t;
      }
    }
    if (best_len >= 0) {
      dir.row(j) = best_dir.transpose();
      iv.lo_mm[j] = best_lo;
      iv.hi_mm[j] = best_hi;
      ++found;
    }
  }
  return found;
}

Eigen::VectorXd clamp_to(const DistanceIntervals& intervals, Eigen::VectorXd d) {
  if (intervals.size() != d.size()) return d;
  return d.cwiseMax(intervals.lo_mm).cwiseMin(intervals.hi_mm);
}

std::vector<Index> admissible_guns(const DistanceIntervals& intervals) {
  std::vector<Index> keep;
  for (Index j = 0; j < intervals.size(); ++j)
    if (intervals.lo_mm[j] <= intervals.hi_mm[j]) keep.push_back(j);
  return keep;
}

}  // namespace sprayplan
