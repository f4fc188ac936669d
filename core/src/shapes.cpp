#include "sprayplan/shapes.h"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <utility>

namespace sprayplan {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;
// Row spacing over point spacing that makes offset rows form equilateral triangles.
constexpr double kRowRatio = std::numbers::sqrt3 / 2;

constexpr std::array<std::pair<Shape, std::string_view>, 10> kNames = {{
    {Shape::kPlane, "plane"},
    {Shape::kCylinder, "cylinder"},
    {Shape::kSphere, "sphere"},
    {Shape::kSaddle, "saddle"},
    {Shape::kInteriorCylinder, "interior-cylinder"},
    {Shape::kInteriorSphere, "interior-sphere"},
    {Shape::kHill, "hill"},
    {Shape::kBpillar, "bpillar"},
    {Shape::kHat, "hat"},
    {Shape::kRibLip, "rib-lip"},
}};

// SPEC §7 dimensions, mm.
constexpr double kPlaneSide = 200;
constexpr double kRadius = 100;  // cylinder and sphere
constexpr double kCylinderLength = 200;
constexpr double kCylinderArc = 2 * kPi / 3;    // rad
constexpr double kCapHalfAngle = kPi / 3;       // rad
constexpr double kSaddleCurvature = 1.0 / 300;  // z = c·(x² − y²)
constexpr double kHillRadius = 60;

int segments(double length, double spacing) { return std::max(1, static_cast<int>(std::lround(length / spacing))); }

// Parameters in [0, 1] of a row of `n` segments; an offset row is shifted by half a segment and
// keeps its end points, which gives it n + 1 segments, the outer two halves.
std::vector<double> row_params(int n, bool offset) {
  std::vector<double> p;
  p.reserve(static_cast<size_t>(n) + 2);
  p.push_back(0);
  for (int i = offset ? 0 : 1; i < n; ++i) p.push_back((i + (offset ? 0.5 : 0.0)) / n);
  p.push_back(1);
  return p;
}

// Builds a surface as rows of points joined by triangle strips. A strip's triangles are
// counter-clockwise seen from the side that (direction along the rows) × (direction from the
// first row to the second) points to.
class StripMesher {
 public:
  using Row = std::vector<Index>;

  Row add_row(const std::vector<Vector3d>& points) {
    Row row;
    row.reserve(points.size());
    for (const Vector3d& p : points) {
      row.push_back(static_cast<Index>(vertices_.size()));
      vertices_.push_back(p);
    }
    return row;
  }

  // Joins two open polylines whose first points and last points lie opposite each other. Each step
  // advances along the row whose next point makes the shorter diagonal (ties advance `a`), which
  // keeps the triangles well shaped where the rows' point counts differ.
  void join(const Row& a, const Row& b) {
    size_t i = 0, j = 0;
    while (i + 1 < a.size() || j + 1 < b.size()) {
      bool advance_a = j + 1 == b.size();
      if (i + 1 < a.size() && j + 1 < b.size()) advance_a = dist2(a[i + 1], b[j]) <= dist2(a[i], b[j + 1]);
      if (advance_a) {
        faces_.push_back({a[i], a[i + 1], b[j]});
        ++i;
      } else {
        faces_.push_back({a[i], b[j + 1], b[j]});
        ++j;
      }
    }
  }

  // Joins two closed loops running the same way round; `b` may be a single point (a fan).
  void join_closed(const Row& a, const Row& b) {
    size_t start = 0;
    for (size_t k = 1; k < b.size(); ++k)
      if (dist2(a[0], b[k]) < dist2(a[0], b[start])) start = k;
    Row a_open = a, b_open;
    a_open.push_back(a[0]);
    for (size_t k = 0; k < b.size(); ++k) b_open.push_back(b[(start + k) % b.size()]);
    if (b.size() > 1) b_open.push_back(b[start]);
    join(a_open, b_open);
  }

  const Vector3d& point(Index v) const { return vertices_[static_cast<size_t>(v)]; }

