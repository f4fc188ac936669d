// recompute_check MESH OUTDIR [--points N] [--seed S] [--unit-scale F] [--json] [--dump FILE.csv]
//     [--explain X,Y,Z]
//
// An independent check of a `sprayplan plan` (or `evaluate`) run, from the three things SPEC §6
// promises are enough: the mesh, OUTDIR/guns.csv and OUTDIR/report.json. Only sprayplan's
// load_mesh is shared (with the run's unit_scale and flip); everything else is this file's own,
// naive, double-precision code: no compute_visibility, DepositionModel, simulate_thickness or
// Objective.
//
// (a) At the sample points of OUTDIR/samples.csv: the thickness recomputed (tables from
//     report.json `deposition`, linear interpolation, θ by std::acos, cone θ ≤ γ, facing
//     cos θ_imp > 0, occlusion of the segment gun → point by every triangle, hits within the
//     hit tolerance of the point ignored) against samples.csv's thickness_mm: the largest
//     |program − recomputed| / target and how many samples differ by more than 1e-6.
// (b) At N area-weighted random surface points: the relative error of the recomputed thickness
//     against the target, mean and max |e| over all points, over the reachable ones (some gun's
//     cone over the gun's distance interval holds the point, facing, and the segment from the
//     gun's actual position is free), over the interior reachable ones (farther than the footprint
//     radius from the boundary), and the unreachable share.
// (c) Guns whose segment base → gun position crosses the part (a hit farther than the hit
//     tolerance from the base), and guns closer to the mesh than parameters.clearance_mm.
// (d) Faces listed in report.json orientation.flipped_face_runs ([begin, end) runs of face
//     indices in load_mesh order) are flipped before the normals are taken.
//
// --dump writes the random points with their recomputed figures (x,y,z,nx,ny,nz,target_mm,
// thickness_mm,rel_error,reachable,interior) for analyses of where the errors sit; --explain
// prints every gun's share of the thickness at the surface point nearest X,Y,Z and stops.
//
// Occlusion and nearest-face queries go through a uniform grid of triangle lists, walked cell by
// cell along the segment (Amanatides & Woo). Columns are found by their header names.
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "sprayplan/masks.h"
#include "sprayplan/mesh_io.h"

namespace {

using Eigen::Vector3d;
using sprayplan::Index;
using sprayplan::Mesh;
using json = nlohmann::json;
constexpr double kDeg = 180 / std::numbers::pi;

// ---- input files ----

struct Csv {
  std::map<std::string, size_t> col;
  std::vector<std::vector<double>> rows;
  bool has(const std::string& name) const { return col.count(name) > 0; }
  double at(size_t row, const std::string& name) const { return rows[row][col.at(name)]; }
};

Csv read_csv(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read '" + path + "'");
  Csv csv;
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  {
    std::stringstream hs(line);
    size_t k = 0;
    for (std::string c; std::getline(hs, c, ',');) csv.col[c] = k++;
  }
  for (const std::string& r : required)
    if (!csv.has(r)) throw std::runtime_error("'" + path + "' has no column '" + r + "'");
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> row;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) row.push_back(c.empty() ? 0.0 : std::strtod(c.c_str(), nullptr));
    row.resize(csv.col.size(), 0.0);
    csv.rows.push_back(std::move(row));
  }
  return csv;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Linear interpolation in a table with ascending x, clamped at its ends.
double lookup(const std::vector<double>& x, const std::vector<double>& y, double u) {
  if (u <= x.front()) return y.front();
  if (u >= x.back()) return y.back();
  const size_t k = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), u) - x.begin()) - 1;
  return y[k] + (u - x[k]) / (x[k + 1] - x[k]) * (y[k + 1] - y[k]);
}

// ---- geometry ----

struct Triangle {
  Vector3d v0, e1, e2, normal;
  double area;
};

// Möller–Trumbore in double: the ray parameter t of the hit (in units of |d|), or -1.
double intersect(const Triangle& tri, const Vector3d& o, const Vector3d& d) {
  const Vector3d p = d.cross(tri.e2);
  const double det = tri.e1.dot(p);
  if (std::abs(det) < 1e-300) return -1;
  const Vector3d tv = o - tri.v0;
  const double u = tv.dot(p) / det;
  if (u < 0 || u > 1) return -1;
  const Vector3d q = tv.cross(tri.e1);
  const double v = d.dot(q) / det;
  if (v < 0 || u + v > 1) return -1;
  return tri.e2.dot(q) / det;
}

