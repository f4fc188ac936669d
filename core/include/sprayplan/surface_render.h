#pragma once
// Pictures of a field on the workpiece (thickness, error, patches), rendered off-screen with the
// project's own headless EGL context (visibility_egl.h: an EGL device or Mesa's surfaceless
// platform, no window, no X server; llvmpipe where there is no GPU).
//
// Orthographic views, flat-shaded by the face normals with a light from the camera, so a face
// turned to the camera shows its colour exactly and a face seen at a grazing angle is darker
// (at most 40 %). Colours come from a ColourScale (colour_scale.h) applied per pixel to the
// linearly interpolated value, so class bounds are drawn as sharp contours where they lie,
// not where the vertices are. Unreachable and masked surface and back faces (the uncoated side
// of a sheet) take their own colours. Each image is rendered at twice its size and averaged
// down 2 × 2 (anti-aliasing).

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "sprayplan/colour_scale.h"
#include "sprayplan/image.h"
#include "sprayplan/mesh.h"
#include "sprayplan/visibility_egl.h"

namespace sprayplan {

struct SurfaceView {
  std::string name;                        // "front", "back", ...
  Eigen::Vector3d centre{0, 0, 0};         // mm: the image's centre
  Eigen::Vector3d toward_camera{0, 0, 1};  // unit: from the centre to the camera
  Eigen::Vector3d up{0, 1, 0};             // the image's up (made orthogonal to toward_camera)
  double half_width_mm = 100;              // half the image's width; the height follows its aspect
  /// Surface farther than this towards the camera from the centre is cut away (a lip over the
  /// region looked at); infinity: nothing.
  double clip_front_mm = std::numeric_limits<double>::infinity();

  /// Pixel coordinates (x right, y down) of a point in an image of the given size.
  Eigen::Vector2d pixel(const Eigen::Vector3d& p, int width, int height) const;
};

struct SurfaceRenderOptions {
  int width_px = 960;
  int height_px = 600;
  EglOptions egl;

  bool validate(std::string* error) const;
};

/// Whole-part views fitted to `mesh` for images of width/height: "front" looks along the mesh's
/// thinnest principal axis from the side its face normals face on average, "oblique" from 40°
/// off it about the longest axis, "back" from the opposite side of "front".
std::vector<SurfaceView> overview_views(const Mesh& mesh, int width_px, int height_px);

class SurfaceRenderer {
 public:
  /// Uploads the mesh once. Throws Error(kEnvironment) with one line when EGL cannot serve
  /// (no display, no OpenGL 4.3 core context, a shader the driver rejects); Error(kUsage) for
  /// options that do not validate.
  SurfaceRenderer(const Mesh& mesh, const SurfaceRenderOptions& options = {});
  ~SurfaceRenderer();
  SurfaceRenderer(const SurfaceRenderer&) = delete;
  SurfaceRenderer& operator=(const SurfaceRenderer&) = delete;

  /// A per-vertex field (#V values in the scale's unit) with per-vertex flags (#V each, or
  /// empty: none) for unreachable and masked surface.
  Image render(const Eigen::VectorXd& value, const std::vector<std::uint8_t>& unreachable,
               const std::vector<std::uint8_t>& masked, const ColourScale& scale, const SurfaceView& view);
  /// One category a face (#F values ≥ 0), coloured by category_colours() in turn.
  Image render_categories(const std::vector<Index>& face_category, const SurfaceView& view);

  /// The GL renderer and EGL display, e.g. "OpenGL 4.5 (Core Profile) Mesa 22.3.6, llvmpipe ...".
  const std::string& description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sprayplan
