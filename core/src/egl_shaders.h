#pragma once
// The EGL backend's GLSL sources and the C++ twin of their per-view block (internal to core/).
// Each program is compiled from a "#version" header followed by the pieces named where it is
// linked (egl_renderer.cpp).

#include <cstdint>

namespace sprayplan::egl {

// Per-view data, one entry a view of the batch, shared by both passes (std430; GpuView below is
// its C++ twin). Each view renders in its own clip space into its own tile of the item buffer.
constexpr const char* kViewBlock = R"(
struct ViewData {
  mat4 view_proj;  // world -> the view's own clip space
  ivec4 tile;      // first and last pixel of the tile: x0, y0, x1, y1
};
layout(std430, binding = 3) readonly buffer Views { ViewData view[]; };
)";

// The item buffer (paper §4.2): every triangle writes its face id, the depth test keeps the
// nearest. One draw a view, with the viewport on its tile: the frustum's own clipping keeps the
// triangles inside. (One multi-draw a batch, with clip distances for the tiles, measured slower
// on llvmpipe: user clip planes take its vertex pipeline off the fast path.) The id comes in as
// a flat vertex attribute, every face having a provoking vertex of its own (egl_renderer.cpp):
// gl_PrimitiveID made llvmpipe's draws 3.5 times slower.
constexpr const char* kItemVertex = R"(
layout(location = 0) in vec3 position;
layout(location = 1) in uint face;
uniform int view_index;
flat out uint face_id;
void main() {
  face_id = face;
  gl_Position = view[view_index].view_proj * vec4(position, 1.0);
}
)";

// 0 stays "no face" (the clear value).
constexpr const char* kItemFragment = R"(
flat in uint face_id;
layout(location = 0) out uint item;
void main() { item = face_id + 1u; }
)";

// One invocation a pair: the owners of the 2 × 2 pixel centres around the sample's exact
// projection, and where that square lies, for the CPU to judge (egl_renderer.cpp). A square
// rather than the sample's one pixel, because an occluder edge that passes between a pixel
// centre and the sample separates the square's corners: it cannot go unseen. A sample outside
// its tile (it cannot be, by the views' margins, unless float rounding says otherwise) is
// marked, and the CPU decides it exactly. (A compute dispatch rather than one point a pair: on
// llvmpipe the points made the whole a quarter slower.)
constexpr const char* kGather = R"(
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer SamplePositions { vec4 sample_position[]; };
layout(std430, binding = 1) readonly buffer Pairs { uvec2 pair_sample_view[]; };
layout(std430, binding = 2) writeonly buffer Owners { uint owner[]; };
layout(binding = 0) uniform usampler2D items;
uniform uint pair_count;
void main() {
  uint k = gl_GlobalInvocationID.x;
  if (k >= pair_count) return;
  uvec2 sv = pair_sample_view[k];
  ViewData v = view[sv.y];
  vec4 c = v.view_proj * vec4(sample_position[sv.x].xyz, 1.0);
  uint base = 5u * k;
  if (!(c.w > 0.0 && abs(c.x) <= c.w && abs(c.y) <= c.w)) {
    owner[base + 4u] = 0xFFFFFFFFu;
    return;
  }
  vec2 window = vec2(v.tile.xy) + (c.xy / c.w * 0.5 + 0.5) * vec2(v.tile.zw - v.tile.xy + 1);
  ivec2 p = clamp(ivec2(floor(window - 0.5)), v.tile.xy, v.tile.zw - 1);
  for (int q = 0; q < 4; ++q) owner[base + uint(q)] = texelFetch(items, p + ivec2(q & 1, q >> 1), 0).r;
  owner[base + 4u] = uint(p.x) | (uint(p.y) << 16);
}
)";

struct GpuView {
  float view_proj[16];  // column-major
  std::int32_t tile[4];
};
static_assert(sizeof(GpuView) == 80, "GpuView must match ViewData's std430 layout");

}  // namespace sprayplan::egl