  Mesh finish() const {
    Mesh mesh;
    mesh.vertices.resize(static_cast<Index>(vertices_.size()), 3);
    for (size_t v = 0; v < vertices_.size(); ++v) mesh.vertices.row(static_cast<Index>(v)) = vertices_[v].transpose();
    mesh.faces.resize(static_cast<Index>(faces_.size()), 3);
    for (size_t f = 0; f < faces_.size(); ++f)
      for (int k = 0; k < 3; ++k) mesh.faces(static_cast<Index>(f), k) = faces_[f][static_cast<size_t>(k)];
    return mesh;
  }

 private:
  double dist2(Index p, Index q) const {
    return (vertices_[static_cast<size_t>(p)] - vertices_[static_cast<size_t>(q)]).squaredNorm();
  }

  std::vector<Vector3d> vertices_;
  std::vector<std::array<Index, 3>> faces_;
};

// A surface r(u, v) over [0, 1]², meshed as rows of constant v with `nu` segments and `nv` strips,
// odd rows offset. Counter-clockwise seen from the side of r_u × r_v.
Mesh grid_surface(int nu, int nv, const std::function<Vector3d(double u, double v)>& r) {
  StripMesher mesher;
  StripMesher::Row previous;
  for (int k = 0; k <= nv; ++k) {
    const double v = static_cast<double>(k) / nv;
    std::vector<Vector3d> points;
    for (const double u : row_params(nu, k % 2 == 1)) points.push_back(r(u, v));
    StripMesher::Row row = mesher.add_row(points);
    if (k > 0) mesher.join(previous, row);
    previous = std::move(row);
  }
  return mesher.finish();
}

Mesh plane(double h) {
  return grid_surface(segments(kPlaneSide, h), segments(kPlaneSide, kRowRatio * h),
                      [](double u, double v) { return Vector3d((u - 0.5) * kPlaneSide, (v - 0.5) * kPlaneSide, 0); });
}

Mesh cylinder(double h) {
  // Rows run along the arc: r_φ × r_y is the outward radial direction.
  const double arc_mm = kRadius * kCylinderArc;
  return grid_surface(segments(arc_mm, h), segments(kCylinderLength, kRowRatio * h), [](double u, double v) {
    const double phi = (u - 0.5) * kCylinderArc;
    return Vector3d(kRadius * std::sin(phi), (v - 0.5) * kCylinderLength, kRadius * std::cos(phi));
  });
}

// Arc length of the parabola z = c·x² from 0 to x, and its inverse.
double parabola_arc(double x) {
  const double cx2 = 2 * kSaddleCurvature * x;
  return (cx2 * std::sqrt(1 + cx2 * cx2) + std::asinh(cx2)) / (4 * kSaddleCurvature);
}
double parabola_x_at_arc(double s) {
  // Newton from x = |s| ≥ the root: the arc length is convex in |x|, so it descends monotonically.
  const double target = std::abs(s);
  double x = target;
  for (int it = 0; it < 60; ++it) {
    const double step = (parabola_arc(x) - target) / std::hypot(1.0, 2 * kSaddleCurvature * x);
    x -= step;
    if (std::abs(step) < 1e-12 * (1 + target)) break;
  }
  return std::copysign(x, s);
}

Mesh saddle(double h) {
  // The curves y = const are congruent parabolas in x, and likewise x = const in y, so arc length
  // along x and along y as parameters keeps the point spacing even in both directions.
  const double half_arc = parabola_arc(kPlaneSide / 2);
  const int nu = segments(2 * half_arc, h), nv = segments(2 * half_arc, kRowRatio * h);
  return grid_surface(nu, nv, [half_arc](double u, double v) {
    const double x = parabola_x_at_arc((2 * u - 1) * half_arc), y = parabola_x_at_arc((2 * v - 1) * half_arc);
    return Vector3d(x, y, kSaddleCurvature * (x * x - y * y));
  });
}

Mesh sphere_cap(double h) {
  // Rings at even polar-angle steps from the apex, each with as many points as its circumference
  // takes, odd rings turned by half a spacing. The strips run from the outer ring inwards: along a
  // ring (+φ) × inwards (−θ) is the outward normal.
  const int rings = segments(kRadius * kCapHalfAngle, kRowRatio * h);
  StripMesher mesher;
  std::vector<StripMesher::Row> loops;
  for (int k = 0; k <= rings; ++k) {
    const double theta = kCapHalfAngle * k / rings;
    const int n = k == 0 ? 1 : std::max(3, segments(2 * kPi * kRadius * std::sin(theta), h));
    std::vector<Vector3d> points;
    for (int i = 0; i < n; ++i) {
      const double phi = 2 * kPi * (i + 0.5 * (k % 2)) / n;
      points.emplace_back(kRadius * std::sin(theta) * std::cos(phi), kRadius * std::sin(theta) * std::sin(phi),
                          kRadius * std::cos(theta));
    }
    loops.push_back(mesher.add_row(points));
  }
  for (int k = rings; k > 0; --k) mesher.join_closed(loops[static_cast<size_t>(k)], loops[static_cast<size_t>(k) - 1]);
  return mesher.finish();
}

Mesh hill(double h, double target_mm) {
  Mesh mesh = plane(h);
  mesh.vertex_target_mm.resize(mesh.num_vertices());
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    const double r = std::hypot(mesh.vertices(v, 0), mesh.vertices(v, 1));
    mesh.vertex_target_mm[v] =
        r < kHillRadius ? target_mm * (1 + 0.25 * (1 + std::cos(kPi * r / kHillRadius))) : target_mm;
  }
  return mesh;
}

