#include "sprayplan/visibility.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <numeric>
#include <sstream>

#include "sprayplan/segment_triangle.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan {

namespace {

/// Inside the infinite cone (apex, unit axis a, cos γ), in double precision.
bool in_cone(const Eigen::Vector3d& v, const Eigen::Vector3d& a, double cos_gamma) {
  const double e = v.dot(a);
  return e > 0 && e * e >= v.squaredNorm() * cos_gamma * cos_gamma;
}

bool faces_gun(const Eigen::Vector3d& s, const Eigen::Vector3d& m, const Eigen::Vector3d& b, const Eigen::Vector3d& n,
               double d_min, double d_max) {
  const double base = (b - s).dot(m), slope = n.dot(m);
  return base + d_min * slope > 0 || base + d_max * slope > 0;
}

}  // namespace

bool VisibilityOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(distance_min_mm > 0) || !std::isfinite(distance_min_mm))
    why << "distance_min_mm must be a positive number of mm, got " << distance_min_mm;
  else if (!(distance_max_mm >= distance_min_mm) || !std::isfinite(distance_max_mm))
    why << "distance_max_mm must be >= distance_min_mm (" << distance_min_mm << "), got " << distance_max_mm;
  else if (!(opening_angle_deg > 0 && opening_angle_deg < 89))
    why << "opening_angle_deg must lie in (0, 89), got " << opening_angle_deg;
  else if (!(hit_tolerance_mm >= 0 && hit_tolerance_mm < 1))
    why << "hit_tolerance_mm must lie in [0, 1), got " << hit_tolerance_mm;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

PairsBySample transpose(const PairSet& pairs, Index num_samples, bool with_positions) {
  PairsBySample t;
  t.offsets.assign(static_cast<size_t>(num_samples) + 1, 0);
  for (Index s : pairs.samples) ++t.offsets[static_cast<size_t>(s) + 1];
  std::partial_sum(t.offsets.begin(), t.offsets.end(), t.offsets.begin());
  if (with_positions) t.pair.resize(pairs.samples.size());
  t.gun.resize(pairs.samples.size());
  std::vector<std::int64_t> fill(t.offsets.begin(), t.offsets.end() - 1);
  // Guns in ascending order, so each sample's list comes out sorted by gun.
  for (Index j = 0; j < pairs.num_guns(); ++j)
    for (std::int64_t p = pairs.offsets[j]; p < pairs.offsets[j + 1]; ++p) {
      const std::int64_t k = fill[pairs.samples[p]]++;
      if (with_positions) t.pair[k] = p;
      t.gun[k] = j;
    }
  return t;
}

Points gun_positions(const Points& base, const Points& direction, const Eigen::VectorXd& distance) {
  Points g(base.rows(), 3);
  for (Index j = 0; j < base.rows(); ++j) g.row(j) = base.row(j) + distance[j] * direction.row(j);
  return g;
}

SampleIndex::SampleIndex(const Points& positions, const Points& normals) : positions_(positions), normals_(normals) {
  order_.resize(static_cast<size_t>(positions.rows()));
  std::iota(order_.begin(), order_.end(), 0);
  nodes_.reserve(2 * order_.size() / 4 + 2);
  if (!order_.empty()) build(0, static_cast<Index>(order_.size()));
  leaf_points_.resize(6 * order_.size());
  for (size_t k = 0; k < order_.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      leaf_points_[6 * k + c] = positions_(order_[k], c);
      leaf_points_[6 * k + 3 + c] = normals_(order_[k], c);
    }
}

Index SampleIndex::build(Index begin, Index end) {
  Eigen::AlignedBox3d box;
  for (Index k = begin; k < end; ++k) box.extend(positions_.row(order_[k]).transpose());
  const Index id = static_cast<Index>(nodes_.size());
  nodes_.push_back({box.center(), 0.5 * box.diagonal().norm(), begin, end, -1});
  constexpr Index kLeaf = 8;
  if (end - begin <= kLeaf) {
    // Ascending within the leaf: over points numbered in leaf order, a query's output is then
    // ascending as it is found.
    std::sort(order_.begin() + begin, order_.begin() + end);
    return id;
  }
  int axis;
  box.diagonal().maxCoeff(&axis);
  const Index mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](Index a, Index b) {
    const double pa = positions_(a, axis), pb = positions_(b, axis);
    return pa != pb ? pa < pb : a < b;
  });
  build(begin, mid);
  const Index right = build(mid, end);
  nodes_[id].right = right;
  return id;
}

