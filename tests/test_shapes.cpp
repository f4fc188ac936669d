#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <unordered_map>
#include <vector>

#include "sprayplan/mesh.h"
#include "sprayplan/shapes.h"

namespace sprayplan {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr Shape kAllShapes[] = {
    Shape::kPlane,          Shape::kCylinder, Shape::kSphere,  Shape::kSaddle, Shape::kInteriorCylinder,
    Shape::kInteriorSphere, Shape::kHill,     Shape::kBpillar, Shape::kHat,    Shape::kRibLip};

// The hat's section length (shapes.h), from its sharp-corner dimensions: each fillet of radius r
// turning by τ replaces 2·r·tan(τ/2) of straight line by an arc r·τ.
double hat_section_mm(double height, double draft_deg, double r) {
  const double draft = draft_deg * kPi / 180, turn = kPi / 2 - draft;
  return 40 + 40 + 80 + 2 * height / std::cos(draft) + 4 * (r * turn - 2 * r * std::tan(turn / 2));
}

// Plate, rib (walls, top, two ends; no bottom) and lip (a closed 2 mm slab), shapes.h.
double rib_lip_area_mm2(double rib_height) {
  return 300.0 * 200.0 + (2 * 240 * rib_height + 240 * 2 + 2 * 2 * rib_height) +
         (2 * 200 * 60 + 2 * 200 * 2 + 2 * 60 * 2);
}

// Area of z = (x² − y²)/300 over [-100, 100]²: the inner integral over y in closed form, the outer
// one by Simpson's rule.
double saddle_area_mm2() {
  const double a = 2.0 / 300;
  const auto strip = [a](double x) {
    const double c2 = 1 + a * a * x * x, c = std::sqrt(c2), y = 100;
    return 2 * (0.5 * y * std::sqrt(c2 + a * a * y * y) + c2 / (2 * a) * std::asinh(a * y / c));
  };
  const int n = 2000;
  const double dx = 200.0 / n;
  double sum = strip(-100) + strip(100);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4 : 2) * strip(-100 + i * dx);
  return sum * dx / 3;
}

double expected_area_mm2(Shape shape) {
  switch (shape) {
    case Shape::kPlane:
    case Shape::kHill:
      return 200.0 * 200.0;
    case Shape::kCylinder:
    case Shape::kInteriorCylinder:
      return 100.0 * (2 * kPi / 3) * 200.0;
    case Shape::kSphere:
    case Shape::kInteriorSphere:
      return 2 * kPi * 100.0 * 100.0 * (1 - std::cos(kPi / 3));
    case Shape::kSaddle:
      return saddle_area_mm2();
    case Shape::kBpillar:
      return 0.32e6;  // the paper's part, which the bpillar imitates
    case Shape::kHat:
      return 400 * hat_section_mm(60, 5, 6);
    case Shape::kRibLip:
      return rib_lip_area_mm2(40);
  }
  return 0;
}

// The coated side's unit normal of the exact surface near p (bpillar, hat, rib-lip: none, zero;
// their tests check the normals themselves).
Eigen::Vector3d expected_normal(Shape shape, const Eigen::Vector3d& p) {
  switch (shape) {
    case Shape::kPlane:
    case Shape::kHill:
      return Eigen::Vector3d::UnitZ();
    case Shape::kCylinder:
      return Eigen::Vector3d(p.x(), 0, p.z()).normalized();
    case Shape::kInteriorCylinder:
      return -Eigen::Vector3d(p.x(), 0, p.z()).normalized();
    case Shape::kSphere:
      return p.normalized();
    case Shape::kInteriorSphere:
      return -p.normalized();
    case Shape::kSaddle:
      return Eigen::Vector3d(-2 * p.x() / 300, 2 * p.y() / 300, 1).normalized();
    case Shape::kBpillar:
    case Shape::kHat:
    case Shape::kRibLip:
      break;
  }
  return Eigen::Vector3d::Zero();
}

struct EdgeStats {
  double min_mm = kInf, max_mm = 0, mean_mm = 0;
};

EdgeStats edge_stats(const Mesh& mesh, const MeshTopology& topo) {
  EdgeStats s;
  int count = 0;
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    for (Index k = topo.vertex_offsets[v]; k < topo.vertex_offsets[v + 1]; ++k) {
      const Index w = topo.vertex_neighbors[k];
      if (w < v) continue;
      const double len = (mesh.vertices.row(v) - mesh.vertices.row(w)).norm();
      s.min_mm = std::min(s.min_mm, len);
      s.max_mm = std::max(s.max_mm, len);
      s.mean_mm += len;
      ++count;
    }
  }
  s.mean_mm /= std::max(count, 1);
  return s;
}