// A planar polyline with rounded interior corners, parametrised by arc length.
class FilletedPolyline {
 public:
  // `radii[i]` rounds corner i + 1; each fillet must fit within its two segments.
  FilletedPolyline(const std::vector<Vector2d>& corners, const std::vector<double>& radii) {
    Vector2d from = corners.front();
    for (size_t c = 1; c + 1 < corners.size(); ++c) {
      const Vector2d d1 = (corners[c] - corners[c - 1]).normalized(), d2 = (corners[c + 1] - corners[c]).normalized();
      const double turn = std::atan2(d1.x() * d2.y() - d1.y() * d2.x(), d1.dot(d2));  // > 0: a left turn
      const double r = radii[c - 1], tangent = r * std::tan(std::abs(turn) / 2);
      const Vector2d start = corners[c] - tangent * d1;
      assert((start - from).dot(d1) >= 0 && "fillet overlaps the previous one");
      add_line(from, start);
      const Vector2d centre = start + std::copysign(r, turn) * Vector2d(-d1.y(), d1.x());
      pieces_.push_back(
          {centre, r, std::atan2(start.y() - centre.y(), start.x() - centre.x()), turn, r * std::abs(turn)});
      from = corners[c] + tangent * d2;
    }
    add_line(from, corners.back());
    for (const Piece& p : pieces_) length_ += p.length;
  }

  double length() const { return length_; }
  /// The lengths of its pieces (straight lines and fillet arcs) in order; they sum to length().
  std::vector<double> piece_lengths() const {
    std::vector<double> l;
    for (const Piece& p : pieces_) l.push_back(p.length);
    return l;
  }

  Vector2d at(double s) const {
    for (const Piece& p : pieces_) {
      if (s <= p.length || &p == &pieces_.back()) {
        const double f = std::clamp(s / p.length, 0.0, 1.0);
        if (p.radius == 0) return p.origin + f * Vector2d(std::cos(p.angle), std::sin(p.angle)) * p.length;
        const double angle = p.angle + f * p.turn;
        return p.origin + p.radius * Vector2d(std::cos(angle), std::sin(angle));
      }
      s -= p.length;
    }
    return {};
  }

 private:
  // A line (radius 0: from origin in direction angle) or an arc (centre origin, from angle, turning
  // by turn rad).
  struct Piece {
    Vector2d origin;
    double radius, angle, turn, length;
  };

