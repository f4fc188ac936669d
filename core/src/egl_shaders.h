#pragma once
// The EGL backend's GLSL sources and the C++ twin of their per-view block (internal to core/).
// Each program is compiled from a "#version" header followed by the pieces named where it is
// linked (egl_renderer.cpp).

#include <cstdint>

namespace sprayplan::egl {

// Per-view data, one entry a view of the batch, shared by both passes (std430; GpuView below is
// its C++ twin). Each view renders in its own clip space; `atlas` maps that into its tile of the
// whole framebuffer, so a batch needs no viewport changes: x_atlas = x·scale + w·centre.
constexpr const char* kViewBlock = R"(
struct ViewData {
  mat4 view_proj;  // world -> the view's own clip space
  vec4 gun;        // xyz: the gun's position, mm
  vec4 atlas;      // xy: the tile's centre in the atlas' NDC, z: tile / atlas side
  ivec4 tile;      // first and last pixel of the tile: x0, y0, x1, y1
};
layout(std430, binding = 3) readonly buffer Views { ViewData view[]; };
vec4 to_atlas(ViewData v, vec4 c) { return vec4(c.xy * v.atlas.z + c.w * v.atlas.xy, c.zw); }
)";

// One draw a view, with the viewport on its tile: the frustum's own clipping keeps the triangles
// inside. (One multi-draw a batch, with clip distances for the tiles, measured slower on
// llvmpipe: user clip planes take its vertex pipeline off the fast path.)
constexpr const char* kMeshVertex = R"(
layout(location = 0) in vec3 position;
uniform int view_index;
void main() { gl_Position = view[view_index].view_proj * vec4(position, 1.0); }
)";

// Depth only: no colour attachment, nothing to write.
constexpr const char* kMeshFragment = R"(
void main() {}
)";

// Vertex pulling, all of a batch's points in one draw: gl_VertexID is the pair's index in the
// batch, which names its sample, its view and the flag to set. The point moves the hit tolerance
// towards the gun, so an occluder within the tolerance in front of the sample does not count
// (SPEC §2). A point outside its own tile (it cannot be, by the views' margins, unless float
// rounding says otherwise) is sent out of the clip volume: no fragment, and the CPU decides.
constexpr const char* kPointVertex = R"(
layout(std430, binding = 0) readonly buffer SamplePositions { vec4 sample_position[]; };
layout(std430, binding = 1) readonly buffer Pairs { uvec2 pair_sample_view[]; };
uniform float tolerance_mm;
flat out int pair;
flat out ivec4 tile;
flat out vec2 window;  // the point's exact position in the atlas, pixels
void main() {
  uvec2 sv = pair_sample_view[gl_VertexID];
  ViewData v = view[sv.y];
  vec3 s = sample_position[sv.x].xyz;
  vec3 to_gun = v.gun.xyz - s;
  float len = length(to_gun);
  if (len > 0.0) s += to_gun * (min(tolerance_mm, len) / len);
  vec4 c = v.view_proj * vec4(s, 1.0);
  gl_Position = abs(c.x) <= c.w && abs(c.y) <= c.w ? to_atlas(v, c) : vec4(2.0, 2.0, 2.0, 1.0);
  pair = gl_VertexID;
  tile = v.tile;
  window = vec2(v.tile.xy) + (c.xy / c.w * 0.5 + 0.5) * vec2(v.tile.zw - v.tile.xy + 1);
}
)";

// Reversed Z: nearer is greater. The four pixel centres around the point's exact position
// stand for it: all four in front of the occluders is visible, none is occluded, a mix means an
// occluder's edge crosses the square they span (a line through that square always separates
// its corners, so no edge between the point and its centres goes unnoticed) and the CPU
// decides. Flags: 0 no fragment (the CPU decides), 1 visible, 2 occluded, 3 ambiguous.
constexpr const char* kPointFragment = R"(
layout(binding = 0) uniform sampler2D depth;
layout(std430, binding = 2) writeonly buffer Flags { uint flag[]; };
flat in int pair;
flat in ivec4 tile;
flat in vec2 window;
void main() {
  ivec2 c = ivec2(floor(window - 0.5));
  float z = gl_FragCoord.z;
  int in_front = 0;
  for (int dy = 0; dy <= 1; ++dy)
    for (int dx = 0; dx <= 1; ++dx)
      if (z > texelFetch(depth, clamp(c + ivec2(dx, dy), tile.xy, tile.zw), 0).r) ++in_front;
  flag[pair] = in_front == 4 ? 1u : (in_front == 0 ? 2u : 3u);
}
)";

struct GpuView {
  float view_proj[16];  // column-major
  float gun[4];
  float atlas[4];
  std::int32_t tile[4];
};
static_assert(sizeof(GpuView) == 112, "GpuView must match ViewData's std430 layout");

}  // namespace sprayplan::egl