double min_angle_deg(const Mesh& mesh) {
  double min_angle = 180;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e1 = mesh.corner(f, (k + 1) % 3) - mesh.corner(f, k);
      const Eigen::Vector3d e2 = mesh.corner(f, (k + 2) % 3) - mesh.corner(f, k);
      min_angle = std::min(min_angle, std::atan2(e1.cross(e2).norm(), e1.dot(e2)) * 180 / kPi);
    }
  }
  return min_angle;
}

// Pairs of vertices closer than 1e-6 mm, found through a hash of 1e-3 mm cells.
int duplicate_vertices(const Mesh& mesh) {
  const auto cell = [](double c) { return static_cast<std::int64_t>(std::floor(c * 1e3)); };
  const auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return static_cast<std::uint64_t>(x * 73856093) ^ static_cast<std::uint64_t>(y * 19349663) ^
           static_cast<std::uint64_t>(z * 83492791);
  };
  std::unordered_multimap<std::uint64_t, Index> grid;
  for (Index v = 0; v < mesh.num_vertices(); ++v)
    grid.emplace(key(cell(mesh.vertices(v, 0)), cell(mesh.vertices(v, 1)), cell(mesh.vertices(v, 2))), v);
  int duplicates = 0;
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    const std::int64_t cx = cell(mesh.vertices(v, 0)), cy = cell(mesh.vertices(v, 1)), cz = cell(mesh.vertices(v, 2));
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto range = grid.equal_range(key(cx + dx, cy + dy, cz + dz));
          for (auto it = range.first; it != range.second; ++it)
            if (it->second > v && (mesh.vertices.row(v) - mesh.vertices.row(it->second)).norm() < 1e-6) ++duplicates;
        }
  }
  return duplicates;
}

// Faces reachable from face `start` across shared edges (marked in *seen when given).
Index connected_faces(const MeshTopology& topo, Index start = 0, std::vector<char>* seen_out = nullptr) {
  std::vector<char> own;
  std::vector<char>& seen = seen_out ? *seen_out : own;
  seen.resize(static_cast<size_t>(topo.face_neighbors.rows()), 0);
  std::vector<Index> stack = {start};
  seen[static_cast<size_t>(start)] = 1;
  Index count = 0;
  while (!stack.empty()) {
    const Index f = stack.back();
    stack.pop_back();
    ++count;
    for (int k = 0; k < 3; ++k) {
      const Index g = topo.face_neighbors(f, k);
      if (g >= 0 && !seen[static_cast<size_t>(g)]) {
        seen[static_cast<size_t>(g)] = 1;
        stack.push_back(g);
      }
    }
  }
  return count;
}

TEST(ShapeNames, RoundTripAndRejectUnknown) {
  const std::vector<std::string_view> names = shape_names();
  ASSERT_EQ(names.size(), std::size(kAllShapes));
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(shape_name(kAllShapes[i]), names[i]);
    EXPECT_EQ(parse_shape(names[i]), kAllShapes[i]);
  }
  EXPECT_EQ(parse_shape("interior-cylinder"), Shape::kInteriorCylinder);
  EXPECT_EQ(parse_shape("bpillar"), Shape::kBpillar);
  EXPECT_FALSE(parse_shape("Plane"));
  EXPECT_FALSE(parse_shape("interior_sphere"));
  EXPECT_FALSE(parse_shape(""));
  EXPECT_FALSE(parse_shape("cube"));
}