  void add_line(const Vector2d& a, const Vector2d& b) {
    const Vector2d d = b - a;
    if (d.norm() > 0) pieces_.push_back({a, 0, std::atan2(d.y(), d.x()), 0, d.norm()});
  }

  std::vector<Piece> pieces_;
  double length_ = 0;
};

// The B-pillar's dimensions (mm, degrees), documented in shapes.h.
constexpr double kPillarLength = 1200, kSpineRadius = 3000, kFlange = 30;
constexpr double kRightDraftDeg = 15, kLeftDraftDeg = 25, kFootFillet = 10, kTopFillet = 12;

// The section at u = t/length + 1/2 ∈ [0, 1] in (lateral y, up) coordinates, right to left.
FilletedPolyline pillar_section(double u) {
  const double top_half = (60 + 50 * (3 * u * u - 2 * u * u * u)) / 2;
  const double height = 42 + 36 * (1 - std::cos(kPi * u)) / 2;
  const double right_foot = top_half + height * std::tan(kRightDraftDeg * kPi / 180);
  const double left_foot = top_half + height * std::tan(kLeftDraftDeg * kPi / 180);
  return FilletedPolyline({{right_foot + kFlange, 0},
                           {right_foot, 0},
                           {top_half, height},
                           {-top_half, height},
                           {-left_foot, 0},
                           {-left_foot - kFlange, 0}},
                          {kFootFillet, kTopFillet, kTopFillet, kFootFillet});
}

// Strips along the spine and the points per row, for point spacing h.
struct PillarGrid {
  int strips = 0;
  std::vector<FilletedPolyline> sections;
  std::vector<int> row_segments;  // before the odd rows' offset adds one
  long long triangles = 0;
};

PillarGrid pillar_grid(double h) {
  PillarGrid g;
  g.strips = segments(kPillarLength, kRowRatio * h);
  for (int k = 0; k <= g.strips; ++k) {
    g.sections.push_back(pillar_section(static_cast<double>(k) / g.strips));
    g.row_segments.push_back(std::max(2, segments(g.sections.back().length(), h)));
  }
  for (int k = 0; k < g.strips; ++k)
    g.triangles +=
        g.row_segments[static_cast<size_t>(k)] + g.row_segments[static_cast<size_t>(k) + 1] + 1;  // one row offset
  return g;
}

Mesh bpillar(int target_triangles) {
  // Near-equilateral triangles of edge h cover √3/4·h² each. The count is a step function of h
  // (rounded row and point counts), so correct h by the count it gives and keep the best grid;
  // a few rounds bring it within 0.2 %.
  double mean_section = 0;
  for (int k = 0; k <= 16; ++k) mean_section += pillar_section(k / 16.0).length() / 17;
  double h = std::sqrt(4 * kPillarLength * mean_section / (std::numbers::sqrt3 * target_triangles));
  const auto miss = [target_triangles](const PillarGrid& g) { return std::abs(g.triangles - target_triangles); };
  PillarGrid trial = pillar_grid(h), grid = trial;
  for (int round = 0; round < 8 && miss(grid) > 0.002 * target_triangles; ++round) {
    h *= std::sqrt(static_cast<double>(trial.triangles) / target_triangles);
    trial = pillar_grid(h);
    if (miss(trial) < miss(grid)) grid = trial;
  }

  // Row k lies in the plane through the spine point at arc length t; along a row (right to left,
  // −y on the top) × along the spine (+t) is up, the outside of the hat.
  StripMesher mesher;
  StripMesher::Row previous;
  for (int k = 0; k <= grid.strips; ++k) {
    const double angle = (static_cast<double>(k) / grid.strips - 0.5) * kPillarLength / kSpineRadius;
    const Vector3d spine(kSpineRadius * std::sin(angle), 0, kSpineRadius * (std::cos(angle) - 1));
    const Vector3d up(std::sin(angle), 0, std::cos(angle)), lateral(0, 1, 0);
    const FilletedPolyline& section = grid.sections[static_cast<size_t>(k)];
    std::vector<Vector3d> points;
    for (const double p : row_params(grid.row_segments[static_cast<size_t>(k)], k % 2 == 1)) {
      const Vector2d q = section.at(p * section.length());
      points.push_back(spine + q.x() * lateral + q.y() * up);
    }
    StripMesher::Row row = mesher.add_row(points);
    if (k > 0) mesher.join(previous, row);
    previous = std::move(row);
  }
  return mesher.finish();
}

