// Occlusion by ray casting with Embree 3 (TOOLCHAIN.md: ~18 Mrays/s on two threads here).
// Embree traverses in float; every hit it reports is confirmed in double precision with the
// exact segment test (segment_triangle.h) before it counts. A float ray that grazes its own
// sample's surface, or passes a concave corner within a float's width, otherwise reports hits
// that the segment does not have: on a hat section with 0.5 mm fillets 0.03 % of the pairs,
// all of them false occlusions.
#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include "embree_scene.h"
#include "sprayplan/error.h"
#include "sprayplan/segment_triangle.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

namespace {

/// What the filter needs of the segment being tested (Embree passes the context it was given).
struct SegmentContext {
  RTCIntersectContext embree;  // first, so that Embree's pointer is this struct's
  const Mesh* mesh = nullptr;
  Eigen::Vector3d gun, dir;
  double reach = 0;  // |s − g| − tolerance
};

void confirm_exactly(const RTCFilterFunctionNArguments* args) {
  const auto* ctx = reinterpret_cast<const SegmentContext*>(args->context);
  const Mesh& m = *ctx->mesh;
  for (unsigned k = 0; k < args->N; ++k) {
    if (args->valid[k] != -1) continue;
    const Index f = static_cast<Index>(RTCHitN_primID(args->hit, args->N, k));
    if (!(ray_triangle_distance(ctx->gun, ctx->dir, m.corner(f, 0), m.corner(f, 1), m.corner(f, 2)) < ctx->reach))
      args->valid[k] = 0;
  }
}

class EmbreeBackend final : public OcclusionBackend {
 public:
  explicit EmbreeBackend(const Mesh& mesh) : mesh_(mesh) {
    device_ = rtcNewDevice(nullptr);
    if (!device_)
      throw environment_error("Embree could not create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) +
                              ")");
    scene_ = rtcNewScene(device_);
    attach_triangles(device_, scene_, mesh_);
    RTCGeometry geom = rtcGetGeometry(scene_, 0);
    rtcSetGeometryOccludedFilterFunction(geom, confirm_exactly);
    rtcCommitGeometry(geom);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
    rtcCommitScene(scene_);
    if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) throw environment_error("Embree could not build the scene");
  }
  ~EmbreeBackend() override {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  EmbreeBackend(const EmbreeBackend&) = delete;
  EmbreeBackend& operator=(const EmbreeBackend&) = delete;

  std::string name() const override { return "embree"; }
  std::string description() const override { return embree_description(); }

  void test(const Points& g, const Points&, const Points& sp, const PairSet& cand, double tol,
            std::vector<std::uint8_t>& visible) override {
    visible.assign(cand.samples.size(), 0);
#pragma omp parallel for schedule(dynamic, 64)
    for (Index j = 0; j < cand.num_guns(); ++j) {
      SegmentContext ctx;
      rtcInitIntersectContext(&ctx.embree);
      ctx.mesh = &mesh_;
      ctx.gun = g.row(j).transpose();
      for (std::int64_t p = cand.offsets[j]; p < cand.offsets[j + 1]; ++p) {
        const Index i = cand.samples[p];
        const double dx = sp(i, 0) - g(j, 0), dy = sp(i, 1) - g(j, 1), dz = sp(i, 2) - g(j, 2);
        const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (!(len > tol)) {
          visible[p] = 1;
          continue;
        }
        ctx.dir = Eigen::Vector3d(dx, dy, dz) / len;
        ctx.reach = len - tol;
        RTCRay ray;
        ray.org_x = static_cast<float>(g(j, 0));
        ray.org_y = static_cast<float>(g(j, 1));
        ray.org_z = static_cast<float>(g(j, 2));
        ray.dir_x = static_cast<float>(dx / len);
        ray.dir_y = static_cast<float>(dy / len);
        ray.dir_z = static_cast<float>(dz / len);
        ray.tnear = 0;
        ray.tfar = static_cast<float>(len - tol);
        ray.mask = 0xFFFFFFFFu;
        ray.flags = 0;
        ray.time = 0;
        ray.id = 0;
        rtcOccluded1(scene_, &ctx.embree, &ray);
        visible[p] = ray.tfar == -std::numeric_limits<float>::infinity() ? 0 : 1;
      }
    }
  }

 private:
  Mesh mesh_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

}  // namespace

std::string embree_description() {
  return "Embree " + std::to_string(RTC_VERSION_MAJOR) + "." + std::to_string(RTC_VERSION_MINOR) + "." +
         std::to_string(RTC_VERSION_PATCH) + " ray casting";
}

std::unique_ptr<OcclusionBackend> make_embree_backend(const Mesh& occluders) {
  return std::make_unique<EmbreeBackend>(occluders);
}

}  // namespace sprayplan