// The closest point of a triangle to p (Ericson, Real-Time Collision Detection, 5.1.5).
Vector3d closest_on_triangle(const Triangle& tri, const Vector3d& p) {
  Vector3d a = tri.v0, b = tri.v0 + tri.e1, c = tri.v0 + tri.e2;  // not const: returned
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// A uniform grid of triangle lists over the mesh's bounding box.
class Grid {
 public:
  explicit Grid(const std::vector<Triangle>& tris) : tris_(tris) {
    Eigen::AlignedBox3d box;
    double area = 0;
    for (const Triangle& t : tris) {
      box.extend(t.v0);
      box.extend(t.v0 + t.e1);
      box.extend(t.v0 + t.e2);
      area += t.area;
    }
    const double pad = 1e-6 * (1 + box.diagonal().norm());
    lo_ = (box.min().array() - pad).matrix();
    const Vector3d size = (box.sizes().array() + 2 * pad).matrix();
    // Cells of about two mean edge lengths, fewer where the box is large and mostly empty.
    cell_ = std::max(2 * std::sqrt(4 * area / std::sqrt(3.0) / std::max<size_t>(tris.size(), 1)), 1e-9);
    const auto count = [&](double c) {
      return (std::floor(size.x() / c) + 1) * (std::floor(size.y() / c) + 1) * (std::floor(size.z() / c) + 1);
    };
    while (count(cell_) > 4e6) cell_ *= 1.25;
    for (int k = 0; k < 3; ++k) n_[k] = static_cast<int>(std::floor(size[k] / cell_)) + 1;
    std::vector<std::vector<Index>> lists(static_cast<size_t>(n_[0]) * n_[1] * n_[2]);
    for (size_t f = 0; f < tris.size(); ++f) {
      Eigen::AlignedBox3d b;
      b.extend(tris[f].v0);
      b.extend(tris[f].v0 + tris[f].e1);
      b.extend(tris[f].v0 + tris[f].e2);
      const std::array<int, 3> c0 = cell_of(b.min()), c1 = cell_of(b.max());
      for (int x = c0[0]; x <= c1[0]; ++x)
        for (int y = c0[1]; y <= c1[1]; ++y)
          for (int z = c0[2]; z <= c1[2]; ++z) lists[index(x, y, z)].push_back(static_cast<Index>(f));
    }
    offsets_.assign(lists.size() + 1, 0);
    for (size_t c = 0; c < lists.size(); ++c) offsets_[c + 1] = offsets_[c] + lists[c].size();
    items_.reserve(offsets_.back());
    for (const auto& l : lists) items_.insert(items_.end(), l.begin(), l.end());
  }

  // Whether a triangle crosses the segment from o to s at a point farther than tol from s (and
  // beyond o). `stamp` is a per-thread mailbox of one int per triangle.
  bool blocked(const Vector3d& o, const Vector3d& s, double tol, std::vector<int>& stamp, int& epoch) const {
    const Vector3d d = s - o;
    const double len = d.norm();
    if (!(len > 0)) return false;
    const Vector3d dir = d / len;
    ++epoch;
    bool hit = false;
    walk(o, dir, len, [&](size_t cell) {
      for (size_t k = offsets_[cell]; k < offsets_[cell + 1]; ++k) {
        const Index f = items_[k];
        if (stamp[static_cast<size_t>(f)] == epoch) continue;
        stamp[static_cast<size_t>(f)] = epoch;
        const double t = intersect(tris_[static_cast<size_t>(f)], o, dir);
        if (t > 0 && t < len - tol) {
          hit = true;
          return false;
        }
      }
      return true;
    });
    return hit;
  }

  // The faces within r of p, with their distances.
  std::vector<std::pair<double, Index>> near(const Vector3d& p, double r) const {
    std::vector<std::pair<double, Index>> out;
    const std::array<int, 3> c0 = cell_of((p.array() - r).matrix()), c1 = cell_of((p.array() + r).matrix());
    for (int x = c0[0]; x <= c1[0]; ++x)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int z = c0[2]; z <= c1[2]; ++z) {
          const size_t c = index(x, y, z);
          for (size_t k = offsets_[c]; k < offsets_[c + 1]; ++k) {
            const Index f = items_[k];
            const double dist = (closest_on_triangle(tris_[static_cast<size_t>(f)], p) - p).norm();
            if (dist <= r && std::none_of(out.begin(), out.end(), [f](const auto& e) { return e.second == f; }))
              out.emplace_back(dist, f);
          }
        }
    std::sort(out.begin(), out.end());
    return out;
  }

  double cell_size() const { return cell_; }

 private:
  std::array<int, 3> cell_of(const Vector3d& p) const {
    std::array<int, 3> c{};
    for (int k = 0; k < 3; ++k) c[k] = std::clamp(static_cast<int>(std::floor((p[k] - lo_[k]) / cell_)), 0, n_[k] - 1);
    return c;
  }
  size_t index(int x, int y, int z) const { return (static_cast<size_t>(z) * n_[1] + y) * n_[0] + x; }

  // Visits the cells the segment o + t·dir, t ∈ [0, len], passes, in order, until fn says stop.
  template <typename Fn>
  void walk(const Vector3d& o, const Vector3d& dir, double len, Fn&& fn) const {
    // Clip to the grid box.
    double t0 = 0, t1 = len;
    for (int k = 0; k < 3; ++k) {
      const double a = lo_[k], b = lo_[k] + n_[k] * cell_;
      if (std::abs(dir[k]) < 1e-300) {
        if (o[k] < a || o[k] > b) return;
        continue;
      }
      double ta = (a - o[k]) / dir[k], tb = (b - o[k]) / dir[k];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 > t1) return;
    const Vector3d start = o + t0 * dir;
    std::array<int, 3> c = cell_of(start), step{};
    std::array<double, 3> t_max{}, t_delta{};
    for (int k = 0; k < 3; ++k) {
      if (dir[k] > 0) {
        step[k] = 1;
        t_max[k] = t0 + (lo_[k] + (c[k] + 1) * cell_ - start[k]) / dir[k];
        t_delta[k] = cell_ / dir[k];
      } else if (dir[k] < 0) {
        step[k] = -1;
        t_max[k] = t0 + (lo_[k] + c[k] * cell_ - start[k]) / dir[k];
        t_delta[k] = -cell_ / dir[k];
      } else {
        step[k] = 0;
        t_max[k] = t_delta[k] = std::numeric_limits<double>::infinity();
      }
    }
    while (true) {
      if (!fn(index(c[0], c[1], c[2]))) return;
      const int k = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
      if (t_max[k] > t1) return;
      c[k] += step[k];
      if (c[k] < 0 || c[k] >= n_[k]) return;
      t_max[k] += t_delta[k];
    }
  }

  const std::vector<Triangle>& tris_;
  Vector3d lo_;
  double cell_ = 1;
  std::array<int, 3> n_{};
  std::vector<size_t> offsets_;
  std::vector<Index> items_;
};