TEST(ShapeOptions, DefaultsAreValidAndBadFieldsAreNamed) {
  std::string error = "stale";
  EXPECT_TRUE(ShapeOptions{}.validate(&error));
  EXPECT_TRUE(error.empty());
  EXPECT_TRUE(ShapeOptions{}.validate(nullptr));

  const auto rejects = [](ShapeOptions o, const std::string& field) {
    std::string message;
    EXPECT_FALSE(o.validate(&message));
    EXPECT_FALSE(o.validate(nullptr));
    EXPECT_EQ(message.rfind(field + " must be", 0), 0u) << message;
  };
  for (const double bad : {-1.0, 0.0, 0.05, 51.0, kNaN, kInf}) {
    ShapeOptions o;
    o.edge_length_mm = bad;
    rejects(o, "edge_length_mm");
  }
  for (const double bad : {-1.0, 0.0, kNaN, kInf}) {
    ShapeOptions o;
    o.target_mm = bad;
    rejects(o, "target_mm");
  }
  for (const int bad : {-5, 0, 999, 10'000'001}) {
    ShapeOptions o;
    o.bpillar_triangles = bad;
    rejects(o, "bpillar_triangles");
  }
  ShapeOptions o;
  o.edge_length_mm = -1;
  std::string message;
  o.validate(&message);
  EXPECT_NE(message.find("got -1"), std::string::npos) << message;
}

class EveryShape : public testing::TestWithParam<Shape> {};

TEST_P(EveryShape, IsOneCleanOrientedOpenSurface) {
  const Shape shape = GetParam();
  if (shape == Shape::kRibLip) GTEST_SKIP() << "three components, see RibLip tests";
  const Mesh mesh = generate_shape(shape);
  ASSERT_GT(mesh.num_faces(), 1000);
  const MeshTopology topo = build_topology(mesh);

  EXPECT_EQ(topo.non_manifold_edges, 0);
  EXPECT_EQ(topo.inconsistently_oriented_edges, 0);
  ASSERT_EQ(topo.boundary_loops.size(), 1u);
  EXPECT_EQ(topo.boundary_loops[0].size(), topo.boundary_edges.size());
  EXPECT_EQ(connected_faces(topo), mesh.num_faces());
  // A manifold disc: V − E + F = 1, with E = (3F + boundary edges) / 2.
  const Index edges = (3 * mesh.num_faces() + static_cast<Index>(topo.boundary_edges.size())) / 2;
  EXPECT_EQ(mesh.num_vertices() - edges + mesh.num_faces(), 1);
  EXPECT_EQ(duplicate_vertices(mesh), 0);
  for (Index v = 0; v < mesh.num_vertices(); ++v)
    ASSERT_GT(topo.vertex_offsets[v + 1], topo.vertex_offsets[v]) << "vertex " << v << " is in no face";

  // Well shaped: no slivers. A half-offset row end gives 30°; where the saddle's x and y lines
  // meet at 108° (its corners) it gives 25°.
  EXPECT_GT(min_angle_deg(mesh), 24.0);
  EXPECT_GT(face_areas(mesh).minCoeff(), 0.0);
  EXPECT_EQ(mesh.has_target(), shape == Shape::kHill);
}

TEST_P(EveryShape, AreaMatchesTheExactSurface) {
  const Shape shape = GetParam();
  const double area = surface_area(generate_shape(shape));
  // The hat's fillet arcs are polygons of about 2.5 mm chords (0.06 % short); rib-lip is planar.
  const double tolerance = shape == Shape::kBpillar  ? 0.03
                           : shape == Shape::kHat    ? 0.002
                           : shape == Shape::kRibLip ? 1e-9
                                                     : 0.01;
  EXPECT_NEAR(area / expected_area_mm2(shape), 1.0, tolerance) << shape_name(shape) << ": " << area << " mm²";
  RecordProperty("area_mm2", std::to_string(area));
}

TEST_P(EveryShape, NormalsPointToTheCoatedSide) {
  const Shape shape = GetParam();
  const Mesh mesh = generate_shape(shape);
  const Points normals = face_normals(mesh);
  double worst = 1;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d centroid = (mesh.corner(f, 0) + mesh.corner(f, 1) + mesh.corner(f, 2)) / 3;
    const Eigen::Vector3d n = normals.row(f).transpose();
    if (shape == Shape::kHat) {
      // Every face leans up (walls: by the 5° draft), and a wall's normal points away from the
      // hat's inside, y = 0.
      if (n.z() < 0.5) {
        ASSERT_GT(n.y() * centroid.y(), 0) << "face " << f;
      }
      worst = std::min(worst, n.z() / std::sin(5 * kPi / 180));
      continue;
    }
    if (shape == Shape::kRibLip) {
      // Axis-aligned, and pointing away from the box the face belongs to (rib, lip), or up
      // (the plate, z = 0).
      ASSERT_NEAR(n.cwiseAbs().maxCoeff(), 1.0, 1e-12) << "face " << f;
      const bool on_plate = std::abs(centroid.z()) < 1e-12;
      const Eigen::Vector3d centre = centroid.y() < 5 ? Eigen::Vector3d(0, 0, 20) : Eigen::Vector3d(0, 40, 26);
      worst = std::min(worst, on_plate ? n.z() : n.dot(centroid - centre) > 0 ? 1.0 : -1.0);
      continue;
    }
    // The bpillar's every face, walls included (drafts of 15° and more), faces up.
    worst = std::min(worst, shape == Shape::kBpillar ? n.z() : n.dot(expected_normal(shape, centroid)));
  }
  EXPECT_GT(worst, shape == Shape::kBpillar ? 0.2 : shape == Shape::kHat ? 1 - 1e-9 : 0.999) << shape_name(shape);
}

