// EGL visibility against Embree on the sheet parts of tests/visibility_agreement.h (thin rib and
// lip, double wall, concave corners, a block on a plate, the U-channel) at the paper's densities
// (samples 4.2 mm, guns 4.7 mm, edges 2.5 mm), with admissible guns at random distances within
// their intervals, as the planner makes them: pairs, occluded pairs and thickness agreement, the
// disagreements the exact double-precision test sides with, and guns per second of both
// backends. Prints figures only; asserts nothing (tests/test_visibility_agreement.cpp does, on
// coarser parts).
//
//   bench_visibility_agreement [--sample-spacing MM] [--gun-spacing MM] [--edge MM]
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "sprayplan/error.h"
#include "visibility_agreement.h"

using namespace sprayplan;

int main(int argc, char** argv) {
  double sample_spacing = 4.2, gun_spacing = 4.7, edge = 2.5;
  for (int k = 1; k + 1 < argc; k += 2) {
    if (!std::strcmp(argv[k], "--sample-spacing"))
      sample_spacing = std::atof(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--gun-spacing"))
      gun_spacing = std::atof(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--edge"))
      edge = std::atof(argv[k + 1]);
    else {
      std::fprintf(stderr, "usage: bench_visibility_agreement [--sample-spacing MM] [--gun-spacing MM] [--edge MM]\n");
      return 2;
    }
  }
  std::string why;
  if (!egl_display_available(&why)) {
    std::printf("egl: not run: %s\n", why.c_str());
    return 0;
  }
  std::printf("samples %.2f mm, guns %.2f mm, edges %.2f mm; %s\n", sample_spacing, gun_spacing, edge,
              egl_renderer_description().c_str());
  test::Agreement total;
  for (const test::AgreementPart& part : test::agreement_parts(edge)) {
    const test::AgreementScene scene = test::agreement_scene(part, sample_spacing, gun_spacing, 40);
    auto egl = make_egl_backend(scene.mesh);
    const test::Agreement a = test::compare_backends(scene, *egl);
    test::print_agreement(a, part.name);
    total.candidates += a.candidates;
    total.embree_visible += a.embree_visible;
    total.embree_only += a.embree_only;
    total.egl_only += a.egl_only;
    total.oracle_with_egl += a.oracle_with_egl;
  }
  std::printf(
      "all parts: %lld candidates, %lld Embree-occluded; %lld disagree (the exact test sides with EGL in %lld): "
      "pairs %.4f %%, occluded %.4f %%\n",
      static_cast<long long>(total.candidates), static_cast<long long>(total.embree_occluded()),
      static_cast<long long>(total.embree_only) + static_cast<long long>(total.egl_only),
      static_cast<long long>(total.oracle_with_egl),
      100.0 * (1 - double(total.embree_only + total.egl_only) / double(std::max<std::int64_t>(1, total.candidates))),
      100.0 * (1 - double(total.egl_only) / double(std::max<std::int64_t>(1, total.embree_occluded()))));
  return 0;
}
