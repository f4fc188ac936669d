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

TEST(VisibilityAgreement, BackFacesOfAClosedSolidAreCulledAndHideNothing) {
  std::string why;
  if (!egl_display_available(&why)) GTEST_SKIP() << "no EGL display: " << why;
  // The same box on a plate twice: welded, a closed solid whose back faces the renderer may
  // cull; unwelded, six open sheets that it must draw from both sides. Same faces, same order.
  const Mesh plate = test::grid_plane(160, 160, 4);
  const Mesh open_box = test::box({-20, -20, 0}, {20, 20, 30}, 4);
  const Mesh solid = test::joined(plate, test::welded(open_box)), sheets = test::joined(plate, open_box);
  const test::AgreementScene scene = test::agreement_scene({"block", solid}, 4, 8, 10);
  ASSERT_EQ(scene.mesh.num_faces(), sheets.num_faces());
  const SampleIndex index(scene.samples.position, scene.samples.normal);
  const VisibilityOptions opt;
  auto culled = make_egl_backend(scene.mesh), two_sided = make_egl_backend(sheets);
  const PairSet a = compute_visibility(index, scene.base, scene.dir, scene.d, opt, *culled);
  const PairSet b = compute_visibility(index, scene.base, scene.dir, scene.d, opt, *two_sided);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.samples, b.samples);
  const std::int64_t drawn_culled = egl_last_stats(*culled).triangles_drawn,
                     drawn_both = egl_last_stats(*two_sided).triangles_drawn;
  std::printf("[ agree    ] block: %lld triangles drawn with the solid's back faces culled, %lld without\n",
              static_cast<long long>(drawn_culled), static_cast<long long>(drawn_both));
  EXPECT_LT(drawn_culled, drawn_both);
}

}  // namespace
}  // namespace sprayplan
