#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sprayplan/coating.h"

namespace sprayplan {
namespace {

// One gun 10 mm over a plane, its axis 15° below the horizontal: it grazes the plane far along
// its axis (SPEC §2's cone has no length limit). Points at 40 mm (near the axis's foot), 200 mm
// and 400 mm from the gun.
struct GrazingGun {
  Points position = Points(3, 3), normal = Points(3, 3);
  GunState guns;
  PairsBySample by_sample;
  Eigen::Vector3d gun{0, 0, 10};

  GrazingGun() {
    const double tilt = 15 * std::numbers::pi / 180;
    const Eigen::Vector3d axis(std::cos(tilt), 0, -std::sin(tilt));
    const double d = 48.75;
    guns.base = (gun + d * axis).transpose();
    guns.direction = (-axis).transpose();
    guns.distance_mm = Eigen::VectorXd::Constant(1, d);
    guns.time_s = Eigen::VectorXd::Constant(1, 1.0);
    const double x[3] = {40, 200, 400};
    for (int i = 0; i < 3; ++i) {
      position.row(i) << x[i], 0, 0;
      normal.row(i) << 0, 0, 1;
    }
    by_sample.offsets = {0, 1, 2, 3};
    by_sample.gun = {0, 0, 0};
  }
};

TEST(Coating, FarDepositIsThePartFromGunsBeyondTheDistance) {
  const DepositionModel model;
  const GrazingGun s;
  ASSERT_NEAR((s.guns.positions().row(0).transpose() - s.gun).norm(), 0, 1e-12);
  const Eigen::VectorXd plain = simulate_thickness(model, s.position, s.normal, s.guns, s.by_sample);
  FarDeposit far;
  far.beyond_mm = 130;
  const Eigen::VectorXd a = simulate_thickness(model, s.position, s.normal, s.guns, s.by_sample, &far);
  EXPECT_EQ(a, plain);  // counting the far pairs changes no thickness
  // All three lie in the cone and face the gun: the far two at grazing incidence.
  EXPECT_GT(a[1], 0);
  EXPECT_GT(a[2], 0);
  EXPECT_GT(a[0], a[1]);
  EXPECT_GT(a[1], a[2]);
  // Grazing and far: a hundredth of the near point's coat and less.
  EXPECT_LT(a[1], 1e-2 * a[0]);
  EXPECT_EQ(far.pairs, 2);
  ASSERT_EQ(far.thickness_mm.size(), 3);
  EXPECT_EQ(far.thickness_mm[0], 0);
  EXPECT_EQ(far.thickness_mm[1], a[1]);
  EXPECT_EQ(far.thickness_mm[2], a[2]);
  far.beyond_mm = 300;
  simulate_thickness(model, s.position, s.normal, s.guns, s.by_sample, &far);
  EXPECT_EQ(far.pairs, 1);
  EXPECT_EQ(far.thickness_mm[1], 0);
  EXPECT_EQ(far.thickness_mm[2], a[2]);
  far.beyond_mm = 0;
  simulate_thickness(model, s.position, s.normal, s.guns, s.by_sample, &far);
  EXPECT_EQ(far.pairs, 3);
  EXPECT_EQ(far.thickness_mm, a);
}

}  // namespace
}  // namespace sprayplan