// ---- the model, naively ----

struct Gun {
  Vector3d base, dir, pos;
  double time_s, lo_mm, hi_mm;
};

struct Model {
  double gamma_deg, flow, tol;
  double min_reach = 0;  // f (1/mm²) a gun must give a point, somewhere in its interval, to reach it
  std::vector<double> theta_deg, h_per_sr, impact_deg, zeta;
};

struct Point {
  double thickness = 0;
  bool reachable = false;
};

// f (1/mm²) of a gun at g with axis a on p (normal m): the cone, the facing, no occlusion.
double influence(const Vector3d& p, const Vector3d& m, const Vector3d& g, const Vector3d& a, const Model& model) {
  const Vector3d r = p - g;
  const double rho = r.norm();
  if (!(rho > 0)) return 0;
  const double cos_theta = r.dot(a) / rho, cos_imp = -r.dot(m) / rho;
  const double theta = std::acos(std::clamp(cos_theta, -1.0, 1.0)) * kDeg;
  if (theta > model.gamma_deg || cos_imp <= 0) return 0;
  const double imp = std::acos(std::min(1.0, cos_imp)) * kDeg;
  return cos_imp * lookup(model.theta_deg, model.h_per_sr, theta) * lookup(model.impact_deg, model.zeta, imp) /
         (rho * rho);
}

