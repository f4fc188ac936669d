// The EGL visibility backend against Embree (the item 3): on the basic shapes, an
// interior shape, the inside of a U-channel, a plate shadowed by an overhang and a coarse
// B-pillar, at least 99.5 % of the candidate pairs agree, at least 99 % of the pairs Embree finds
// occluded are occluded for EGL too, and the thickness differs by less than 1 % at 99 % of the
// samples. Coarser samples and guns than the defaults keep the file fast; the geometry is the
// real kinds. Skipped only where no EGL display exists at all.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <thread>

#include "sprayplan/coating.h"
#include "sprayplan/error.h"
#include "sprayplan/guns.h"
#include "sprayplan/sampling.h"
#include "sprayplan/shapes.h"
#include "sprayplan/visibility_egl.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

/// Samples and guns on `surface`; `occluders` is what hides (the surface plus anything else).
struct Scene {
  Mesh occluders;
  SurfacePoints samples;
  Points base, dir;
  Eigen::VectorXd d;
};

Scene make_scene(const Mesh& surface, const Mesh& occluders, double sample_spacing, double gun_spacing) {
  Scene s;
  s.occluders = occluders;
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
Scene make_scene(const Mesh& surface, double sample_spacing, double gun_spacing) {
  return make_scene(surface, surface, sample_spacing, gun_spacing);
}

/// |a \ b| summed over guns.
std::int64_t pairs_missing(const PairSet& a, const PairSet& b) {
  std::int64_t n = 0;
  std::vector<Index> out;
  for (Index j = 0; j < a.num_guns(); ++j) {
    out.clear();
    std::set_difference(a.samples.begin() + a.offsets[j], a.samples.begin() + a.offsets[j + 1],
                        b.samples.begin() + b.offsets[j], b.samples.begin() + b.offsets[j + 1], std::back_inserter(out));
    n += static_cast<std::int64_t>(out.size());
  }
  return n;
}

struct Agreement {
  std::int64_t candidates = 0, embree_visible = 0, egl_visible = 0;
  std::int64_t embree_only = 0, egl_only = 0;  // visible for one backend only
  double pair_agreement = 1, occluded_agreement = 1, thickness_agreement = 1;
  std::int64_t embree_occluded() const { return candidates - embree_visible; }
};

Agreement compare(const Scene& s, OcclusionBackend& egl, const std::string& label) {
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.occluders);
  VisibilitySummary se, sg;
  const PairSet pe = compute_visibility(index, s.base, s.dir, s.d, opt, *embree, &se);
  const PairSet pg = compute_visibility(index, s.base, s.dir, s.d, opt, egl, &sg);
  Agreement a;
  a.candidates = se.candidates;
  EXPECT_EQ(sg.candidates, se.candidates) << label;
  a.embree_visible = se.visible;
  a.egl_visible = sg.visible;
  a.embree_only = pairs_missing(pe, pg);
  a.egl_only = pairs_missing(pg, pe);
  if (a.candidates > 0) a.pair_agreement = 1 - double(a.embree_only + a.egl_only) / double(a.candidates);
  if (a.embree_occluded() > 0) a.occluded_agreement = 1 - double(a.egl_only) / double(a.embree_occluded());

  // Thickness with the same guns from either pair set: every gun sprays 0.4 s.
  GunState guns{s.base, s.dir, s.d, Eigen::VectorXd::Constant(s.base.rows(), 0.4)};
  const DepositionModel model;
  const Eigen::VectorXd te = simulate_thickness(model, s.samples.position, s.samples.normal, guns, pe);
  const Eigen::VectorXd tg = simulate_thickness(model, s.samples.position, s.samples.normal, guns, pg);
  Index close = 0;
  for (Index i = 0; i < te.size(); ++i)
    if (std::abs(tg[i] - te[i]) <= 0.01 * te[i] || (te[i] == 0 && tg[i] == 0)) ++close;
  a.thickness_agreement = te.size() ? double(close) / double(te.size()) : 1;

  const EglStats st = egl_last_stats(egl);
  std::printf(
      "[ egl      ] %-22s %7lld candidates, Embree occludes %6lld; disagree %4lld (%lld only Embree, %lld only EGL): "
      "pairs %.4f %%, occluded %.4f %%, thickness within 1 %% at %.3f %% of %lld samples; %lld views, %.0f "
      "triangles/view, %lld pairs refined, %lld outside views\n",
      label.c_str(), static_cast<long long>(a.candidates), static_cast<long long>(a.embree_occluded()),
      static_cast<long long>(a.embree_only + a.egl_only), static_cast<long long>(a.embree_only),
      static_cast<long long>(a.egl_only), 100 * a.pair_agreement, 100 * a.occluded_agreement,
      100 * a.thickness_agreement, static_cast<long long>(te.size()), static_cast<long long>(st.views),
      st.views ? double(st.triangles_drawn) / double(st.views) : 0.0, static_cast<long long>(st.pairs_refined), static_cast<long long>(st.pairs_outside_view));
  return a;
}

