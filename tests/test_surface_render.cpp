// Pictures of a field on the workpiece through the project's EGL context: a plate seen from the
// front shows each pixel in the colour the scale gives the value there (faces turned to the
// camera are not darkened), flags override the scale, the back side has its own colour, the
// background stays white around the part, points land where SurfaceView::pixel says, and
// overview views frame the whole part. Skipped only where no EGL display exists at all.
#include <gtest/gtest.h>

#include "sprayplan/error.h"
#include "sprayplan/shapes.h"
#include "sprayplan/surface_render.h"
#include "sprayplan/visibility_egl.h"

namespace sprayplan {
namespace {

class SurfaceRender : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!egl_display_available(&why)) GTEST_SKIP() << "no EGL display: " << why;
    ShapeOptions so;
    so.edge_length_mm = 10;
    plate_ = generate_shape(Shape::kPlane, so);  // 200 × 200 mm in z = 0, normals +z
    view_.centre = plate_.vertices.colwise().mean().transpose();
    view_.toward_camera = {0, 0, 1};
    view_.up = {0, 1, 0};
    view_.half_width_mm = 150;  // wider than the plate: background around it
    options_.width_px = 240;
    options_.height_px = 160;
  }
  int diff(const Rgb& a, const Rgb& b) const {
    return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
  }
  Mesh plate_;
  SurfaceView view_;
  SurfaceRenderOptions options_;
};

TEST_F(SurfaceRender, EachPixelHasTheColourOfItsValue) {
  SurfaceRenderer r(plate_, options_);
  EXPECT_NE(r.description().find("OpenGL"), std::string::npos);
  const ColourScale s = thickness_scale(1.0);
  // Thickness linear in x: 0 mm at the plate's left edge to 2 mm at its right.
  Eigen::VectorXd value(plate_.num_vertices());
  const double x0 = plate_.vertices.col(0).minCoeff(), x1 = plate_.vertices.col(0).maxCoeff();
  for (Index v = 0; v < value.size(); ++v) value[v] = 2 * (plate_.vertices(v, 0) - x0) / (x1 - x0);
  const Image im = r.render(value, {}, {}, s, view_);
  ASSERT_EQ(im.width, 240);
  ASSERT_EQ(im.height, 160);
  int checked = 0;
  for (double fx : {0.1, 0.3, 0.5, 0.7, 0.9}) {
    const Eigen::Vector3d p(x0 + fx * (x1 - x0), view_.centre.y() + 20, 0);
    const Eigen::Vector2d px = view_.pixel(p, im.width, im.height);
    const Rgb got = im.at(static_cast<int>(px.x()), static_cast<int>(px.y()));
    EXPECT_LE(diff(got, s.rgb(2 * fx)), 6)
        << "at x fraction " << fx << ": " << hex(got) << " vs " << hex(s.rgb(2 * fx));
    ++checked;
  }
  EXPECT_EQ(checked, 5);
  EXPECT_EQ(im.at(2, 2), kBackgroundColour);
  EXPECT_EQ(im.at(im.width - 3, im.height - 3), kBackgroundColour);
}

