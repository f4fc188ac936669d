// The EGL visibility backend against Embree: on the basic shapes, an interior shape, the inside
// of a U-channel, a plate shadowed by an overhang and a coarse B-pillar, at least 99.99 % of the
// candidate pairs agree, at least 99.99 % of the pairs Embree finds occluded are occluded for
// EGL too, and the thickness differs by less than 1 % at 99.9 % of the samples (the sheet parts
// of issue 12 are in test_visibility_agreement.cpp). Coarser samples and guns than the defaults keep the file fast; the
// geometry is the real kinds. Skipped only where no EGL display exists at all.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <thread>

#include "sprayplan/error.h"
#include "sprayplan/guns.h"
#include "sprayplan/sampling.h"
#include "visibility_agreement.h"

namespace sprayplan {
namespace {

/// Samples and guns on `surface` (all at 48.75 mm); `occluders` is what hides (the surface
/// plus anything else).
test::AgreementScene make_scene(const Mesh& surface, const Mesh& occluders, double sample_spacing, double gun_spacing) {
  test::AgreementScene s;
  s.mesh = occluders;
  const MeshTopology topo = build_topology(surface);
  TurkOptions t;
  t.spacing_mm = sample_spacing;
  t.iterations = 10;
  s.samples = distribute_points(surface, topo, t);
  const GunSurface gs = build_gun_surface(surface, topo, 0);
  t.spacing_mm = gun_spacing;
  t.seed = 2;
  const SurfacePoints g = distribute_points(gs.mesh, gs.topology, t);
  s.base = g.position;
  s.dir = interpolate_directions(gs, g);
  s.d = Eigen::VectorXd::Constant(s.base.rows(), 48.75);
  return s;
}
test::AgreementScene make_scene(const Mesh& surface, double sample_spacing, double gun_spacing) {
  return make_scene(surface, surface, sample_spacing, gun_spacing);
}

test::Agreement compare(const test::AgreementScene& s, OcclusionBackend& egl, const std::string& label) {
  const test::Agreement a = test::compare_backends(s, egl);
  test::print_agreement(a, label);
  return a;
}

/// The bar: 99.99 % of the pairs and of the occluded pairs, thickness within 1 % at
/// 99.9 % of the samples.
void expect_agreement(const test::Agreement& a, const std::string& label, std::int64_t min_occluded = 0) {
  EXPECT_GT(a.candidates, 1000) << label;
  EXPECT_GE(a.embree_occluded(), min_occluded) << label;  // the scene really tests occlusion
  EXPECT_GE(a.pair_agreement, 0.9999) << label;
  EXPECT_GE(a.occluded_agreement, 0.9999) << label;
  EXPECT_GE(a.thickness_agreement, 0.999) << label;
}

class EglVisibility : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!egl_display_available(&why)) {
      std::printf("[  SKIPPED ] no EGL display on this machine: %s\n", why.c_str());
      GTEST_SKIP() << "no EGL display: " << why;
    }
  }
};

TEST(EglOptionsTest, DefaultsValidateAndBadFieldsAreNamed) {
  std::string why;
  EXPECT_TRUE(EglOptions{}.validate(&why)) << why;
  EglOptions o;
  o.atlas_px = 1000;  // not a multiple of 64
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("atlas_px"), std::string::npos) << why;
  o = {};
  o.tile_px = 8;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("tile_px"), std::string::npos) << why;
  o = {};
  o.near_mm = 0;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("near_mm"), std::string::npos) << why;
  o = {};
  o.platform = EglOptions::Platform::kSurfaceless;
  o.device_index = 0;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("device_index"), std::string::npos) << why;
}

TEST_F(EglVisibility, MissingDeviceFailsWithOneLine) {
  EglOptions o;
  o.device_index = 99;
  try {
    auto backend = make_egl_backend(test::grid_plane(10, 10, 5), o);
    FAIL() << "a backend on EGL device 99 was made";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_NE(m.find("EGL device 99"), std::string::npos) << m;
    std::printf("[ egl      ] failure message: %s\n", m.c_str());
  }
  std::string why;
  EXPECT_FALSE(egl_display_available(&why, o));
  EXPECT_EQ(why.find('\n'), std::string::npos);
}

TEST_F(EglVisibility, InvalidOptionsAreAUsageError) {
  EglOptions o;
  o.tile_px = 3;
  try {
    make_egl_backend(test::grid_plane(10, 10, 5), o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kUsage);
  }
}

TEST_F(EglVisibility, DescriptionNamesTheRenderer) {
  auto egl = make_egl_backend(test::grid_plane(10, 10, 5));
  EXPECT_EQ(egl->name(), "egl");
  const std::string d = egl->description();
  EXPECT_NE(d.find("OpenGL"), std::string::npos) << d;
  EXPECT_NE(d.find("EGL"), std::string::npos) << d;
  EXPECT_EQ(d.find('\n'), std::string::npos) << d;
  const std::string r = egl_renderer_description();
  EXPECT_EQ(d.rfind(r, 0), 0u) << d << " vs " << r;
  std::printf("[ egl      ] %s\n", d.c_str());
}

TEST_F(EglVisibility, AgreesWithEmbreeOnBasicShapes) {
  ShapeOptions so;
  so.edge_length_mm = 5;
  for (Shape shape :
       {Shape::kPlane, Shape::kSphere, Shape::kSaddle, Shape::kInteriorCylinder, Shape::kInteriorSphere}) {
    const test::AgreementScene s = make_scene(generate_shape(shape, so), 5, 10);
    auto egl = make_egl_backend(s.mesh);
    expect_agreement(compare(s, *egl, std::string(shape_name(shape))), std::string(shape_name(shape)));
  }
}