// ---- hat and rib-lip: sections extruded along x ----

// A chain of pieces in the (y, z) plane, each parametrised by arc length; the joints between
// pieces are vertices of every row (sharp corners stay sharp, fillet tangent points are kept).
// A closed section's last piece ends where its first begins.
struct Section {
  std::vector<std::function<Vector2d(double)>> at;  // piece i at arc length s ∈ [0, length[i]]
  std::vector<double> length;
  bool closed = false;

  void add_line(const Vector2d& a, const Vector2d& b) {
    at.push_back([a, b, n = (b - a).norm()](double s) -> Vector2d { return a + (b - a) * (s / n); });
    length.push_back((b - a).norm());
  }
  void add_polyline(const FilletedPolyline& line) {
    double start = 0;
    for (const double l : line.piece_lengths()) {
      if (l > 1e-6) {  // a fillet that exactly uses up its straight piece leaves nothing of it
        at.push_back([line, start](double s) { return line.at(start + s); });
        length.push_back(l);
      }
      start += l;
    }
  }
};

// One row across a section: its points, and where piece i's first point sits among them.
struct SectionRow {
  std::vector<Vector2d> points;
  std::vector<size_t> piece_start;
  std::vector<std::vector<double>> piece_params;  // the parameters in [0, 1] of each piece's points
};

// Each piece gets an even spacing of about h, at least two segments when it is over 1.2·h long
// (a coarse fillet keeps a vertex in its middle); an offset row shifts a piece's points by half a
// spacing, except on pieces of one or two segments, whose offset would leave edges of a quarter
// of the piece or less.
SectionRow sample_section(const Section& section, double h, bool offset) {
  SectionRow row;
  for (size_t i = 0; i < section.length.size(); ++i) {
    const int n = std::max(segments(section.length[i], h), section.length[i] > 1.2 * h ? 2 : 1);
    const std::vector<double> params = row_params(n, offset && n >= 3);
    row.piece_start.push_back(i == 0 ? 0 : row.points.size() - 1);
    row.piece_params.push_back(params);
    for (size_t k = i == 0 ? 0 : 1; k < params.size(); ++k)
      row.points.push_back(section.at[i](params[k] * section.length[i]));
  }
  if (section.closed) row.points.pop_back();  // the first point again
  return row;
}

// The vertex indices of piece i's points (a closed section's last piece ends on the row's first).
StripMesher::Row piece_indices(const StripMesher::Row& row, const SectionRow& sampled, size_t i) {
  StripMesher::Row r;
  const size_t count = sampled.piece_params[i].size();
  for (size_t k = 0; k < count; ++k) r.push_back(row[(sampled.piece_start[i] + k) % row.size()]);
  return r;
}

// A section extruded along x over [x0, x1] in rows √3/2·h apart (odd rows offset), point (y, z)
// of the section at (x, y, z). Counter-clockwise seen from the side of (along the section) × (+x).
struct Extrusion {
  StripMesher::Row first, last;
  SectionRow first_sampled, last_sampled;
};

Extrusion extrude(StripMesher& mesher, const Section& section, double x0, double x1, double h) {
  const int strips = segments(x1 - x0, kRowRatio * h);
  Extrusion e;
  StripMesher::Row previous;
  for (int k = 0; k <= strips; ++k) {
    const double x = x0 + (x1 - x0) * k / strips;
    const SectionRow sampled = sample_section(section, h, k % 2 == 1);
    std::vector<Vector3d> points;
    for (const Vector2d& q : sampled.points) points.emplace_back(x, q.x(), q.y());
    StripMesher::Row row = mesher.add_row(points);
    if (k > 0) {
      if (section.closed) {
        mesher.join_closed(previous, row);
      } else {
        mesher.join(previous, row);
      }
    }
    if (k == 0) {
      e.first = row;
      e.first_sampled = sampled;
    }
    if (k == strips) {
      e.last = row;
      e.last_sampled = sampled;
    }
    previous = std::move(row);
  }
  return e;
}

