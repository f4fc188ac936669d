// Occlusion by ray casting with Embree 3 (TOOLCHAIN.md: ~18 Mrays/s on two threads here).
#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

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
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree reads vertex buffers 16 bytes past their end: one spare vertex of padding.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), static_cast<size_t>(mesh.num_vertices()) + 1));
    for (Index i = 0; i < mesh.num_vertices(); ++i)
      for (int c = 0; c < 3; ++c) v[3 * i + c] = static_cast<float>(mesh.vertices(i, c));
    for (int c = 0; c < 3; ++c) v[3 * mesh.num_vertices() + c] = 0;
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), static_cast<size_t>(mesh.num_faces())));
    for (Index f = 0; f < mesh.num_faces(); ++f)
      for (int c = 0; c < 3; ++c) idx[3 * f + c] = static_cast<unsigned>(mesh.faces(f, c));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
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