TEST_F(SurfaceRender, FlagsAndTheBackSideHaveTheirOwnColours) {
  SurfaceRenderer r(plate_, options_);
  const ColourScale s = error_scale();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(plate_.num_vertices());
  std::vector<std::uint8_t> unreachable(static_cast<size_t>(plate_.num_vertices()), 0), masked = unreachable;
  for (Index v = 0; v < plate_.num_vertices(); ++v) {
    if (plate_.vertices(v, 0) < view_.centre.x() - 30) unreachable[static_cast<size_t>(v)] = 1;
    if (plate_.vertices(v, 0) > view_.centre.x() + 30) masked[static_cast<size_t>(v)] = 1;
  }
  const Image im = r.render(zero, unreachable, masked, s, view_);
  auto at = [&](double dx) {
    const Eigen::Vector2d px = view_.pixel(view_.centre + Eigen::Vector3d(dx, 0, 0), im.width, im.height);
    return im.at(static_cast<int>(px.x()), static_cast<int>(px.y()));
  };
  EXPECT_LE(diff(at(-70), kUnreachableColour), 2) << hex(at(-70));
  EXPECT_LE(diff(at(0), s.rgb(0)), 2) << hex(at(0));
  EXPECT_LE(diff(at(70), kMaskedColour), 2) << hex(at(70));
  SurfaceView back = view_;
  back.toward_camera = {0, 0, -1};
  const Image b = r.render(zero, {}, {}, s, back);
  EXPECT_LE(diff(b.at(b.width / 2, b.height / 2), kBackSideColour), 2) << hex(b.at(b.width / 2, b.height / 2));
}

TEST_F(SurfaceRender, CategoriesColourWholeFaces) {
  SurfaceRenderer r(plate_, options_);
  std::vector<Index> cat(static_cast<size_t>(plate_.num_faces()));
  for (Index f = 0; f < plate_.num_faces(); ++f)
    cat[static_cast<size_t>(f)] =
        (plate_.corner(f, 0) + plate_.corner(f, 1) + plate_.corner(f, 2)).x() / 3 < view_.centre.x() ? 0 : 1;
  const Image im = r.render_categories(cat, view_);
  const Eigen::Vector2d l = view_.pixel(view_.centre + Eigen::Vector3d(-50, 0, 0), im.width, im.height);
  const Eigen::Vector2d rr = view_.pixel(view_.centre + Eigen::Vector3d(50, 0, 0), im.width, im.height);
  EXPECT_LE(diff(im.at(int(l.x()), int(l.y())), category_colours()[0]), 2);
  EXPECT_LE(diff(im.at(int(rr.x()), int(rr.y())), category_colours()[1]), 2);
}

TEST_F(SurfaceRender, OverviewsFrameTheWholePart) {
  ShapeOptions so;
  so.edge_length_mm = 10;
  const Mesh cyl = generate_shape(Shape::kCylinder, so);
  const std::vector<SurfaceView> views = overview_views(cyl, 240, 160);
  ASSERT_EQ(views.size(), 3u);
  EXPECT_EQ(views[0].name, "front");
  EXPECT_EQ(views[2].name, "back");
  EXPECT_NEAR(views[0].toward_camera.dot(views[2].toward_camera), -1, 1e-12);
  for (const SurfaceView& v : views)
    for (Index i = 0; i < cyl.num_vertices(); ++i) {
      const Eigen::Vector2d p = v.pixel(cyl.vertices.row(i).transpose(), 240, 160);
      EXPECT_TRUE(p.x() >= 0 && p.x() <= 240 && p.y() >= 0 && p.y() <= 160) << v.name << " vertex " << i;
    }
  // The front faces the side the cylinder's normals face on average (the convex side).
  const Points n = face_normals(cyl);
  EXPECT_GT((n * views[0].toward_camera).sum(), 0);
  // And a picture of it is not blank.
  SurfaceRenderer r(cyl, options_);
  const Image im = r.render(Eigen::VectorXd::Constant(cyl.num_vertices(), 1.0), {}, {}, thickness_scale(1), views[0]);
  int coloured = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) coloured += im.at(x, y) != kBackgroundColour;
  EXPECT_GT(coloured, im.width * im.height / 4);
}

TEST_F(SurfaceRender, BadInputsAreRefused) {
  SurfaceRenderer r(plate_, options_);
  EXPECT_THROW(r.render(Eigen::VectorXd::Zero(3), {}, {}, error_scale(), view_), Error);
  SurfaceRenderOptions o = options_;
  o.width_px = 4;
  EXPECT_THROW(SurfaceRenderer(plate_, o), Error);
}

}  // namespace
}  // namespace sprayplan