StripMesher::Row reversed(StripMesher::Row r) {
  std::reverse(r.begin(), r.end());
  return r;
}

// Meshes a planar four-sided cap between the index rows a and b, which have as many points, the
// i-th of each opposite the other, through intermediate rows at fractions w[k] (ascending, in
// (0, 1)) of the way from a to b: their inner points interpolate a's and b's; their first and
// last points are the vertices first[k] and last[k] where those exist (-1: a new point).
// Counter-clockwise seen from the side of (along a) × (from a to b), the other side with flip.
void cap(StripMesher& mesher, const StripMesher::Row& a, const StripMesher::Row& b, const std::vector<double>& w,
         const std::vector<Index>& first, const std::vector<Index>& last, bool flip) {
  assert(a.size() == b.size());
  std::vector<StripMesher::Row> rows = {a};
  for (size_t k = 0; k < w.size(); ++k) {
    std::vector<Vector3d> points;
    for (size_t i = 0; i < a.size(); ++i) points.push_back((1 - w[k]) * mesher.point(a[i]) + w[k] * mesher.point(b[i]));
    // New vertices only for the points that do not exist yet.
    const bool new_first = first[k] < 0, new_last = last[k] < 0;
    std::vector<Vector3d> fresh(points.begin() + (new_first ? 0 : 1), points.end() - (new_last ? 0 : 1));
    StripMesher::Row row = mesher.add_row(fresh);
    if (!new_first) row.insert(row.begin(), first[k]);
    if (!new_last) row.push_back(last[k]);
    rows.push_back(std::move(row));
  }
  rows.push_back(b);
  for (size_t k = 0; k + 1 < rows.size(); ++k) {
    if (flip) {
      mesher.join(rows[k + 1], rows[k]);
    } else {
      mesher.join(rows[k], rows[k + 1]);
    }
  }
}

// The inner parameters of a row_params list (its end points left out).
std::vector<double> inner(const std::vector<double>& params) { return {params.begin() + 1, params.end() - 1}; }

void append(Mesh& to, const Mesh& from) {
  const Index v0 = to.num_vertices(), f0 = to.num_faces();
  to.vertices.conservativeResize(v0 + from.num_vertices(), 3);
  to.vertices.bottomRows(from.num_vertices()) = from.vertices;
  to.faces.conservativeResize(f0 + from.num_faces(), 3);
  to.faces.bottomRows(from.num_faces()) = (from.faces.array() + v0).matrix();
}

// The hat's dimensions (mm), documented in shapes.h.
constexpr double kHatLength = 400, kHatTop = 80, kHatFlange = 40, kHatWallHeight = 60;

double hat_wall_height(const ShapeOptions& o) { return o.wall_height_mm.value_or(kHatWallHeight); }

// The length of the straight pieces the fillets' tangents leave on the shortest of flange, wall
// and half the top, mm (< 0: they do not fit).
double hat_fillet_room(const ShapeOptions& o) {
  const double draft = o.draft_deg * kPi / 180, turn = kPi / 2 - draft;
  const double tangent = o.fillet_radius_mm * std::tan(turn / 2);
  const double wall = hat_wall_height(o) / std::cos(draft);
  return std::min({kHatFlange - tangent, wall / 2 - tangent, kHatTop / 2 - tangent});
}