// The thickness at p (normal m) from every gun, and whether some gun reaches p: from where it
// stands, or from one of five evenly spaced distances over its interval, at f >= min_reach
// (any f > 0 when min_reach is 0), with the line from where it stands clear.
Point deposit(const Vector3d& p, const Vector3d& m, const std::vector<Gun>& guns, const Model& model, const Grid& grid,
              std::vector<int>& stamp, int& epoch) {
  Point out;
  const double tan_gamma = std::tan(model.gamma_deg / kDeg), cos_gamma = std::cos(model.gamma_deg / kDeg);
  for (const Gun& g : guns) {
    const Vector3d r = p - g.pos;
    const double cos_theta = -r.dot(g.dir) / r.norm();
    if (cos_theta < cos_gamma - 1e-9) continue;  // clearly outside; the exact test follows
    const double f = influence(p, m, g.pos, -g.dir, model);
    if (!(f > 0)) continue;
    if (grid.blocked(g.pos, p, model.tol, stamp, epoch)) continue;
    out.thickness += model.flow * g.time_s * f;
    if (f >= model.min_reach) out.reachable = true;
  }
  if (out.reachable) return out;
  // No gun reaches p where it stands: might one within its distance interval? The cone holds p
  // from d ≥ a + ρ/tan γ on (a, ρ: p's axial and radial offsets from the base), facing is a
  // half-line in d; occlusion is tested from the gun's actual position.
  for (const Gun& g : guns) {
    const Vector3d q = p - g.base;
    const double a = q.dot(g.dir), rho = (q - a * g.dir).norm();
    double lo = std::max(g.lo_mm, a + rho / tan_gamma), hi = g.hi_mm;
    const double nm = g.dir.dot(m), qm = q.dot(m);  // facing: d·nm > qm
    if (nm > 0)
      lo = std::max(lo, qm / nm);
    else if (nm < 0)
      hi = std::min(hi, qm / nm);
    else if (qm >= 0)
      continue;
    if (lo > hi) continue;
    if (model.min_reach > 0) {
      bool enough = false;
      for (int k = 0; k < 5 && !enough; ++k) {
        const double d = g.lo_mm + (g.hi_mm - g.lo_mm) * k / 4;
        enough = influence(p, m, g.base + d * g.dir, -g.dir, model) >= model.min_reach;
      }
      if (!enough) continue;
    }
    if (grid.blocked(g.pos, p, model.tol, stamp, epoch)) continue;
    out.reachable = true;
    break;
  }
  return out;
}

struct Summary {
  double mean = 0, max = 0;
  long count = 0;
  void add(double e) {
    mean += std::abs(e);
    max = std::max(max, std::abs(e));
    ++count;
  }
  void finish() {
    if (count > 0) mean /= static_cast<double>(count);
  }
  json to_json() const { return {{"mean_abs_rel_error", mean}, {"max_abs_rel_error", max}, {"count", count}}; }
};