void expect_agreement(const Agreement& a, const std::string& label, std::int64_t min_occluded = 0) {
  EXPECT_GT(a.candidates, 1000) << label;
  EXPECT_GE(a.embree_occluded(), min_occluded) << label;  // the scene really tests occlusion
  EXPECT_GE(a.pair_agreement, 0.995) << label;
  EXPECT_GE(a.occluded_agreement, 0.99) << label;
  EXPECT_GE(a.thickness_agreement, 0.99) << label;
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
  for (Shape shape : {Shape::kPlane, Shape::kSphere, Shape::kSaddle, Shape::kInteriorCylinder, Shape::kInteriorSphere}) {
    const Scene s = make_scene(generate_shape(shape, so), 5, 10);
    auto egl = make_egl_backend(s.occluders);
    expect_agreement(compare(s, *egl, std::string(shape_name(shape))), std::string(shape_name(shape)));
  }
}

TEST_F(EglVisibility, AgreesWithEmbreeInsideAUChannel) {
  // 30 mm wide and 60 deep: the far wall hides most of the near wall's lower part.
  Scene s = make_scene(test::u_channel(30, 60, 100, 3), 3, 6);
  auto egl = make_egl_backend(s.occluders);
  expect_agreement(compare(s, *egl, "u-channel"), "u-channel", 5000);
  // Guns anywhere in [d_min, d_max]: the views widen and deepen with them.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(32.5, 65);
  for (Index j = 0; j < s.d.size(); ++j) s.d[j] = d(rng);
  expect_agreement(compare(s, *egl, "u-channel, d varied"), "u-channel, d varied", 5000);
}

TEST_F(EglVisibility, AgreesWithEmbreeUnderAnOverhang) {
  const Mesh plate = test::grid_plane(100, 100, 5);
  const Scene s = make_scene(plate, test::with_overhang(plate), 3, 8);  // samples and guns on the plate
  auto egl = make_egl_backend(s.occluders);
  expect_agreement(compare(s, *egl, "overhang plate"), "overhang plate", 1000);
}

TEST_F(EglVisibility, AgreesWithEmbreeOnACoarseBpillar) {
  ShapeOptions so;
  so.bpillar_triangles = 20000;
  const Scene s = make_scene(generate_shape(Shape::kBpillar, so), 8, 12);
  auto egl = make_egl_backend(s.occluders);
  expect_agreement(compare(s, *egl, "bpillar (coarse)"), "bpillar (coarse)");
}

TEST_F(EglVisibility, PairsOutsideTheViewGoToTheExactTest) {
  // A narrow view cap sends most candidates to the CPU's exact segment test; the answer must
  // not change (nor the agreement drop).
  Scene s = make_scene(test::u_channel(30, 60, 60, 3), 4, 8);
  EglOptions o;
  o.max_half_angle_deg = 12;
  auto egl = make_egl_backend(s.occluders, o);
  expect_agreement(compare(s, *egl, "u-channel, 12° cap"), "u-channel, 12° cap", 1000);
  EXPECT_GT(egl_last_stats(*egl).pairs_outside_view, egl_last_stats(*egl).pairs_rendered / 10);
}

TEST_F(EglVisibility, RepeatedCallsAndConcurrentBackendsGiveTheSameAnswer) {
  const Mesh plate = test::grid_plane(100, 100, 5);
  const Scene s = make_scene(plate, test::with_overhang(plate), 4, 8);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  // Small batches: many framebuffer fills, both buffer sets reused many times.
  EglOptions o;
  o.atlas_px = 128;
  auto first = make_egl_backend(s.occluders, o);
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
        auto egl = make_egl_backend(s.occluders, o);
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
  const Scene s = make_scene(test::u_channel(30, 60, 60, 3), 4, 6);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  EglOptions one;
  one.threads = 1;
  auto reference_backend = make_egl_backend(s.occluders, one);
  const PairSet reference = compute_visibility(index, s.base, s.dir, s.d, opt, *reference_backend);
  EglOptions three;
  three.threads = 3;
  three.atlas_px = 256;  // several batches per context
  EglOptions surfaceless;
  surfaceless.platform = EglOptions::Platform::kSurfaceless;
  for (const EglOptions& o : {three, surfaceless}) {
    auto egl = make_egl_backend(s.occluders, o);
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