void SampleIndex::cone_candidates(const Eigen::Vector3d& b, const Eigen::Vector3d& n, double d_min, double d_max,
                                  double cos_gamma, std::vector<Index>& out) const {
  if (nodes_.empty()) return;
  const Eigen::Vector3d apex = b + d_max * n, a = -n;
  const double sin_gamma = std::sqrt(1 - cos_gamma * cos_gamma);
  const size_t first = out.size();
  Index stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    // Distance from the sphere's centre to the cone, in the plane of the axis and the centre:
    // e along the axis, q across it.
    const Eigen::Vector3d v = node.centre - apex;
    const double e = v.dot(a);
    const double q = std::sqrt(std::max(0.0, v.squaredNorm() - e * e));
    double dist;
    if (q * cos_gamma - e * sin_gamma <= 0) {
      dist = 0;  // centre inside the cone
    } else if (e * cos_gamma + q * sin_gamma >= 0) {
      dist = q * cos_gamma - e * sin_gamma;  // nearest point on the cone's side
    } else {
      dist = v.norm();  // nearest point is the apex
    }
    if (dist > node.radius) continue;
    if (node.right < 0) {
      for (Index k = node.begin; k < node.end; ++k) {
        const Eigen::Map<const Eigen::Vector3d> s(&leaf_points_[6 * static_cast<size_t>(k)]),
            m(&leaf_points_[6 * static_cast<size_t>(k) + 3]);
        if (in_cone(s - apex, a, cos_gamma) && faces_gun(s, m, b, n, d_min, d_max)) out.push_back(order_[k]);
      }
    } else {
      stack[top++] = node.right;
      stack[top++] = static_cast<Index>(&node - nodes_.data()) + 1;
    }
  }
  if (!std::is_sorted(out.begin() + static_cast<std::ptrdiff_t>(first), out.end()))
    std::sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end());
}

PairSet compute_visibility(const SampleIndex& samples, const Points& base, const Points& dir,
                           const Eigen::VectorXd& distance, const VisibilityOptions& opt, OcclusionBackend& backend,
                           VisibilitySummary* summary, const DistanceIntervals& intervals) {
  const Index n = static_cast<Index>(base.rows());
  const double cos_gamma = std::cos(opt.opening_angle_deg * std::numbers::pi / 180);
  const bool own = intervals.size() == n && n > 0;
  // Guns go in chunks, each searched, then tested, then appended to the result: only a chunk's
  // candidates are held at once. The cone has no length limit, so on a large part with walls a
  // gun's candidates, mostly hidden far behind the near surface, outnumber its visible pairs
  // several times (the B-pillar at 5× its area: 25.0 M candidates for 6.2 M pairs). A chunk
  // aims at kChunkCandidates, sized from the candidates per gun of the chunk before it, and
  // grows at most eightfold a chunk: guns that saw nothing do not size the next chunk alone.
  constexpr std::int64_t kChunkCandidates = std::int64_t{1} << 23;
  constexpr Index kFirstChunk = 2048;
  PairSet out;
  out.offsets.assign(static_cast<size_t>(n) + 1, 0);
  std::vector<std::vector<Index>> lists;
  PairSet cand;
  std::vector<std::uint8_t> visible;
  double t_cand = 0, t_occ = 0;
  std::int64_t candidates = 0;
  Index chunk = std::min(n, kFirstChunk);
  for (Index c0 = 0; c0 < n;) {
    const Index c1 = std::min(n, c0 + chunk), len = c1 - c0;
    const auto t0 = Clock::now();
    lists.resize(static_cast<size_t>(len));
#pragma omp parallel for schedule(dynamic, 64)
    for (Index j = c0; j < c1; ++j) {
      double lo = own ? intervals.lo_mm[j] : opt.distance_min_mm, hi = own ? intervals.hi_mm[j] : opt.distance_max_mm;
      if (opt.at_current_distance) lo = hi = distance[j];
      std::vector<Index>& list = lists[static_cast<size_t>(j - c0)];
      list.clear();
      samples.cone_candidates(base.row(j).transpose(), dir.row(j).transpose(), lo, hi, cos_gamma, list);
    }
    cand.offsets.assign(static_cast<size_t>(len) + 1, 0);
    for (Index j = 0; j < len; ++j) cand.offsets[j + 1] = cand.offsets[j] + static_cast<std::int64_t>(lists[j].size());
    cand.samples.resize(static_cast<size_t>(cand.offsets.back()));
#pragma omp parallel for schedule(static)
    for (Index j = 0; j < len; ++j) std::copy(lists[j].begin(), lists[j].end(), cand.samples.begin() + cand.offsets[j]);
    t_cand += seconds_since(t0);

    const auto t1 = Clock::now();
    const Points g = gun_positions(base.middleRows(c0, len), dir.middleRows(c0, len), distance.segment(c0, len));
    const Points axes = -dir.middleRows(c0, len);
    backend.test(g, axes, samples.positions(), cand, opt.hit_tolerance_mm, visible);
    for (Index j = 0; j < len; ++j) {
      for (std::int64_t p = cand.offsets[j]; p < cand.offsets[j + 1]; ++p)
        if (visible[p]) out.samples.push_back(cand.samples[p]);
      out.offsets[c0 + j + 1] = static_cast<std::int64_t>(out.samples.size());
    }
    t_occ += seconds_since(t1);
    candidates += cand.size();
    const double per_gun = static_cast<double>(std::max<std::int64_t>(1, cand.size())) / static_cast<double>(len);
    chunk = static_cast<Index>(
        std::clamp(static_cast<double>(kChunkCandidates) / per_gun, 256.0, 8.0 * static_cast<double>(len)));
    c0 = c1;
  }
  out.samples.shrink_to_fit();  // the growth's slack would stay with the pairs for a whole level
  if (summary) {
    summary->backend = backend.name();
    summary->candidates = candidates;
    summary->visible = out.size();
    summary->candidate_seconds = t_cand;
    summary->occlusion_seconds = t_occ;
  }
  return out;
}