TEST_P(EveryShape, EdgesAreAboutTheRequestedLength) {
  const Shape shape = GetParam();
  if (shape == Shape::kBpillar) GTEST_SKIP() << "sized by triangle count, see Bpillar tests";
  for (const double h : {2.5, 6.0}) {
    ShapeOptions options;
    options.edge_length_mm = h;
    const Mesh mesh = generate_shape(shape, options);
    const EdgeStats e = edge_stats(mesh, build_topology(mesh));
    EXPECT_LE(e.max_mm, 1.6 * h) << shape_name(shape);
    EXPECT_NEAR(e.mean_mm / h, 1.0, 0.1) << shape_name(shape);
    // rib-lip's 2 mm thick faces take one edge across, shorter than a long edge.
    EXPECT_GE(e.min_mm, shape == Shape::kRibLip ? std::min(0.4 * h, 2.0) : 0.4 * h) << shape_name(shape);
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, EveryShape, testing::ValuesIn(kAllShapes),
                         [](const testing::TestParamInfo<Shape>& param_info) {
                           std::string name(shape_name(param_info.param));
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST(Shapes, PlacementAndExtent) {
  const auto box = [](Shape s) { return bounding_box(generate_shape(s)); };
  const double eps = 1e-9;
  const Eigen::AlignedBox3d plane = box(Shape::kPlane);
  EXPECT_TRUE(plane.min().isApprox(Eigen::Vector3d(-100, -100, 0), eps));
  EXPECT_TRUE(plane.max().isApprox(Eigen::Vector3d(100, 100, 0), eps));

  const Eigen::AlignedBox3d cyl = box(Shape::kCylinder);  // apex line z = 100, arc ends at ±60°
  EXPECT_NEAR(cyl.min().x(), -100 * std::sin(kPi / 3), 1e-9);
  EXPECT_NEAR(cyl.max().x(), 100 * std::sin(kPi / 3), 1e-9);
  EXPECT_NEAR(cyl.min().y(), -100, 1e-9);
  EXPECT_NEAR(cyl.max().y(), 100, 1e-9);
  EXPECT_NEAR(cyl.min().z(), 50, 1e-9);
  EXPECT_NEAR(cyl.max().z(), 100, 0.01);

  const Mesh sphere = generate_shape(Shape::kSphere);
  for (Index v = 0; v < sphere.num_vertices(); ++v) ASSERT_NEAR(sphere.vertices.row(v).norm(), 100, 1e-9);
  EXPECT_NEAR(bounding_box(sphere).min().z(), 50, 1e-9);
  EXPECT_NEAR(bounding_box(sphere).max().z(), 100, 1e-12);

  const Mesh saddle = generate_shape(Shape::kSaddle);
  for (Index v = 0; v < saddle.num_vertices(); ++v) {
    const Eigen::Vector3d p = saddle.vertices.row(v).transpose();
    ASSERT_NEAR(p.z(), (p.x() * p.x() - p.y() * p.y()) / 300, 1e-9);
  }
  EXPECT_TRUE(bounding_box(saddle).min().head<2>().isApprox(Eigen::Vector2d(-100, -100), eps));
  EXPECT_TRUE(bounding_box(saddle).max().head<2>().isApprox(Eigen::Vector2d(100, 100), eps));
}

TEST(Shapes, InteriorVariantsAreTheSameSurfaceReversed) {
  for (const auto& [outer, inner] :
       {std::pair{Shape::kCylinder, Shape::kInteriorCylinder}, std::pair{Shape::kSphere, Shape::kInteriorSphere}}) {
    Mesh a = generate_shape(outer);
    const Mesh b = generate_shape(inner);
    EXPECT_EQ(a.vertices, b.vertices);
    flip_orientation(a);
    EXPECT_EQ(a.faces, b.faces);
  }
}

TEST(Shapes, HillTargetIsACosineHill) {
  ShapeOptions options;
  options.target_mm = 2.0;
  const Mesh mesh = generate_shape(Shape::kHill, options);
  ASSERT_TRUE(mesh.has_target());
  EXPECT_EQ(mesh.vertices, generate_shape(Shape::kPlane, options).vertices);
  int inside = 0;
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    const double r = std::hypot(mesh.vertices(v, 0), mesh.vertices(v, 1)), s = mesh.vertex_target_mm[v];
    if (r >= 60) {
      ASSERT_EQ(s, 2.0) << "r = " << r;
    } else {
      ++inside;
      ASSERT_GT(s, 2.0 - 1e-12);
      ASSERT_LE(s, 3.0);
      if (r < 1e-9) {
        EXPECT_DOUBLE_EQ(s, 3.0);  // 1.5·T at the centre
      }
      if (std::abs(r - 30) < 0.5) {
        ASSERT_NEAR(s, 2.5, 0.02);  // T·(1 + 0.25) halfway
      }
      if (r > 59) {
        ASSERT_NEAR(s, 2.0, 1e-3);  // continuous at the rim
      }
    }
  }
  EXPECT_NEAR(inside, kPi * 60 * 60 / (40000.0 / mesh.num_vertices()), 0.05 * inside);
  EXPECT_GE(mesh.vertex_target_mm.maxCoeff(), 3.0 - 1e-12);
}

TEST(Bpillar, CountAreaAndSize) {
  const Mesh mesh = generate_shape(Shape::kBpillar);
  const double area = surface_area(mesh);
  std::cout << "bpillar: " << mesh.num_faces() << " triangles, " << mesh.num_vertices() << " vertices, " << area / 1e6
            << " m²\n";
  EXPECT_NEAR(mesh.num_faces(), 48000, 480);
  EXPECT_NEAR(area, 0.32e6, 0.01e6);
  const Eigen::Vector3d extent = bounding_box(mesh).sizes();
  EXPECT_NEAR(extent.x(), 1200, 20);  // the bow shortens the chord a little
  EXPECT_GT(extent.y(), 200);
  EXPECT_LT(extent.y(), 260);
  EXPECT_GT(extent.z(), 100);
  EXPECT_LT(extent.z(), 160);

  const EdgeStats e = edge_stats(mesh, build_topology(mesh));
  EXPECT_LE(e.max_mm, 1.6 * e.mean_mm);
  EXPECT_NEAR(e.mean_mm, 3.9, 0.4);  // equilateral triangles of 0.32 m² / 48,000
}

TEST(Bpillar, FollowsTheRequestedCountAndIsDeterministic) {
  for (const int n : {2000, 12000, 150000}) {
    ShapeOptions options;
    options.bpillar_triangles = n;
    const Mesh mesh = generate_shape(Shape::kBpillar, options);
    EXPECT_NEAR(mesh.num_faces(), n, 0.01 * n);
    EXPECT_NEAR(surface_area(mesh), 0.32e6, 0.012e6) << n;  // the surface, not the mesh, sets it
    EXPECT_EQ(build_topology(mesh).boundary_loops.size(), 1u);
  }
  const Mesh a = generate_shape(Shape::kBpillar), b = generate_shape(Shape::kBpillar);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.faces, b.faces);
}

}  // namespace
}  // namespace sprayplan