Mesh hat(const ShapeOptions& o) {
  const double height = hat_wall_height(o), r = o.fillet_radius_mm;
  const double top_half = kHatTop / 2, foot = top_half + height * std::tan(o.draft_deg * kPi / 180);
  // From +y to −y: along the section (−y on the top) × (+x) is up, the outside of the hat.
  const FilletedPolyline line(
      {{foot + kHatFlange, 0}, {foot, 0}, {top_half, height}, {-top_half, height}, {-foot, 0}, {-foot - kHatFlange, 0}},
      {r, r, r, r});
  Section section;
  section.add_polyline(line);
  StripMesher mesher;
  extrude(mesher, section, -kHatLength / 2, kHatLength / 2, o.edge_length_mm);
  return mesher.finish();
}

// The rib-lip's dimensions (mm), documented in shapes.h.
constexpr double kPlateX = 300, kPlateY = 200, kRibHalfLength = 120, kRibThickness = 2, kRibHeight = 40;
constexpr double kLipHalfLength = 100, kLipY0 = 10, kLipY1 = 70, kLipThickness = 2;

Mesh rib_lip(const ShapeOptions& o) {
  const double h = o.edge_length_mm;
  Mesh mesh = grid_surface(segments(kPlateX, h), segments(kPlateY, kRowRatio * h),
                           [](double u, double v) { return Vector3d((u - 0.5) * kPlateX, (v - 0.5) * kPlateY, 0); });

  {  // The rib: wall +y (up), top (towards −y), wall −y (down), open at the bottom.
    const double height = o.wall_height_mm.value_or(kRibHeight), t = kRibThickness / 2;
    Section section;
    section.add_line({t, 0}, {t, height});
    section.add_line({t, height}, {-t, height});
    section.add_line({-t, height}, {-t, 0});
    StripMesher mesher;
    const Extrusion e = extrude(mesher, section, -kRibHalfLength, kRibHalfLength, h);
    // End caps: from the +y wall (bottom to top) to the −y wall, through columns at the top's
    // inner points; (+z) × (−y) is +x, outward at the last row.
    for (const bool at_end : {false, true}) {
      const StripMesher::Row& row = at_end ? e.last : e.first;
      const SectionRow& sampled = at_end ? e.last_sampled : e.first_sampled;
      const StripMesher::Row top = piece_indices(row, sampled, 1);
      const std::vector<double> w = inner(sampled.piece_params[1]);
      cap(mesher, piece_indices(row, sampled, 0), reversed(piece_indices(row, sampled, 2)), w,
          std::vector<Index>(w.size(), -1), {top.begin() + 1, top.end() - 1}, !at_end);
    }
    append(mesh, mesher.finish());
  }

  {  // The lip, a closed slab: top (towards −y), side y0 (down), underside (towards +y), side y1 (up).
    const double z0 = o.lip_height_mm, z1 = z0 + kLipThickness;
    Section section;
    section.closed = true;
    section.add_line({kLipY1, z1}, {kLipY0, z1});
    section.add_line({kLipY0, z1}, {kLipY0, z0});
    section.add_line({kLipY0, z0}, {kLipY1, z0});
    section.add_line({kLipY1, z0}, {kLipY1, z1});
    StripMesher mesher;
    const Extrusion e = extrude(mesher, section, -kLipHalfLength, kLipHalfLength, h);
    // End caps: from the top (from y1 to y0) to the underside, through rows at the sides' inner
    // points; (−y) × (−z) is +x, outward at the last row.
    for (const bool at_end : {false, true}) {
      const StripMesher::Row& row = at_end ? e.last : e.first;
      const SectionRow& sampled = at_end ? e.last_sampled : e.first_sampled;
      const StripMesher::Row side0 = piece_indices(row, sampled, 1), side1 = reversed(piece_indices(row, sampled, 3));
      cap(mesher, piece_indices(row, sampled, 0), reversed(piece_indices(row, sampled, 2)),
          inner(sampled.piece_params[1]), {side1.begin() + 1, side1.end() - 1}, {side0.begin() + 1, side0.end() - 1},
          !at_end);
    }
    append(mesh, mesher.finish());
  }
  return mesh;
}

