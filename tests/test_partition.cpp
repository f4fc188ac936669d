#include <gtest/gtest.h>

#include <set>

#include "sprayplan/error.h"
#include "sprayplan/partition.h"
#include "sprayplan/shapes.h"

namespace sprayplan {
namespace {

TEST(Partition, BalancedCompactPatchesOnTheBpillar) {
  const Mesh mesh = generate_shape(Shape::kBpillar);
  const MeshTopology topo = build_topology(mesh);
  for (int parts : {1, 2, 4, 8}) {
    PartitionSummary sum;
    PartitionOptions po;
    po.parts = parts;
    const std::vector<Index> part = partition_faces(mesh, topo, po, &sum);
    ASSERT_EQ(part.size(), static_cast<size_t>(mesh.num_faces()));
    EXPECT_EQ(std::set<Index>(part.begin(), part.end()).size(), static_cast<size_t>(parts));
    EXPECT_LT(sum.imbalance, 1.04) << parts;  // METIS's default tolerance is 3 %
    // Compact: the cut is a few rows of faces, far below the face count.
    if (parts > 1) {
      EXPECT_LT(sum.edge_cut, 400 * parts) << parts;
    }
    // Deterministic for a seed.
    EXPECT_EQ(part, partition_faces(mesh, topo, po));
  }
}

TEST(Partition, BalancesTheGivenWorkInsteadOfArea) {
  const Mesh mesh = generate_shape(Shape::kPlane);
  const MeshTopology topo = build_topology(mesh);
  // Work ten times denser on the left third: the left part must come out smaller in area.
  PartitionOptions po;
  po.parts = 2;
  po.face_work = face_areas(mesh);
  for (Index f = 0; f < mesh.num_faces(); ++f)
    if (mesh.corner(f, 0).x() < -33) po.face_work[f] *= 10;
  PartitionSummary sum;
  partition_faces(mesh, topo, po, &sum);
  EXPECT_LT(sum.imbalance, 1.04);
  const double small = std::min(sum.area_mm2[0], sum.area_mm2[1]);
  EXPECT_LT(small, 0.4 * 40000);
}

TEST(Partition, RefusesMorePartsThanFaces) {
  Mesh tri;
  tri.vertices.resize(3, 3);
  tri.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  tri.faces.resize(1, 3);
  tri.faces << 0, 1, 2;
  PartitionOptions two;
  two.parts = 2;
  EXPECT_THROW(partition_faces(tri, build_topology(tri), two), Error);
  std::string why;
  PartitionOptions none;
  none.parts = 0;
  EXPECT_FALSE(none.validate(&why));
  EXPECT_NE(why.find("parts"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
