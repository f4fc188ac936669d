// The EGL item buffer against Embree on the parts of visibility_agreement.h, with samples and
// admissible guns as the planner makes them (coarser than the defaults, to keep the file fast):
// at least 99.99 % of the candidate pairs and of the pairs Embree finds occluded agree, and the
// thickness agrees within 1 % at 99.9 % of the samples. With a few thousand occluded pairs a
// part, one leak in 10,000 fails. Skipped only where no EGL display exists at all.
#include <gtest/gtest.h>

#include "visibility_agreement.h"

namespace sprayplan {
namespace {

TEST(VisibilityAgreement, EglItemBufferAgreesWithEmbreeOnSheetParts) {
  std::string why;
  if (!egl_display_available(&why)) GTEST_SKIP() << "no EGL display: " << why;
  for (const test::AgreementPart& part : test::agreement_parts(4)) {
    const test::AgreementScene scene = test::agreement_scene(part, 4, 8, 10);
    auto egl = make_egl_backend(scene.mesh);
    const test::Agreement a = test::compare_backends(scene, *egl);
    test::print_agreement(a, part.name);
    EXPECT_GT(a.candidates, 10000) << part.name;
    EXPECT_GT(a.embree_occluded(), 2000) << part.name;  // the part really tests occlusion
    EXPECT_GE(a.pair_agreement, 0.9999) << part.name;
    EXPECT_GE(a.occluded_agreement, 0.9999) << part.name;
    EXPECT_GE(a.thickness_agreement, 0.999) << part.name;
  }
}

}  // namespace
}  // namespace sprayplan
