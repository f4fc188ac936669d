// The smoothness neighbourhoods N_j: the k nearest other guns, and the variant that keeps only
// guns facing the same way, so that Z_d and Z_t stop at creases.
#include <gtest/gtest.h>

#include <cmath>

#include "sprayplan/neighbours.h"

namespace sprayplan {
namespace {

// Two rows of points 1 mm apart along x: row A at y = 0 looking +z, row B at y = 0.6 looking +y
// (the two faces at an edge, their guns closer across the edge than along it).
struct TwoFaces {
  Points position, direction;
  explicit TwoFaces(int per_row) : position(2 * per_row, 3), direction(2 * per_row, 3) {
    for (int i = 0; i < per_row; ++i) {
      position.row(i) << i, 0, 0;
      direction.row(i) << 0, 0, 1;
      position.row(per_row + i) << i + 0.5, 0.6, 0;
      direction.row(per_row + i) << 0, 1, 0;
    }
  }
};

TEST(Neighbours, AlikeNeighboursStayOnTheirOwnFace) {
  const TwoFaces p(20);
  const Neighbourhood any = nearest_others(p.position, 6);
  const Neighbourhood alike = nearest_others_alike(p.position, p.direction, 40, 6);
  int crossing_any = 0;
  for (Index j = 0; j < 40; ++j)
    for (int q = 0; q < 6; ++q) {
      const Index a = any.index[static_cast<size_t>(j) * 6 + q], b = alike.index[static_cast<size_t>(j) * 6 + q];
      crossing_any += (a < 20) != (j < 20);
      ASSERT_GE(b, 0);
      EXPECT_EQ(b < 20, j < 20) << j << " " << q;
    }
  // The plain rule takes the other face's guns first (0.78 mm against 1 mm).
  EXPECT_GT(crossing_any, 40);
  // Point 5 of row A: its alike neighbours are 4, 6, 3, 7, 2, 8 at 1, 1, 2, 2, 3, 3 mm.
  const size_t r = 5 * 6;
  EXPECT_EQ(alike.index[r], 4);
  EXPECT_EQ(alike.index[r + 1], 6);
  EXPECT_NEAR(alike.weight[r], 1 / (2 * (1 + 0.25 + 1.0 / 9)), 1e-12);
  // 180 degrees is the paper's rule, unchanged.
  const Neighbourhood all = nearest_others_alike(p.position, p.direction, 180, 6);
  EXPECT_EQ(all.index, any.index);
  EXPECT_EQ(all.gap_mean, any.gap_mean);
}

TEST(Neighbours, APointWithNoneAlikeHasAnEmptyRowAndNoGap) {
  Points position(4, 3), direction(4, 3);
  position << 0, 0, 0, 1, 0, 0, 2, 0, 0, 1, 1, 0;
  direction << 0, 0, 1, 0, 0, 1, 0, 0, 1, 1, 0, 0;  // the last one faces +x alone
  const Neighbourhood nb = nearest_others_alike(position, direction, 40, 2);
  EXPECT_EQ(nb.index[6], -1);
  EXPECT_EQ(nb.index[7], -1);
  EXPECT_EQ(nb.weight[6], 0);
  // The gap is the mean over the three points that have neighbours: (1.5 + 1 + 1.5) / 3.
  EXPECT_NEAR(nb.gap_mean, 4.0 / 3, 1e-12);
}

}  // namespace
}  // namespace sprayplan
