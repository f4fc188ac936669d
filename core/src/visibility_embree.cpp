// Occlusion by ray casting with Embree 3 (TOOLCHAIN.md: ~18 Mrays/s on two threads here).
#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include "embree_scene.h"
#include "sprayplan/error.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

namespace {

class EmbreeBackend final : public OcclusionBackend {
 public:
  explicit EmbreeBackend(const Mesh& mesh) {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw environment_error("Embree could not create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
    scene_ = rtcNewScene(device_);
    attach_triangles(device_, scene_, mesh);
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
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (std::int64_t p = cand.offsets[j]; p < cand.offsets[j + 1]; ++p) {
        const Index i = cand.samples[p];
        const double dx = sp(i, 0) - g(j, 0), dy = sp(i, 1) - g(j, 1), dz = sp(i, 2) - g(j, 2);
        const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (!(len > tol)) {
          visible[p] = 1;
          continue;
        }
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
        rtcOccluded1(scene_, &ctx, &ray);
        visible[p] = ray.tfar == -std::numeric_limits<float>::infinity() ? 0 : 1;
      }
    }
  }

 private:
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