double distance_to_segments(const Vector3d& p, const std::vector<std::pair<Vector3d, Vector3d>>& segs) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [a, b] : segs) {
    const Vector3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

int usage() {
  std::fprintf(stderr,
               "usage: recompute_check MESH OUTDIR [--points N (20000)] [--seed S (1)] [--unit-scale F (report's)] "
               "[--json] [--dump FILE.csv] [--explain X,Y,Z]\n");
  return 2;
}

int run(int argc, char** argv) {
  std::vector<std::string> pos;
  long n_points = 20000;
  unsigned long long seed = 1;
  double unit_scale_override = 0;
  bool as_json = false;
  std::string dump, explain;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--points")
      n_points = std::stol(value());
    else if (a == "--seed")
      seed = std::stoull(value());
    else if (a == "--unit-scale")
      unit_scale_override = std::stod(value());
    else if (a == "--json")
      as_json = true;
    else if (a == "--dump")
      dump = value();
    else if (a == "--explain")
      explain = value();
    else if (a == "-h" || a == "--help")
      return usage();
    else if (!a.empty() && a[0] == '-')
      throw std::invalid_argument("unknown option " + a);
    else
      pos.push_back(a);
  }
  if (pos.size() != 2 || n_points < 0) return usage();
  const std::string mesh_path = pos[0], dir = pos[1];
  const auto t_start = std::chrono::steady_clock::now();

  const json rep = json::parse(slurp(dir + "/report.json"));
  const json& par = rep.at("parameters");
  sprayplan::MeshLoadOptions lo;
  lo.flip = par.value("flip", false);
  lo.unit_scale = unit_scale_override > 0 ? unit_scale_override : par.value("unit_scale", 1.0);
  Mesh mesh = sprayplan::load_mesh(mesh_path, lo);
  // Which surface is masked is an input, not the model: the shared reader and rule decide it
  // (a PLY 'mask' property, or the run's --mask mesh); its deposit is recomputed here.
  const std::string mask_mesh = par.value("mask_mesh", std::string());
  if (!mask_mesh.empty()) {
    sprayplan::MeshLoadOptions ml;
    ml.unit_scale = lo.unit_scale;
    sprayplan::mask_from_mesh(mesh, sprayplan::load_mesh(mask_mesh, ml), par.value("mask_mesh_distance_mm", 0.5));
  }

  // (d) Faces the run turned round.
  long flipped = 0;
  if (rep.contains("orientation") && rep["orientation"].contains("flipped_face_runs")) {
    for (const auto& run_json : rep["orientation"]["flipped_face_runs"]) {
      const Index b = run_json.at(0), e = run_json.at(1);
      for (Index f = std::max<Index>(b, 0); f < std::min(e, mesh.num_faces()); ++f) {
        std::swap(mesh.faces(f, 1), mesh.faces(f, 2));
        ++flipped;
      }
    }
  }

  std::vector<Triangle> tris(static_cast<size_t>(mesh.num_faces()));
  double total_area = 0;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    Triangle& t = tris[static_cast<size_t>(f)];
    t.v0 = mesh.vertices.row(mesh.faces(f, 0)).transpose();
    t.e1 = mesh.vertices.row(mesh.faces(f, 1)).transpose() - t.v0;
    t.e2 = mesh.vertices.row(mesh.faces(f, 2)).transpose() - t.v0;
    const Vector3d c = t.e1.cross(t.e2);
    t.area = 0.5 * c.norm();
    t.normal = c.norm() > 0 ? Vector3d(c / c.norm()) : Vector3d::Zero();
    total_area += t.area;
  }
  const Grid grid(tris);

  // Boundary edges (one face), for the interior test.
  std::vector<std::pair<Vector3d, Vector3d>> boundary;
  {
    std::map<std::pair<Index, Index>, int> edges;
    for (Index f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Index a = mesh.faces(f, k), b = mesh.faces(f, (k + 1) % 3);
        ++edges[{std::min(a, b), std::max(a, b)}];
      }
    for (const auto& [e, count] : edges)
      if (count == 1)
        boundary.emplace_back(mesh.vertices.row(e.first).transpose(), mesh.vertices.row(e.second).transpose());
  }

  const json& dep = rep.at("deposition");
  Model model;
  model.gamma_deg = dep.at("opening_angle_deg");
  model.flow = dep.at("flow_rate_mm3_per_s");
  model.tol = rep.contains("visibility") ? rep["visibility"].value("hit_tolerance_mm", 1e-3) : 1e-3;
  model.theta_deg = dep.at("profile").at("theta_deg").get<std::vector<double>>();
  model.h_per_sr = dep.at("profile").at("h_per_sr").get<std::vector<double>>();
  model.impact_deg = dep.at("efficiency").at("impact_deg").get<std::vector<double>>();
  model.zeta = dep.at("efficiency").at("zeta").get<std::vector<double>>();
  const double d_min = par.at("distance_min_mm"), d_max = par.at("distance_max_mm");
  // The reach rule of report.json: a share of f straight below a gun at mid distance.
  model.min_reach =
      par.value("min_reach_pct", 0.0) / 100 *
      influence(Vector3d::Zero(), Vector3d::UnitZ(), Vector3d(0, 0, 0.5 * (d_min + d_max)), -Vector3d::UnitZ(), model);
  const double footprint = 0.5 * (d_min + d_max) * std::tan(model.gamma_deg / kDeg);
  const bool has_clearance = par.contains("clearance_mm") && par["clearance_mm"].is_number();
  const double clearance = has_clearance ? par["clearance_mm"].get<double>() : 0.0;

  const Csv gcsv =
      read_csv(dir + "/guns.csv", {"base_x", "base_y", "base_z", "dir_x", "dir_y", "dir_z", "distance_mm", "time_s"});
  const bool has_interval = gcsv.has("distance_lo_mm") && gcsv.has("distance_hi_mm");
  std::vector<Gun> guns;
  for (size_t j = 0; j < gcsv.rows.size(); ++j) {
    Gun g;
    g.base = {gcsv.at(j, "base_x"), gcsv.at(j, "base_y"), gcsv.at(j, "base_z")};
    g.dir = Vector3d(gcsv.at(j, "dir_x"), gcsv.at(j, "dir_y"), gcsv.at(j, "dir_z")).normalized();
    g.pos = g.base + gcsv.at(j, "distance_mm") * g.dir;
    g.time_s = gcsv.at(j, "time_s");
    g.lo_mm = has_interval ? gcsv.at(j, "distance_lo_mm") : d_min;
    g.hi_mm = has_interval ? gcsv.at(j, "distance_hi_mm") : d_max;
    guns.push_back(g);
  }

  if (!explain.empty()) {
    Vector3d q;
    if (std::sscanf(explain.c_str(), "%lf,%lf,%lf", &q.x(), &q.y(), &q.z()) != 3)
      throw std::invalid_argument("--explain takes X,Y,Z");
    const auto near = grid.near(q, 5 * grid.cell_size());
    if (near.empty()) throw std::runtime_error("no face near " + explain);
    const Triangle& t = tris[static_cast<size_t>(near.front().second)];
    const Vector3d p = closest_on_triangle(t, q), m = t.normal;
    std::vector<int> stamp(tris.size(), 0);
    int epoch = 0;
    std::printf("point %.4f %.4f %.4f face %d normal %.4f %.4f %.4f\n", p.x(), p.y(), p.z(), near.front().second, m.x(),
                m.y(), m.z());
    std::printf(
        "gun,base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s,theta_deg,impact_deg,occluded,thickness_mm\n");
    double total = 0;
    for (size_t j = 0; j < guns.size(); ++j) {
      const Gun& g = guns[j];
      const Vector3d r = p - g.pos;
      const double rho = r.norm();
      const double theta = std::acos(std::clamp(-r.dot(g.dir) / rho, -1.0, 1.0)) * kDeg, cos_imp = -r.dot(m) / rho;
      if (theta > model.gamma_deg || cos_imp <= 0) continue;
      const bool occluded = grid.blocked(g.pos, p, model.tol, stamp, epoch);
      const double imp = std::acos(std::min(1.0, cos_imp)) * kDeg;
      const double a = occluded ? 0.0
                                : model.flow * g.time_s * cos_imp * lookup(model.theta_deg, model.h_per_sr, theta) *
                                      lookup(model.impact_deg, model.zeta, imp) / (rho * rho);
      total += a;
      std::printf("%zu,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.3f,%.4f,%.3f,%.3f,%d,%.6f\n", j, g.base.x(), g.base.y(),
                  g.base.z(), g.dir.x(), g.dir.y(), g.dir.z(), (g.pos - g.base).norm(), g.time_s, theta, imp, occluded,
                  a);
    }
    std::printf("total %.6f mm\n", total);
    return 0;
  }

  const int threads = omp_get_max_threads();
  std::vector<std::vector<int>> stamps(static_cast<size_t>(threads), std::vector<int>(tris.size(), 0));
  std::vector<int> epochs(static_cast<size_t>(threads), 0);

  // (a) The samples.
  const Csv scsv = read_csv(dir + "/samples.csv", {"x", "y", "z", "nx", "ny", "nz", "target_mm", "thickness_mm"});
  const size_t n_samples = scsv.rows.size();
  // Masked samples (target 0) are compared against the mean coated target.
  double target_sum = 0;
  long coated_count = 0;
  for (size_t s = 0; s < n_samples; ++s)
    if (scsv.at(s, "target_mm") > 0) target_sum += scsv.at(s, "target_mm"), ++coated_count;
  const double reference_target = coated_count > 0 ? target_sum / coated_count : 1.0;
  std::vector<double> sample_diff(n_samples, 0);
  std::vector<char> sample_normal_ok(n_samples, 1), sample_on_surface(n_samples, 1), sample_reach(n_samples, 0);
