#include "sprayplan/surface_query.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include "embree_scene.h"
#include "sprayplan/error.h"

namespace sprayplan {

struct SurfaceQuery::Scene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Scene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

struct ClosestSearch {
  const Mesh* mesh;
  Eigen::Vector3d p;
  double best2;
};

bool closest_triangle(RTCPointQueryFunctionArguments* args) {
  auto* s = static_cast<ClosestSearch*>(args->userPtr);
  const Index f = static_cast<Index>(args->primID);
  const Eigen::Vector3d q =
      closest_point_on_triangle(s->p, s->mesh->corner(f, 0), s->mesh->corner(f, 1), s->mesh->corner(f, 2));
  const double d2 = (q - s->p).squaredNorm();
  if (d2 < s->best2) {
    s->best2 = d2;
    // Shrinking the radius prunes the rest of the search; Embree works in float, so keep a
    // little slack above the double-precision distance.
    args->query->radius = static_cast<float>(std::sqrt(d2) * (1 + 1e-6) + 1e-6);
    return true;
  }
  return false;
}

RTCRayHit make_ray(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_near, double t_far) {
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = static_cast<float>(t_near);
  rh.ray.tfar = std::isfinite(t_far) ? static_cast<float>(t_far) : std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0;
  rh.ray.id = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

}  // namespace

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return a;  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return a + v * ab + w * ac;
}

SurfaceQuery::SurfaceQuery(const Mesh& mesh) : mesh_(mesh), scene_(std::make_unique<Scene>()) {
  scene_->device = rtcNewDevice(nullptr);
  if (!scene_->device) throw environment_error("Embree could not create a device for surface queries");
  scene_->scene = rtcNewScene(scene_->device);
  attach_triangles(scene_->device, scene_->scene, mesh);
  // Robust traversal: a ray through a shared edge must not slip between its two triangles.
  rtcSetSceneFlags(scene_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcCommitScene(scene_->scene);
  if (rtcGetDeviceError(scene_->device) != RTC_ERROR_NONE)
    throw environment_error("Embree could not build the surface query scene");
}

SurfaceQuery::~SurfaceQuery() = default;

double SurfaceQuery::first_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_near, double t_far) const {
  if (mesh_.num_faces() == 0) return std::numeric_limits<double>::infinity();
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh = make_ray(o, d, t_near, t_far);
  rtcIntersect1(scene_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::numeric_limits<double>::infinity();
  return rh.ray.tfar;
}

double SurfaceQuery::distance(const Eigen::Vector3d& p, double max_mm) const {
  if (mesh_.num_faces() == 0) return max_mm;
  RTCPointQuery q;
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
  q.time = 0;
  q.radius = static_cast<float>(max_mm);
  RTCPointQueryContext ctx;
  rtcInitPointQueryContext(&ctx);
  ClosestSearch s{&mesh_, p, max_mm * max_mm};
  rtcPointQuery(scene_->scene, &q, &ctx, closest_triangle, &s);
  return std::min(max_mm, std::sqrt(s.best2));
}

int SurfaceQuery::crossings(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_near) const {
  if (mesh_.num_faces() == 0) return 0;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  int count = 0;
  double t = t_near;
  // Bounded: a ray crosses at most every triangle once.
  for (Index guard = 0; guard <= mesh_.num_faces(); ++guard) {
    RTCRayHit rh = make_ray(o, d, t, std::numeric_limits<double>::infinity());
    rtcIntersect1(scene_->scene, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
    ++count;
    // Step past the hit, far enough that the neighbour sharing an edge is not counted again.
    t = rh.ray.tfar + std::max(1e-4, 1e-6 * rh.ray.tfar);
  }
  return count;
}

}  // namespace sprayplan