PairSet brute_force_candidates(const Points& sp, const Points& sn, const Points& base, const Points& dir,
                               const VisibilityOptions& opt) {
  const double cos_gamma = std::cos(opt.opening_angle_deg * std::numbers::pi / 180);
  PairSet out;
  out.offsets.assign(static_cast<size_t>(base.rows()) + 1, 0);
  for (Index j = 0; j < base.rows(); ++j) {
    const Eigen::Vector3d b = base.row(j), n = dir.row(j);
    const Eigen::Vector3d apex = b + opt.distance_max_mm * n;
    for (Index i = 0; i < sp.rows(); ++i) {
      const Eigen::Vector3d s = sp.row(i);
      if (in_cone(s - apex, -n, cos_gamma) && faces_gun(s, sn.row(i), b, n, opt.distance_min_mm, opt.distance_max_mm))
        out.samples.push_back(i);
    }
    out.offsets[j + 1] = static_cast<std::int64_t>(out.samples.size());
  }
  return out;
}

namespace {

class BruteForceBackend final : public OcclusionBackend {
 public:
  explicit BruteForceBackend(const Mesh& mesh) : mesh_(mesh) {}
  std::string name() const override { return "brute-force"; }
  std::string description() const override { return "every segment against every triangle, double precision"; }
  void test(const Points& g, const Points&, const Points& sp, const PairSet& cand, double tol,
            std::vector<std::uint8_t>& visible) override {
    visible.assign(cand.samples.size(), 1);
#pragma omp parallel for schedule(dynamic, 8)
    for (Index j = 0; j < cand.num_guns(); ++j) {
      const Eigen::Vector3d o = g.row(j);
      for (std::int64_t p = cand.offsets[j]; p < cand.offsets[j + 1]; ++p) {
        const Eigen::Vector3d s = sp.row(cand.samples[p]);
        const double len = (s - o).norm();
        const Eigen::Vector3d d = (s - o) / len;
        for (Index f = 0; f < mesh_.num_faces(); ++f) {
          if (ray_triangle_distance(o, d, mesh_.corner(f, 0), mesh_.corner(f, 1), mesh_.corner(f, 2)) < len - tol) {
            visible[p] = 0;
            break;
          }
        }
      }
    }
  }

 private:
  Mesh mesh_;
};

}  // namespace

std::unique_ptr<OcclusionBackend> make_brute_force_backend(const Mesh& occluders) {
  return std::make_unique<BruteForceBackend>(occluders);
}

}  // namespace sprayplan
