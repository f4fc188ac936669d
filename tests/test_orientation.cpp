// Which side is coated: consistent winding per component, closed solids outward (also the
// shell of a cavity), open sheets as most of their area says.
#include <gtest/gtest.h>

#include "sprayplan/orientation.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

Mesh cube(double lo, double hi, double edge) { return test::welded(test::box({lo, lo, lo}, {hi, hi, hi}, edge)); }

TEST(Orientation, AnInsideOutCubeIsTurnedOutward) {
  Mesh m = cube(0, 50, 10);
  const double volume = test::signed_volume(m);
  ASSERT_NEAR(volume, 125000, 1e-6);
  flip_orientation(m);
  const OrientationReport r = orient_outward(m);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.closed_components, 1);
  EXPECT_EQ(r.turned_components, 1);
  EXPECT_EQ(r.flipped_faces, m.num_faces());
  ASSERT_EQ(r.flipped_face_runs.size(), 1u);
  EXPECT_EQ(r.flipped_face_runs[0], std::make_pair(Index{0}, m.num_faces()));
  EXPECT_NEAR(test::signed_volume(m), volume, 1e-6);
}

TEST(Orientation, ScrambledWindingBecomesConsistentAndOutward) {
  Mesh m = cube(-20, 20, 5);
  for (Index f = 0; f < m.num_faces(); f += 3) std::swap(m.faces(f, 1), m.faces(f, 2));
  ASSERT_GT(build_topology(m).inconsistently_oriented_edges, 0);
  const OrientationReport r = orient_outward(m);
  EXPECT_EQ(build_topology(m).inconsistently_oriented_edges, 0);
  EXPECT_GT(test::signed_volume(m), 0);
  EXPECT_EQ(r.non_orientable_edges, 0);
  // Only the scrambled third was reversed.
  EXPECT_EQ(r.flipped_faces, (m.num_faces() + 2) / 3);
}

TEST(Orientation, ACavityShellFacesIntoTheCavity) {
  // A hollow solid: an outer cube and, inside it, the cavity's shell; both written with
  // outward normals, so the cavity's must be turned to face into the cavity (away from the
  // material).
  const Mesh outer = cube(0, 100, 20);
  const Mesh inner = cube(30, 70, 10);
  Mesh m = test::joined(outer, inner);
  const OrientationReport r = orient_outward(m);
  EXPECT_EQ(r.components, 2);
  EXPECT_EQ(r.closed_components, 2);
  EXPECT_EQ(r.turned_components, 1);
  EXPECT_EQ(r.flipped_faces, inner.num_faces());
  const Points fn = face_normals(m);
  // The inner shell's normals point towards the cavity's centre (50, 50, 50).
  for (Index f = outer.num_faces(); f < m.num_faces(); ++f) {
    const Eigen::Vector3d c = (m.corner(f, 0) + m.corner(f, 1) + m.corner(f, 2)) / 3;
    EXPECT_GT(fn.row(f).dot(Eigen::Vector3d(50, 50, 50) - c), 0) << f;
  }
}

TEST(Orientation, OpenSheetsKeepTheSideMostOfTheirAreaFaces) {
  Mesh plate = test::grid_plane(100, 100, 10);  // normals +z
  // Reverse a minority of triangles: they are made to agree with the rest.
  for (Index f = 0; f < plate.num_faces(); f += 5) std::swap(plate.faces(f, 1), plate.faces(f, 2));
  // And a closed box standing on it, written inside out: turned outward, the sheet untouched.
  Mesh rib = cube(0, 10, 5);
  flip_orientation(rib);
  Mesh m = test::joined(plate, rib);
  const OrientationReport r = orient_outward(m);
  EXPECT_EQ(r.components, 2);
  EXPECT_EQ(r.closed_components, 1);
  const Points fn = face_normals(m);
  for (Index f = 0; f < plate.num_faces(); ++f) EXPECT_GT(fn(f, 2), 0.99) << f;
  Mesh rib_part;
  rib_part.vertices = m.vertices;
  rib_part.faces = m.faces.bottomRows(rib.num_faces());
  EXPECT_NEAR(test::signed_volume(rib_part), 1000, 1e-6);
  // A sheet written upside down as a whole keeps its side: only its winding says which is meant.
  Mesh down = test::grid_plane(50, 50, 10);
  flip_orientation(down);
  EXPECT_EQ(orient_outward(down).flipped_faces, 0);
}

}  // namespace
}  // namespace sprayplan