#pragma omp parallel for schedule(dynamic, 16)
  for (long i = 0; i < static_cast<long>(n_samples); ++i) {
    const int th = omp_get_thread_num();
    const size_t s = static_cast<size_t>(i);
    const Vector3d p(scsv.at(s, "x"), scsv.at(s, "y"), scsv.at(s, "z"));
    const Vector3d m_csv(scsv.at(s, "nx"), scsv.at(s, "ny"), scsv.at(s, "nz"));
    // The normal of the face the sample lies on, by this program's own reading of the mesh (an
    // edge's two faces: either may be the sample's).
    const auto near = grid.near(p, 1e-4);
    Vector3d m = m_csv;
    if (near.empty()) {
      sample_on_surface[s] = 0;
    } else {
      bool ok = false;
      for (const auto& [dist, f] : near) ok = ok || tris[static_cast<size_t>(f)].normal.dot(m_csv) > 1 - 1e-9;
      if (!ok) {
        sample_normal_ok[s] = 0;
        m = tris[static_cast<size_t>(near.front().second)].normal;
      }
    }
    const Point r = deposit(p, m, guns, model, grid, stamps[static_cast<size_t>(th)], epochs[static_cast<size_t>(th)]);
    sample_diff[s] = std::abs(r.thickness - scsv.at(s, "thickness_mm")) /
                     (scsv.at(s, "target_mm") > 0 ? scsv.at(s, "target_mm") : reference_target);
    sample_reach[s] = r.reachable;
  }
  double max_diff = 0;
  long differ = 0, normals_differ = 0, off_surface = 0, reach_disagree = 0, sample_unreachable = 0;
  const bool has_reach_col = scsv.has("reachable");
  for (size_t s = 0; s < n_samples; ++s) {
    max_diff = std::max(max_diff, sample_diff[s]);
    differ += sample_diff[s] > 1e-6;
    normals_differ += !sample_normal_ok[s];
    off_surface += !sample_on_surface[s];
    sample_unreachable += !sample_reach[s];
    if (has_reach_col) reach_disagree += (scsv.at(s, "reachable") != 0) != (sample_reach[s] != 0);
  }

  // (b) Random area-weighted points.
  std::mt19937_64 rng(seed);
  std::vector<double> cumulative(tris.size());
  {
    double acc = 0;
    for (size_t f = 0; f < tris.size(); ++f) cumulative[f] = acc += tris[f].area;
  }
  struct Draw {
    Vector3d p;
    Index face;
    double target;
    bool masked;
  };
  std::vector<Draw> draws;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double constant_target =
      par.contains("target_mm") && par["target_mm"].is_number() ? par["target_mm"].get<double>() : 1.0;
  for (long i = 0; i < n_points; ++i) {
    const double u = unit(rng) * cumulative.back();
    const size_t f =
        std::min(static_cast<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin()),
                 tris.size() - 1);
    double a = unit(rng), b = unit(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const Triangle& t = tris[f];
    Draw d{t.v0 + a * t.e1 + b * t.e2, static_cast<Index>(f), constant_target, false};
    if (mesh.has_mask()) {
      const Index fi = static_cast<Index>(f);
      d.masked = (1 - a - b) * mesh.vertex_mask[mesh.faces(fi, 0)] + a * mesh.vertex_mask[mesh.faces(fi, 1)] +
                     b * mesh.vertex_mask[mesh.faces(fi, 2)] >=
                 0.5;
    }
    if (mesh.has_target()) {
      const Index fi = static_cast<Index>(f);
      d.target = (1 - a - b) * mesh.vertex_target_mm[mesh.faces(fi, 0)] + a * mesh.vertex_target_mm[mesh.faces(fi, 1)] +
                 b * mesh.vertex_target_mm[mesh.faces(fi, 2)];
    }
    draws.push_back(d);
  }
  std::vector<double> err(draws.size());
  std::vector<char> reach(draws.size()), interior(draws.size());