namespace sprayplan {
namespace {

// The bend radius of the hat's section at each vertex, measured from the mesh: every row of the
// extrusion lies at one x, and a vertex's row neighbours are its mesh neighbours at the same x;
// the radius is the mean of the two edges over the angle the section turns by there.
struct Bends {
  double min_radius_mm = kInf;
  double max_total_turn_deg = 0, min_total_turn_deg = kInf;  // the sum of |turn| along one row
};

Bends hat_bends(const Mesh& mesh) {
  const MeshTopology topo = build_topology(mesh);
  std::unordered_map<double, double> row_turn;  // x -> total |turn| (rad)
  Bends b;
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    std::vector<Index> row;
    for (Index k = topo.vertex_offsets[v]; k < topo.vertex_offsets[v + 1]; ++k)
      if (mesh.vertices(topo.vertex_neighbors[k], 0) == mesh.vertices(v, 0)) row.push_back(topo.vertex_neighbors[k]);
    if (row.size() != 2) continue;  // a row's end
    const Eigen::Vector3d p = mesh.vertices.row(v), a = mesh.vertices.row(row[0]), c = mesh.vertices.row(row[1]);
    const Eigen::Vector3d in = p - a, out = c - p;
    const double turn = std::atan2(in.cross(out).norm(), in.dot(out));
    row_turn[p.x()] += turn;
    if (turn > 1e-9) b.min_radius_mm = std::min(b.min_radius_mm, 0.5 * (in.norm() + out.norm()) / turn);
  }
  for (const auto& [x, turn] : row_turn) {
    b.max_total_turn_deg = std::max(b.max_total_turn_deg, turn * 180 / kPi);
    b.min_total_turn_deg = std::min(b.min_total_turn_deg, turn * 180 / kPi);
  }
  return b;
}

TEST(Hat, FilletRadiusIsHonoured) {
  for (const double r : {3.0, 6.0, 12.0}) {
    ShapeOptions o;
    o.fillet_radius_mm = r;
    const Bends b = hat_bends(generate_shape(Shape::kHat, o));
    // Chords of about 2.5 mm inscribed in the arc: the discrete radius is r·(1 − φ²/24), φ the
    // angle a chord subtends (0.74 rad at r = 3).
    EXPECT_NEAR(b.min_radius_mm / r, 1.0, 0.03) << "r = " << r;
    // Four bends of 90° − 5° each, every row.
    EXPECT_NEAR(b.min_total_turn_deg, 4 * 85.0, 1e-6) << "r = " << r;
    EXPECT_NEAR(b.max_total_turn_deg, 4 * 85.0, 1e-6) << "r = " << r;
  }
}

TEST(Hat, DimensionsDraftAndHeight) {
  for (const auto& [height, draft] : {std::pair{60.0, 5.0}, std::pair{30.0, 0.0}, std::pair{80.0, 15.0}}) {
    ShapeOptions o;
    o.wall_height_mm = height;
    o.draft_deg = draft;
    const Mesh mesh = generate_shape(Shape::kHat, o);
    const Eigen::AlignedBox3d box = bounding_box(mesh);
    const double half_width = 40 + height * std::tan(draft * kPi / 180) + 40;
    EXPECT_NEAR(box.min().x(), -200, 1e-9);
    EXPECT_NEAR(box.max().x(), 200, 1e-9);
    EXPECT_NEAR(box.min().y(), -half_width, 1e-9);
    EXPECT_NEAR(box.max().y(), half_width, 1e-9);
    EXPECT_NEAR(box.min().z(), 0, 1e-9);
    EXPECT_NEAR(box.max().z(), height, 1e-9);
    EXPECT_NEAR(surface_area(mesh) / (400 * hat_section_mm(height, draft, 6)), 1.0, 0.002);
    // The straight part of a wall (away from both fillets) leans out by the draft.
    const Points normals = face_normals(mesh);
    int walls = 0;
    for (Index f = 0; f < mesh.num_faces(); ++f) {
      const double z = (mesh.corner(f, 0).z() + mesh.corner(f, 1).z() + mesh.corner(f, 2).z()) / 3;
      if (z < 10 || z > height - 10) continue;  // the fillets end 5.5 mm from the corners
      ++walls;
      ASSERT_NEAR(normals(f, 2), std::sin(draft * kPi / 180), 1e-9);
      ASSERT_NEAR(std::abs(normals(f, 1)), std::cos(draft * kPi / 180), 1e-9);
    }
    EXPECT_GT(walls, 100);
  }
}

TEST(Hat, ValidateNamesTheFieldThatDoesNotFit) {
  const auto rejects = [](const ShapeOptions& o, Shape shape, const std::string& field) {
    std::string message;
    EXPECT_FALSE(o.validate(shape, &message));
    EXPECT_EQ(message.rfind(field + " must be", 0), 0u) << message;
  };
  ShapeOptions o;
  std::string message = "stale";
  EXPECT_TRUE(o.validate(Shape::kHat, &message));
  EXPECT_TRUE(message.empty());
  for (const double bad : {0.0, -1.0, kNaN, kInf}) {
    ShapeOptions b;
    b.fillet_radius_mm = bad;
    rejects(b, Shape::kHat, "fillet_radius_mm");
  }
  // A 30 mm wall (30.1 mm with the draft) takes fillets of 30.1 / 2 / tan(42.5°) = 16.4 mm at most.
  ShapeOptions tight;
  tight.wall_height_mm = 30;
  tight.fillet_radius_mm = 16;
  EXPECT_TRUE(tight.validate(Shape::kHat, nullptr));
  tight.fillet_radius_mm = 17;
  rejects(tight, Shape::kHat, "fillet_radius_mm");
  EXPECT_TRUE(tight.validate(Shape::kRibLip, nullptr));  // the rib has no fillets
  EXPECT_TRUE(tight.validate(nullptr));
  for (const double bad : {-1.0, 0.0, 501.0, kNaN}) {
    ShapeOptions b;
    b.wall_height_mm = bad;
    rejects(b, Shape::kHat, "wall_height_mm");
  }
  for (const double bad : {-1.0, 46.0, kNaN}) {
    ShapeOptions b;
    b.draft_deg = bad;
    rejects(b, Shape::kHat, "draft_deg");
  }
  for (const double bad : {0.5, 501.0, kInf}) {
    ShapeOptions b;
    b.lip_height_mm = bad;
    rejects(b, Shape::kRibLip, "lip_height_mm");
  }
}

TEST(RibLip, ThreeCleanComponentsOfTheExactArea) {
  for (const double h : {2.5, 1.0, 6.0}) {
    ShapeOptions o;
    o.edge_length_mm = h;
    const Mesh mesh = generate_shape(Shape::kRibLip, o);
    const MeshTopology topo = build_topology(mesh);
    EXPECT_EQ(topo.non_manifold_edges, 0) << h;
    EXPECT_EQ(topo.inconsistently_oriented_edges, 0) << h;
    EXPECT_EQ(duplicate_vertices(mesh), 0) << h;  // so load_mesh's welding leaves it alone
    EXPECT_GT(face_areas(mesh).minCoeff(), 0.0);
    EXPECT_NEAR(surface_area(mesh), rib_lip_area_mm2(40), 1e-6);
    // The plate's boundary and the rib's open bottom; the lip is closed.
    ASSERT_EQ(topo.boundary_loops.size(), 2u) << h;
    std::vector<char> seen;
    std::vector<Index> sizes;
    for (Index f = 0; f < mesh.num_faces(); ++f)
      if (f >= static_cast<Index>(seen.size()) || !seen[static_cast<size_t>(f)])
        sizes.push_back(connected_faces(topo, f, &seen));
    EXPECT_EQ(sizes.size(), 3u) << h;
    // Rows √3/2·h apart across a 2 mm face: right triangles of at least atan(2 / 2.17) = 43° at
    // h = 2.5, 21° at h = 6.
    if (h <= 2.5) {
      EXPECT_GT(min_angle_deg(mesh), 24.0) << h;
    }
  }
}

TEST(RibLip, HeightsMoveTheRibAndTheLip) {
  ShapeOptions o;
  o.wall_height_mm = 55;
  o.lip_height_mm = 12;
  const Mesh mesh = generate_shape(Shape::kRibLip, o);
  EXPECT_NEAR(surface_area(mesh), rib_lip_area_mm2(55), 1e-6);
  EXPECT_NEAR(bounding_box(mesh).max().z(), 55, 1e-12);
  // The lip's underside faces the plate at z = 12, its top faces up at 14; the rib's top at 55.
  const Points normals = face_normals(mesh);
  double down = 0, up_lip = 0, up_rib = 0;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d c = (mesh.corner(f, 0) + mesh.corner(f, 1) + mesh.corner(f, 2)) / 3;
    const double area =
        0.5 * (mesh.corner(f, 1) - mesh.corner(f, 0)).cross(mesh.corner(f, 2) - mesh.corner(f, 0)).norm();
    if (normals(f, 2) < -0.5) {
      ASSERT_NEAR(c.z(), 12, 1e-12);
      down += area;
    }
    if (normals(f, 2) > 0.5 && std::abs(c.z() - 14) < 1e-9) up_lip += area;
    if (normals(f, 2) > 0.5 && std::abs(c.z() - 55) < 1e-9) up_rib += area;
  }
  EXPECT_NEAR(down, 200 * 60, 1e-6);
  EXPECT_NEAR(up_lip, 200 * 60, 1e-6);
  EXPECT_NEAR(up_rib, 240 * 2, 1e-6);
}

}  // namespace
}  // namespace sprayplan
