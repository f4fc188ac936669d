// The fixed colour scales: the error classes change colour exactly at their bounds, the
// thickness ramp puts the target in its middle, and no state colour appears in either scale.
#include <gtest/gtest.h>

#include "sprayplan/colour_scale.h"

namespace sprayplan {
namespace {

TEST(ColourScale, ErrorClassesHaveFixedBounds) {
  const ColourScale s = error_scale();
  ASSERT_EQ(s.colours.size(), s.bounds.size() + 1);
  EXPECT_EQ(hex(s.rgb(0)), "#f7f7f7");
  EXPECT_EQ(hex(s.rgb(0.0049)), "#f7f7f7");
  EXPECT_EQ(hex(s.rgb(-0.0049)), "#f7f7f7");
  EXPECT_EQ(hex(s.rgb(0.005)), "#fcece2");  // a bound belongs to the class above it
  EXPECT_EQ(hex(s.rgb(0.15)), "#b2182b");
  EXPECT_EQ(hex(s.rgb(0.2)), "#67001f");
  EXPECT_EQ(hex(s.rgb(3.0)), "#67001f");
  EXPECT_EQ(hex(s.rgb(-0.07)), "#4393c3");
  EXPECT_EQ(hex(s.rgb(-0.5)), "#053061");
  for (size_t k = 1; k < s.bounds.size(); ++k) EXPECT_LT(s.bounds[k - 1], s.bounds[k]);
}

TEST(ColourScale, ThicknessRampPutsTheTargetInTheMiddle) {
  const ColourScale s = thickness_scale(0.05);  // 50 µm
  EXPECT_DOUBLE_EQ(s.hi, 0.1);
  EXPECT_EQ(hex(s.rgb(0)), "#440154");
  EXPECT_EQ(hex(s.rgb(0.05)), "#21908d");  // viridis at 0.5
  EXPECT_EQ(hex(s.rgb(0.1)), "#fde725");
  EXPECT_EQ(hex(s.rgb(1.0)), "#fde725");  // saturates
  const Rgb q = s.rgb(0.05 * 1.125);      // half-way between the 5th and 6th stops
  EXPECT_EQ(q[0], 36);
  EXPECT_EQ(q[1], 159);
  EXPECT_EQ(q[2], 135);
}

TEST(ColourScale, StateColoursAreNotOnAnyScale) {
  const ColourScale e = error_scale(), t = thickness_scale(1);
  for (const Rgb& state : {kUnreachableColour, kMaskedColour, kBackSideColour}) {
    for (const Rgb& c : e.colours) EXPECT_NE(c, state);
    for (int k = 0; k <= 100; ++k) {
      const Rgb c = t.rgb(2.0 * k / 100);
      const int d = std::abs(c[0] - state[0]) + std::abs(c[1] - state[1]) + std::abs(c[2] - state[2]);
      EXPECT_GT(d, 60) << hex(state) << " close to the thickness ramp at " << k;
    }
  }
}

}  // namespace
}  // namespace sprayplan