#pragma omp parallel for schedule(dynamic, 16)
  for (long i = 0; i < static_cast<long>(draws.size()); ++i) {
    const int th = omp_get_thread_num();
    const Draw& d = draws[static_cast<size_t>(i)];
    const Point r = deposit(d.p, tris[static_cast<size_t>(d.face)].normal, guns, model, grid,
                            stamps[static_cast<size_t>(th)], epochs[static_cast<size_t>(th)]);
    // A masked point keeps its deposit (mm) in err: it has no relative error.
    err[static_cast<size_t>(i)] = d.masked ? r.thickness : (r.thickness - d.target) / d.target;
    reach[static_cast<size_t>(i)] = r.reachable;
    interior[static_cast<size_t>(i)] = distance_to_segments(d.p, boundary) > footprint;
  }
  if (!dump.empty()) {
    std::FILE* f = std::fopen(dump.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write '" + dump + "'");
    std::fprintf(f, "x,y,z,nx,ny,nz,target_mm,thickness_mm,rel_error,reachable,interior\n");
    for (size_t i = 0; i < draws.size(); ++i) {
      const Vector3d& p = draws[i].p;
      const Vector3d& m = tris[static_cast<size_t>(draws[i].face)].normal;
      std::fprintf(f, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d\n", p.x(), p.y(), p.z(), m.x(), m.y(), m.z(),
                   draws[i].target, (1 + err[i]) * draws[i].target, err[i], reach[i], interior[i]);
    }
    std::fclose(f);
  }
  Summary all, reachable, interior_reachable;
  long masked_points = 0;
  double masked_sum_um = 0, masked_max_um = 0;
  for (size_t i = 0; i < draws.size(); ++i) {
    if (draws[i].masked) {
      ++masked_points;
      masked_sum_um += 1e3 * err[i];
      masked_max_um = std::max(masked_max_um, 1e3 * err[i]);
      continue;
    }
    all.add(err[i]);
    if (reach[i]) reachable.add(err[i]);
    if (reach[i] && interior[i]) interior_reachable.add(err[i]);
  }
  all.finish();
  reachable.finish();
  interior_reachable.finish();

  // (c) Guns standing where they cannot.
  long crossing = 0, too_close = 0;
  std::vector<size_t> crossing_ids, close_ids;  // the first few, for a look
  {
    std::vector<int>& stamp = stamps[0];
    int& epoch = epochs[0];
    for (size_t j = 0; j < guns.size(); ++j) {
      const Gun& g = guns[j];
      if (grid.blocked(g.pos, g.base, model.tol, stamp, epoch)) {
        ++crossing;
        if (crossing_ids.size() < 10) crossing_ids.push_back(j);
      }
      if (has_clearance && clearance > 0 && !grid.near(g.pos, clearance).empty()) {
        ++too_close;
        if (close_ids.size() < 10) close_ids.push_back(j);
      }
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  json out = {{"mesh", mesh_path},
              {"dir", dir},
              {"triangles", mesh.num_faces()},
              {"area_mm2", total_area},
              {"guns", guns.size()},
              {"gun_interval_from", has_interval ? "guns.csv" : "report.json parameters"},
              {"flipped_faces", flipped},
              {"grid_cell_mm", grid.cell_size()},
              {"samples",
               {{"count", n_samples},
                {"max_abs_diff_over_target", max_diff},
                {"differ_1e-6", differ},
                {"normals_differ", normals_differ},
                {"off_surface", off_surface},
                {"unreachable", sample_unreachable},
                {"reachable_disagree", has_reach_col ? json(reach_disagree) : json(nullptr)}}},
              {"dense",
               {{"points", draws.size()},
                {"seed", seed},
                {"all", all.to_json()},
                {"reachable", reachable.to_json()},
                {"interior_reachable", interior_reachable.to_json()},
                {"interior_definition_mm", footprint},
                {"unreachable_share",
                 draws.empty() ? 0.0
                               : 1.0 - static_cast<double>(reachable.count) /
                                           std::max<double>(1.0, static_cast<double>(draws.size() - masked_points))}}},
              {"masked",
               {{"points", masked_points},
                {"mean_um", masked_points ? masked_sum_um / masked_points : 0.0},
                {"max_um", masked_max_um}}},
              {"guns_check",
               {{"crossing_part", crossing},
                {"crossing_first_rows", crossing_ids},
                {"within_clearance_first_rows", close_ids},
                {"clearance_mm", has_clearance ? json(clearance) : json(nullptr)},
                {"within_clearance", has_clearance ? json(too_close) : json(nullptr)}}},
              {"seconds", seconds},
              {"threads", threads}};
  if (as_json) {
    std::printf("%s\n", out.dump(1).c_str());
    return 0;
  }
  std::printf("recompute_check: %s, %d triangles, %.0f mm², %zu guns (intervals from %s), %ld faces flipped\n",
              mesh_path.c_str(), mesh.num_faces(), total_area, guns.size(), has_interval ? "guns.csv" : "report.json",
              flipped);
  std::printf("samples: %zu, max |program - recomputed| / target %.3g, %ld differ by > 1e-6\n", n_samples, max_diff,
              differ);
  std::printf("samples: normals differing from the mesh's %ld, off the surface %ld\n", normals_differ, off_surface);
  std::printf("samples: unreachable %ld", sample_unreachable);
  if (has_reach_col) std::printf(", reachable flag disagrees with samples.csv at %ld", reach_disagree);
  std::printf("\n");
  std::printf("dense: %zu points (seed %llu), all: mean %.3f %%, max %.3f %%\n", draws.size(), seed, 100 * all.mean,
              100 * all.max);
  std::printf(
      "dense: reachable: mean %.3f %%, max %.3f %%; interior reachable (> %.2f mm from the boundary): mean %.3f %%, "
      "max %.3f %%\n",
      100 * reachable.mean, 100 * reachable.max, footprint, 100 * interior_reachable.mean,
      100 * interior_reachable.max);
  std::printf("dense: unreachable share %.3f %%\n",
              draws.empty()
                  ? 0.0
                  : 100 * (1.0 - static_cast<double>(reachable.count) /
                                     std::max<double>(1.0, static_cast<double>(draws.size() - masked_points))));
  if (masked_points > 0)
    std::printf("dense: masked %ld points, deposit mean %.3g um, max %.3g um\n", masked_points,
                masked_sum_um / masked_points, masked_max_um);
  std::printf("guns: crossing the part %ld\n", crossing);
  if (has_clearance)
    std::printf("guns: within the clearance (%.3g mm) of the mesh %ld\n", clearance, too_close);
  else
    std::printf("guns: within the clearance: - (no parameters.clearance_mm)\n");
  std::printf("time: %.2f s on %d threads\n", seconds, threads);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "recompute_check: %s\n", e.what());
    return 3;
  }
}