TEST_F(EglVisibility, AgreesWithEmbreeInsideAUChannel) {
  // 30 mm wide and 60 deep: the far wall hides most of the near wall's lower part.
  test::AgreementScene s = make_scene(test::u_channel(30, 60, 100, 3), 3, 6);
  auto egl = make_egl_backend(s.mesh);
  expect_agreement(compare(s, *egl, "u-channel"), "u-channel", 5000);
  // Guns anywhere in [d_min, d_max]: the views widen and deepen with them.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(32.5, 65);
  for (Index j = 0; j < s.d.size(); ++j) s.d[j] = d(rng);
  expect_agreement(compare(s, *egl, "u-channel, d varied"), "u-channel, d varied", 5000);
}

TEST_F(EglVisibility, AgreesWithEmbreeUnderAnOverhang) {
  const Mesh plate = test::grid_plane(100, 100, 5);
  const test::AgreementScene s = make_scene(plate, test::with_overhang(plate), 3, 8);  // samples and guns on the plate
  auto egl = make_egl_backend(s.mesh);
  expect_agreement(compare(s, *egl, "overhang plate"), "overhang plate", 1000);
}

TEST_F(EglVisibility, AgreesWithEmbreeOnACoarseBpillar) {
  ShapeOptions so;
  so.bpillar_triangles = 20000;
  const test::AgreementScene s = make_scene(generate_shape(Shape::kBpillar, so), 8, 12);
  auto egl = make_egl_backend(s.mesh);
  expect_agreement(compare(s, *egl, "bpillar (coarse)"), "bpillar (coarse)");
}

TEST_F(EglVisibility, PairsOutsideTheViewGoToTheExactTest) {
  // A narrow view cap sends most candidates to the CPU's exact segment test; the answer must
  // not change (nor the agreement drop).
  test::AgreementScene s = make_scene(test::u_channel(30, 60, 60, 3), 4, 8);
  EglOptions o;
  o.max_half_angle_deg = 12;
  auto egl = make_egl_backend(s.mesh, o);
  expect_agreement(compare(s, *egl, "u-channel, 12° cap"), "u-channel, 12° cap", 1000);
  EXPECT_GT(egl_last_stats(*egl).pairs_outside_view, egl_last_stats(*egl).pairs_rendered / 10);
}

TEST_F(EglVisibility, RepeatedCallsAndConcurrentBackendsGiveTheSameAnswer) {
  const Mesh plate = test::grid_plane(100, 100, 5);
  const test::AgreementScene s = make_scene(plate, test::with_overhang(plate), 4, 8);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  // Small batches: many framebuffer fills, both buffer sets reused many times.
  EglOptions o;
  o.atlas_px = 128;
  auto first = make_egl_backend(s.mesh, o);
  const PairSet reference = compute_visibility(index, s.base, s.dir, s.d, opt, *first);
  EXPECT_GT(egl_last_stats(*first).batches, 10);
  for (int round = 0; round < 3; ++round) {
    const PairSet again = compute_visibility(index, s.base, s.dir, s.d, opt, *first);
    EXPECT_EQ(again.offsets, reference.offsets);
    EXPECT_EQ(again.samples, reference.samples);
  }
  // One backend per thread, at the same time, each with its own context.
  PairSet results[2];
  std::string errors[2];
  std::thread threads[2];
  for (int k = 0; k < 2; ++k)
    threads[k] = std::thread([&, k] {
      try {
        auto egl = make_egl_backend(s.mesh, o);
        for (int round = 0; round < 2; ++round) results[k] = compute_visibility(index, s.base, s.dir, s.d, opt, *egl);
      } catch (const std::exception& e) {
        errors[k] = e.what();
      }
    });
  for (auto& t : threads) t.join();
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(errors[k], "");
    EXPECT_EQ(results[k].samples, reference.samples);
  }
  // The first backend still works after the others released their contexts.
  EXPECT_EQ(compute_visibility(index, s.base, s.dir, s.d, opt, *first).samples, reference.samples);
}

TEST_F(EglVisibility, ContextCountAndPlatformDoNotChangeTheAnswer) {
  const test::AgreementScene s = make_scene(test::u_channel(30, 60, 60, 3), 4, 6);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  EglOptions one;
  one.threads = 1;
  auto reference_backend = make_egl_backend(s.mesh, one);
  const PairSet reference = compute_visibility(index, s.base, s.dir, s.d, opt, *reference_backend);
  EglOptions three;
  three.threads = 3;
  three.atlas_px = 256;  // several batches per context
  EglOptions surfaceless;
  surfaceless.platform = EglOptions::Platform::kSurfaceless;
  for (const EglOptions& o : {three, surfaceless}) {
    auto egl = make_egl_backend(s.mesh, o);
    const PairSet p = compute_visibility(index, s.base, s.dir, s.d, opt, *egl);
    EXPECT_EQ(p.offsets, reference.offsets) << egl->description();
    EXPECT_EQ(p.samples, reference.samples) << egl->description();
    if (o.threads == 3) {
      EXPECT_EQ(egl_last_stats(*egl).contexts, 3);
    }
  }
}

}  // namespace
}  // namespace sprayplan
