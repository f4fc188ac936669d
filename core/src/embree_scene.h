#pragma once
// One Embree triangle geometry from a mesh, shared by the occlusion backend and the surface
// queries (internal to core/).

#include <embree3/rtcore.h>

#include "sprayplan/mesh.h"

namespace sprayplan {

/// Attaches the mesh as one triangle geometry (float vertices) to `scene`; commits nothing.
inline void attach_triangles(RTCDevice device, RTCScene scene, const Mesh& mesh) {
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree reads vertex buffers 16 bytes past their end: one spare vertex of padding.
  auto* v =
      static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                  static_cast<size_t>(mesh.num_vertices()) + 1));
  for (Index i = 0; i < mesh.num_vertices(); ++i)
    for (int c = 0; c < 3; ++c) v[3 * i + c] = static_cast<float>(mesh.vertices(i, c));
  for (int c = 0; c < 3; ++c) v[3 * mesh.num_vertices() + c] = 0;
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), static_cast<size_t>(mesh.num_faces())));
  for (Index f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) idx[3 * f + c] = static_cast<unsigned>(mesh.faces(f, c));
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
}

}  // namespace sprayplan