template <typename T>
bool fail(std::string* error, const char* field, const char* why, T got) {
  if (error) {
    std::ostringstream s;
    s << field << " must be " << why << ", got " << got;
    *error = s.str();
  }
  return false;
}

}  // namespace

std::optional<Shape> parse_shape(std::string_view name) {
  for (const auto& [shape, n] : kNames)
    if (n == name) return shape;
  return std::nullopt;
}

std::string_view shape_name(Shape shape) {
  for (const auto& [s, n] : kNames)
    if (s == shape) return n;
  return {};
}

std::vector<std::string_view> shape_names() {
  std::vector<std::string_view> names;
  names.reserve(std::size(kNames));
  for (const auto& entry : kNames) names.push_back(entry.second);
  return names;
}

bool ShapeOptions::validate(std::string* error) const {
  // The bounds keep meshes within memory (about 10 M triangles at most) and non-trivial.
  if (!(std::isfinite(edge_length_mm) && edge_length_mm >= 0.1 && edge_length_mm <= 50))
    return fail(error, "edge_length_mm", "finite and within [0.1, 50] mm", edge_length_mm);
  if (!(std::isfinite(target_mm) && target_mm > 0)) return fail(error, "target_mm", "> 0 and finite", target_mm);
  if (bpillar_triangles < 1000 || bpillar_triangles > 10'000'000)
    return fail(error, "bpillar_triangles", "within [1000, 10000000]", bpillar_triangles);
  if (wall_height_mm && !(std::isfinite(*wall_height_mm) && *wall_height_mm > 0 && *wall_height_mm <= 500))
    return fail(error, "wall_height_mm", "finite and within (0, 500] mm", *wall_height_mm);
  if (!(std::isfinite(draft_deg) && draft_deg >= 0 && draft_deg <= 45))
    return fail(error, "draft_deg", "finite and within [0, 45] degrees", draft_deg);
  if (!(std::isfinite(fillet_radius_mm) && fillet_radius_mm > 0))
    return fail(error, "fillet_radius_mm", "> 0 and finite", fillet_radius_mm);
  if (!(std::isfinite(lip_height_mm) && lip_height_mm >= 1 && lip_height_mm <= 500))
    return fail(error, "lip_height_mm", "finite and within [1, 500] mm", lip_height_mm);
  if (error) error->clear();
  return true;
}

bool ShapeOptions::validate(Shape shape, std::string* error) const {
  if (!validate(error)) return false;
  if (shape == Shape::kHat && hat_fillet_room(*this) <= 0) {
    // The largest radius that still leaves straight pieces, at this height and draft.
    ShapeOptions unit = *this;
    unit.fillet_radius_mm = 1;
    const double tangent_per_mm = std::tan((kPi / 2 - draft_deg * kPi / 180) / 2);
    const double limit = (hat_fillet_room(unit) + tangent_per_mm) / tangent_per_mm;
    std::ostringstream why;
    why << "< " << limit << " mm for the hat's fillets to fit its flanges, walls and top";
    return fail(error, "fillet_radius_mm", why.str().c_str(), fillet_radius_mm);
  }
  return true;
}

Mesh generate_shape(Shape shape, const ShapeOptions& options) {
  const double h = options.edge_length_mm;
  switch (shape) {
    case Shape::kPlane:
      return plane(h);
    case Shape::kCylinder:
      return cylinder(h);
    case Shape::kSphere:
      return sphere_cap(h);
    case Shape::kSaddle:
      return saddle(h);
    case Shape::kInteriorCylinder: {
      Mesh mesh = cylinder(h);
      flip_orientation(mesh);
      return mesh;
    }
    case Shape::kInteriorSphere: {
      Mesh mesh = sphere_cap(h);
      flip_orientation(mesh);
      return mesh;
    }
    case Shape::kHill:
      return hill(h, options.target_mm);
    case Shape::kBpillar:
      return bpillar(options.bpillar_triangles);
    case Shape::kHat:
      return hat(options);
    case Shape::kRibLip:
      return rib_lip(options);
  }
  return {};
}

}  // namespace sprayplan
