#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"
#include "test_files.h"

namespace sprayplan {
namespace {

namespace fs = std::filesystem;
using test::base64;

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::path(SPRAYPLAN_TEST_TMP_DIR) / "mesh_io";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string write_bytes(const std::string& name, const std::string& bytes) {
  std::string path = tmp_path(name);
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

template <class T>
void append(std::string& out, T v, bool big_endian = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

using Tri = std::array<std::array<float, 3>, 3>;

std::string binary_stl(const std::vector<Tri>& tris, const std::string& header_text,
                       std::size_t keep_triangles = SIZE_MAX) {
  std::string out(80, ' ');
  std::copy(header_text.begin(), header_text.end(), out.begin());
  append(out, static_cast<std::uint32_t>(tris.size()));
  for (std::size_t t = 0; t < std::min(tris.size(), keep_triangles); ++t) {
    for (int k = 0; k < 3; ++k) append(out, 0.0f);  // readers recompute normals
    for (const auto& p : tris[t])
      for (const float c : p) append(out, c);
    append(out, std::uint16_t{0});
  }
  return out;
}

std::string ascii_stl(const std::vector<Tri>& tris) {
  std::string out = "solid test\n";
  for (const auto& t : tris) {
    out += " facet normal 0 0 1\n  outer loop\n";
    for (const auto& p : t)
      out += "   vertex " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
    out += "  endloop\n endfacet\n";
  }
  return out + "endsolid test\n";
}

// The square [0, s]² in z = 0 as two counter-clockwise triangles, normals +z.
std::vector<Tri> square(float s) {
  return {Tri{{{0, 0, 0}, {s, 0, 0}, {s, s, 0}}}, Tri{{{0, 0, 0}, {s, s, 0}, {0, s, 0}}}};
}

// The cube [0, s]³ with outward normals.
std::vector<Tri> cube(float s) {
  const float c[8][3] = {{0, 0, 0}, {s, 0, 0}, {s, s, 0}, {0, s, 0}, {0, 0, s}, {s, 0, s}, {s, s, s}, {0, s, s}};
  const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  std::vector<Tri> tris;
  for (const auto& f : q) {
    auto p = [&](int i) { return std::array<float, 3>{c[f[i]][0], c[f[i]][1], c[f[i]][2]}; };
    tris.push_back(Tri{{p(0), p(1), p(2)}});
    tris.push_back(Tri{{p(0), p(2), p(3)}});
  }
  return tris;
}

const char* kCubeObj =
    "# unit cube, quads\n"
    "v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nv 0 0 10\nv 10 0 10\nv 10 10 10\nv 0 10 10\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

// Expects load_mesh(path) to throw Error(kInput) with one line that names the file and contains
// `fragment`; returns the message.
std::string expect_input_error(const std::string& path, const std::string& fragment, const MeshLoadOptions& o = {}) {
  try {
    load_mesh(path, o);
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_EQ(e.kind(), ErrorKind::kInput) << m;
    EXPECT_NE(m.find("'" + path + "'"), std::string::npos) << m;
    EXPECT_NE(m.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    if (std::getenv("SPRAYPLAN_PRINT_ERRORS")) std::printf("%s\n", m.c_str());
    return m;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a sprayplan::Error: " << e.what();
    return {};
  }
  ADD_FAILURE() << path << " loaded without error";
  return {};
}

// A 6 × 5 grid over about 100 mm with coordinates that are not short decimals, so that a
// round trip through text or float would show.
Mesh jittered_grid() {
  const int nx = 6, ny = 5;
  Mesh m;
  m.vertices.resize(nx * ny, 3);
  m.vertex_target_mm.resize(nx * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int v = j * nx + i;
      m.vertices.row(v) << 20.0 * i + std::sin(v) / 3.0, 20.0 * j + std::cos(v) / 7.0, std::exp(0.1 * v) / 11.0;
      m.vertex_target_mm[v] = 1.0 + v / 97.0;
    }
  }
  m.faces.resize(2 * (nx - 1) * (ny - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      m.faces.row(f++) << a, b, c;
      m.faces.row(f++) << a, c, d;
    }
  }
  return m;
}

void expect_same_mesh_exactly(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.num_faces(), b.num_faces());
  for (Index v = 0; v < a.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.vertices(v, k), b.vertices(v, k)) << "vertex " << v;  // bit-identical
  EXPECT_TRUE(a.faces == b.faces);
  ASSERT_EQ(a.has_target(), b.has_target());
  if (a.has_target()) {
    for (Index v = 0; v < a.num_vertices(); ++v) EXPECT_EQ(a.vertex_target_mm[v], b.vertex_target_mm[v]);
  }
}

void ply_round_trip(bool binary) {
  const Mesh m = jittered_grid();
  Eigen::VectorXd thickness = m.vertex_target_mm * 0.9;
  VertexColors colors(m.num_vertices(), 3);
  for (Index v = 0; v < m.num_vertices(); ++v) colors.row(v) << 255, static_cast<std::uint8_t>(v), 0;
  const std::string path = tmp_path(binary ? "round_trip_binary.ply" : "round_trip_ascii.ply");
  PlyWriteOptions o;
  o.binary = binary;
  o.colors = &colors;
  write_ply(path, m, {{"thickness_mm", &thickness}}, o);

  MeshLoadReport r;
  const Mesh back = load_mesh(path, {}, &r);
  EXPECT_EQ(r.format, "ply");
  EXPECT_TRUE(r.has_target);
  EXPECT_EQ(r.welded_vertices, 0);
  EXPECT_EQ(r.dropped_degenerate, 0);
  EXPECT_EQ(r.boundary_loops, 1);
  expect_same_mesh_exactly(m, back);

  // The header is standard: assimp reads the same faces (its positions are float).
  const Mesh via_assimp = detail::read_with_assimp(path);
  EXPECT_EQ(via_assimp.num_faces(), m.num_faces());
  const Eigen::AlignedBox3d a = bounding_box(m), b = bounding_box(via_assimp);
  EXPECT_LT((a.min() - b.min()).norm(), 1e-4);
  EXPECT_LT((a.max() - b.max()).norm(), 1e-4);
}

TEST(MeshIo, PlyRoundTripBinary) { ply_round_trip(true); }
TEST(MeshIo, PlyRoundTripAscii) { ply_round_trip(false); }

TEST(MeshIo, PlyWriterHeaderIsStandard) {
  const Mesh m = jittered_grid();
  const std::string path = tmp_path("header.ply");
  write_ply(path, m);
  std::ifstream in(path, std::ios::binary);
  std::string head(400, '\0');
  in.read(head.data(), 400);
  EXPECT_EQ(head.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(head.find("property double x\nproperty double y\nproperty double z\nproperty double target_mm\n"),
            std::string::npos);
  EXPECT_NE(head.find("element face 40\nproperty list uchar int vertex_indices\nend_header\n"), std::string::npos);
}

TEST(MeshIo, PlyExplicitTargetPropertyWins) {
  const Mesh m = jittered_grid();
  const Eigen::VectorXd other = Eigen::VectorXd::Constant(m.num_vertices(), 2.5);
  const std::string path = tmp_path("explicit_target.ply");
  write_ply(path, m, {{"target_mm", &other}});
  const Mesh back = load_mesh(path);
  ASSERT_TRUE(back.has_target());
  EXPECT_EQ(back.vertex_target_mm[3], 2.5);
}

TEST(MeshIo, PlyWriterRefusesBadArguments) {
  const Mesh m = jittered_grid();
  const Eigen::VectorXd short_values = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(write_ply(tmp_path("bad.ply"), m, {{"thickness_mm", &short_values}}), std::invalid_argument);
  const Eigen::VectorXd ok = Eigen::VectorXd::Zero(m.num_vertices());
  EXPECT_THROW(write_ply(tmp_path("bad.ply"), m, {{"two words", &ok}}), std::invalid_argument);
  EXPECT_THROW(write_ply(tmp_path("bad.ply"), m, {{"x", &ok}}), std::invalid_argument);
}

TEST(MeshIo, WriteToMissingDirectoryIsEnvironmentError) {
  const std::string path = tmp_path("no/such/dir/out.ply");
  for (int which = 0; which < 3; ++which) {
    try {
      if (which == 0) write_ply(path, jittered_grid());
      if (which == 1) write_stl(path, jittered_grid());
      if (which == 2) write_obj(path, jittered_grid());
      ADD_FAILURE() << "wrote into a missing directory";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

TEST(MeshIo, PlyBigEndianQuadsOtherElementsAndTypes) {
  // A big-endian file with float x,y,z, a uchar property and a list property in the vertex
  // element, a float target_mm, quads indexed by uint with a ushort count, and an extra element
  // before and after: all must be skipped or converted correctly.
  std::string p =
      "ply\nformat binary_big_endian 1.0\ncomment hand-made\n"
      "element material 1\nproperty list uchar float rgb\n"
      "element vertex 4\nproperty float x\nproperty uchar flags\nproperty float y\nproperty float z\n"
      "property list uchar short tags\nproperty float target_mm\n"
      "element face 1\nproperty uchar kind\nproperty list ushort uint vertex_indices\n"
      "element edge 1\nproperty int v1\nproperty int v2\nend_header\n";
  append(p, std::uint8_t{3}, true);
  for (float c : {0.1f, 0.2f, 0.3f}) append(p, c, true);
  const float xy[4][2] = {{0, 0}, {100, 0}, {100, 100}, {0, 100}};
  for (int v = 0; v < 4; ++v) {
    append(p, xy[v][0], true);
    append(p, std::uint8_t{7}, true);
    append(p, xy[v][1], true);
    append(p, 5.0f, true);
    append(p, std::uint8_t{2}, true);
    append(p, std::int16_t{-1}, true);
    append(p, std::int16_t{1}, true);
    append(p, 1.5f + static_cast<float>(v), true);
  }
  append(p, std::uint8_t{9}, true);
  append(p, std::uint16_t{4}, true);
  for (std::uint32_t i : {0u, 1u, 2u, 3u}) append(p, i, true);
  append(p, std::int32_t{0}, true);
  append(p, std::int32_t{1}, true);
  const std::string path = write_bytes("big_endian.ply", p);

  MeshLoadReport r;
  const Mesh m = load_mesh(path, {}, &r);
  ASSERT_EQ(m.num_vertices(), 4);
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(r.input_triangles, 2);
  EXPECT_EQ(m.vertices(2, 0), 100.0);
  EXPECT_EQ(m.vertices(2, 1), 100.0);
  EXPECT_EQ(m.vertices(2, 2), 5.0);
  ASSERT_TRUE(m.has_target());
  EXPECT_EQ(m.vertex_target_mm[3], 4.5);
  EXPECT_EQ(m.faces(0, 0), 0);
  EXPECT_EQ(m.faces(1, 2), 3);
  EXPECT_EQ(face_normals(m)(0, 2), 1.0);
}

TEST(MeshIo, PlyAsciiWeldAveragesTargetAndDropsUnreferenced) {
  // Two triangles with their own copies of the shared edge, a target of 1 on one copy and 3 on
  // the other, and a vertex no face uses.
  const std::string path = write_bytes("weld_target.ply",
                                       "ply\r\nformat ascii 1.0\r\nelement vertex 7\r\nproperty double x\r\n"
                                       "property double y\r\nproperty double z\r\nproperty double target_mm\r\n"
                                       "element face 2\r\nproperty list uchar int vertex_index\r\nend_header\r\n"
                                       "0 0 0 1\r\n100 0 0 1\r\n100 100 0 1\r\n0 0 0 3\r\n100 100 0 3\r\n0 100 0 3\r\n"
                                       "5 5 5 9\r\n3 0 1 2\r\n3 3 4 5\r\n");
  MeshLoadReport r;
  const Mesh m = load_mesh(path, {}, &r);
  EXPECT_EQ(r.input_vertices, 7);
  EXPECT_EQ(r.welded_vertices, 2);
  EXPECT_EQ(r.dropped_unreferenced, 1);
  ASSERT_EQ(m.num_vertices(), 4);
  EXPECT_EQ(m.vertex_target_mm[0], 2.0);  // (0,0,0): merged 1 and 3
  EXPECT_EQ(m.vertex_target_mm[2], 2.0);  // (100,100,0)
  EXPECT_EQ(m.vertex_target_mm[1], 1.0);
  EXPECT_EQ(m.vertex_target_mm[3], 3.0);
  EXPECT_EQ(r.boundary_edges, 4);
  EXPECT_EQ(r.inconsistently_oriented_edges, 0);
}

TEST(MeshIo, AsciiStlSquareIsWelded) {
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("square_ascii.stl", ascii_stl(square(100))), {}, &r);
  EXPECT_EQ(r.format, "stl");
  EXPECT_EQ(r.input_vertices, 6);
  EXPECT_EQ(r.input_triangles, 2);
  EXPECT_EQ(r.welded_vertices, 2);
  EXPECT_EQ(m.num_vertices(), 4);
  EXPECT_EQ(m.num_faces(), 2);
  EXPECT_EQ(r.boundary_edges, 4);
  EXPECT_EQ(r.boundary_loops, 1);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_EQ(face_normals(m)(1, 2), 1.0);
}

TEST(MeshIo, AsciiStlEdgeCases) {
  // A solid's name in UTF-8 is still ASCII STL.
  std::string named = ascii_stl(square(100));
  named.replace(0, 10, "solid Tr\xC3\xA4ger");
  EXPECT_EQ(load_mesh(write_bytes("utf8_name.stl", named)).num_faces(), 2);
  // Cut after a whole facet: assimp reads what is there and says so; that becomes a warning.
  std::string cut = ascii_stl(square(100));
  cut = cut.substr(0, cut.find("endfacet") + 9);
  MeshLoadReport r;
  EXPECT_EQ(load_mesh(write_bytes("cut_after_facet.stl", cut), {}, &r).num_faces(), 1);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("endsolid"), std::string::npos) << r.warnings[0];
  // Cut inside a facet: an error.
  expect_input_error(write_bytes("cut_in_facet.stl", cut.substr(0, cut.size() - 40)), "assimp: ");
  expect_input_error(write_bytes("prose.stl", std::string(200, 'a')), "text but does not start with 'solid'");
  expect_input_error(write_bytes("solid_prose.stl", "solid but then nothing an STL would have\n"), "no triangles");
}

TEST(MeshIo, PlyPolygonsAndShortFaces) {
  const std::string path = write_bytes("polygons.ply",
                                       "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                                       "property float z\nelement face 3\nproperty list uchar int vertex_indices\n"
                                       "end_header\n0 0 0\n100 0 0\n150 50 0\n100 100 0\n0 100 0\n"
                                       "5 0 1 2 3 4\n2 0 1\n0\n");
  MeshLoadReport r;
  const Mesh m = load_mesh(path, {}, &r);
  EXPECT_EQ(r.input_triangles, 3);  // the pentagon's fan
  EXPECT_EQ(m.num_faces(), 3);
  EXPECT_EQ(r.dropped_degenerate, 2);  // the faces of two and of no corners
  EXPECT_NEAR(surface_area(m), 100 * 100 + 0.5 * 100 * 50, 1e-9);
  EXPECT_EQ(r.boundary_edges, 5);
}

TEST(MeshIo, BinaryStlCubeIsClosed) {
  for (const std::string header : {"binary cube", "solid cube, a binary STL that says solid"}) {
    MeshLoadReport r;
    const Mesh m = load_mesh(write_bytes("cube_binary.stl", binary_stl(cube(50), header)), {}, &r);
    EXPECT_EQ(m.num_faces(), 12) << header;
    EXPECT_EQ(m.num_vertices(), 8) << header;
    EXPECT_EQ(r.welded_vertices, 36 - 8);
    EXPECT_EQ(r.boundary_edges, 0);
    EXPECT_EQ(r.non_manifold_edges, 0);
    EXPECT_EQ(r.inconsistently_oriented_edges, 0);
    EXPECT_NEAR(surface_area(m), 6 * 2500.0, 1e-9);
    EXPECT_EQ(r.bounds_mm.max().x(), 50.0);
  }
}

TEST(MeshIo, ObjQuadsAreTriangulatedAndLinesIgnored) {
  const std::string obj = std::string(kCubeObj) + "l 1 7\np 2\n";
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("cube.obj", obj), {}, &r);
  EXPECT_EQ(r.format, "obj");
  EXPECT_EQ(m.num_faces(), 12);
  EXPECT_EQ(m.num_vertices(), 8);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.inconsistently_oriented_edges, 0);
  EXPECT_NEAR(surface_area(m), 600.0, 1e-9);
}

TEST(MeshIo, OffWithCommentsAndPolygons) {
  const std::string off =
      "OFF\n# a cube of quads\n8 6 12\n"
      "0 0 0\n10 0 0\n10 10 0\n0 10 0  # a comment after a vertex\n0 0 10\n10 0 10\n10 10 10\n0 10 10\n\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4 255 0 0\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("cube.off", off), {}, &r);
  EXPECT_EQ(r.format, "off");
  EXPECT_EQ(r.input_vertices, 8);
  EXPECT_EQ(r.input_triangles, 12);
  EXPECT_EQ(m.num_faces(), 12);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.inconsistently_oriented_edges, 0);
  // Outward normals: the z = 0 face points down.
  EXPECT_EQ(face_normals(m)(0, 2), -1.0);
}

/// A 100 mm square of two triangles as glTF with an embedded buffer: `indices` (6 of them) into
/// its 4 vertices, and the scene's `nodes` array (node 0 is the root).
std::string square_gltf(std::initializer_list<std::uint16_t> indices, const std::string& nodes) {
  std::string buf;
  for (std::uint16_t i : indices) append(buf, i);
  for (float c : {0.f, 0.f, 0.f, 100.f, 0.f, 0.f, 100.f, 100.f, 0.f, 0.f, 100.f, 0.f}) append(buf, c);
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": )" + nodes + R"(,
    "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0}]}],
    "buffers": [{"byteLength": 60, "uri": "data:application/octet-stream;base64,)" +
         base64(buf) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 12, "target": 34963},
                    {"buffer": 0, "byteOffset": 12, "byteLength": 48, "target": 34962}],
    "accessors": [{"bufferView": 0, "componentType": 5123, "count": 6, "type": "SCALAR"},
                  {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3",
                   "min": [0, 0, 0], "max": [100, 100, 0]}]})";
}

TEST(MeshIo, GltfNodeTransformsAreApplied) {
  // The 100 mm square under a parent node translated by (10, 0, 0) and a child translated by
  // (0, 20, 30): the mesh must arrive at (10, 20, 30).
  const std::string gltf = square_gltf(
      {0, 1, 2, 0, 2, 3}, R"([{"translation": [10, 0, 0], "children": [1]}, {"mesh": 0, "translation": [0, 20, 30]}])");
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("square.gltf", gltf), {}, &r);
  EXPECT_EQ(r.format, "gltf");
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.num_vertices(), 4);
  EXPECT_EQ(r.bounds_mm.min(), Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(r.bounds_mm.max(), Eigen::Vector3d(110, 120, 30));
  EXPECT_EQ(face_normals(m)(0, 2), 1.0);
}

TEST(MeshIo, GlbNodeTransformsAreApplied) {
  // The same square in a binary glTF, the node scaled by 2 and rotated 90° about x (quaternion
  // x = sin 45°, w = cos 45°): y goes to z.
  std::string bin;
  for (std::uint16_t i : {0, 1, 2, 0, 2, 3}) append(bin, i);
  for (float c : {0.f, 0.f, 0.f, 100.f, 0.f, 0.f, 100.f, 100.f, 0.f, 0.f, 100.f, 0.f}) append(bin, c);
  std::string json = R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"mesh": 0, "scale": [2, 2, 2], "rotation": [0.70710678118654752, 0, 0, 0.70710678118654752]}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0}]}],
    "buffers": [{"byteLength": 60}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 12}, {"buffer": 0, "byteOffset": 12, "byteLength": 48}],
    "accessors": [{"bufferView": 0, "componentType": 5123, "count": 6, "type": "SCALAR"},
                  {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3",
                   "min": [0, 0, 0], "max": [100, 100, 0]}]})";
  while (json.size() % 4) json += ' ';
  std::string glb = "glTF";
  append(glb, std::uint32_t{2});
  append(glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  append(glb, static_cast<std::uint32_t>(json.size()));
  glb += "JSON" + json;
  append(glb, static_cast<std::uint32_t>(bin.size()));
  glb += std::string("BIN\0", 4) + bin;
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("square.glb", glb), {}, &r);
  EXPECT_EQ(r.format, "glb");
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_NEAR(r.bounds_mm.max().x(), 200, 1e-4);
  EXPECT_NEAR(r.bounds_mm.max().y(), 0, 1e-4);
  EXPECT_NEAR(r.bounds_mm.max().z(), 200, 1e-4);
  EXPECT_NEAR(face_normals(m)(0, 1), -1.0, 1e-6);  // +z turned to -y
}

TEST(MeshIo, WeldKeepsFileOrderAndJoinsSignedZeros) {
  MeshLoadReport r;
  // OFF, not OBJ: assimp's OBJ reader renumbers vertices by face corner.
  const Mesh m = load_mesh(write_bytes("signed_zero.off",
                                       "OFF\n5 2 0\n5 0 0\n0 0 0\n5 5 0\n-0 -0 0\n0 5 -0\n"
                                       "3 0 2 1\n3 3 2 4\n"),
                           {}, &r);
  EXPECT_EQ(r.welded_vertices, 1);
  ASSERT_EQ(m.num_vertices(), 4);
  EXPECT_EQ(m.vertices.row(0), Eigen::RowVector3d(5, 0, 0));
  EXPECT_EQ(m.vertices.row(1), Eigen::RowVector3d(0, 0, 0));
  EXPECT_EQ(m.vertices.row(2), Eigen::RowVector3d(5, 5, 0));
  EXPECT_EQ(m.vertices.row(3), Eigen::RowVector3d(0, 5, 0));
  EXPECT_EQ(m.faces(1, 0), 1);
  EXPECT_EQ(r.boundary_edges, 4);
}

TEST(MeshIo, DegenerateTrianglesAreDroppedAndCounted) {
  auto tris = square(100);
  tris.push_back(Tri{{{0, 0, 0}, {50, 0, 0}, {100, 0, 0}}});  // collinear: zero area
  tris.push_back(Tri{{{0, 0, 0}, {0, 0, 0}, {0, 100, 0}}});   // a repeated corner
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("degenerate.stl", binary_stl(tris, "degenerate")), {}, &r);
  EXPECT_EQ(r.input_triangles, 4);
  EXPECT_EQ(r.dropped_degenerate, 2);
  EXPECT_EQ(m.num_faces(), 2);
  EXPECT_EQ(r.dropped_unreferenced, 1);  // (50, 0, 0) was used by the collinear triangle only
  EXPECT_EQ(m.num_vertices(), 4);
}

TEST(MeshIo, UnitScaleThenFlip) {
  MeshLoadOptions o;
  o.unit_scale = 25.4;
  o.flip = true;
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("inch_square.stl", binary_stl(square(4), "inches")), o, &r);
  EXPECT_DOUBLE_EQ(r.bounds_mm.max().x(), 4 * 25.4);
  EXPECT_DOUBLE_EQ(m.vertices.col(1).maxCoeff(), 4 * 25.4);
  EXPECT_EQ(face_normals(m)(0, 2), -1.0);
  EXPECT_EQ(face_normals(m)(1, 2), -1.0);
}

TEST(MeshIo, OptionsAreValidated) {
  std::string why;
  EXPECT_TRUE(MeshLoadOptions{}.validate(&why));
  for (const double bad : {0.0, -2.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    MeshLoadOptions o;
    o.unit_scale = bad;
    EXPECT_FALSE(o.validate(&why));
    EXPECT_NE(why.find("unit_scale"), std::string::npos) << why;
    try {
      load_mesh(tmp_path("whatever.stl"), o);
      ADD_FAILURE();
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kUsage);
    }
  }
}

TEST(MeshIo, UnitWarnings) {
  MeshLoadReport small, big, fine;
  load_mesh(write_bytes("tiny.stl", binary_stl(square(0.35f), "tiny")), {}, &small);  // 0.5 mm diagonal
  load_mesh(write_bytes("huge.stl", binary_stl(square(1e6f), "huge")), {}, &big);     // 1 km
  load_mesh(write_bytes("fine.stl", binary_stl(square(100), "fine")), {}, &fine);
  ASSERT_EQ(small.warnings.size(), 1u);
  EXPECT_NE(small.warnings[0].find("only 0.35 mm across"), std::string::npos) << small.warnings[0];
  EXPECT_NE(small.warnings[0].find("--units m (350 mm)"), std::string::npos) << small.warnings[0];
  ASSERT_EQ(big.warnings.size(), 1u);
  EXPECT_NE(big.warnings[0].find("not in mm; use --unit-scale"), std::string::npos) << big.warnings[0];
  EXPECT_TRUE(fine.warnings.empty());
  // The warning judges the scaled part.
  MeshLoadOptions o;
  o.unit_scale = 1000;
  MeshLoadReport scaled;
  load_mesh(tmp_path("tiny.stl"), o, &scaled);
  EXPECT_TRUE(scaled.warnings.empty());
}

TEST(MeshIo, UnitWarningsNameTheUnitsThatFit) {
  // Each unit is named when it turns the largest extent into 20 mm – 50 m, metres first.
  auto warning = [](float side, const char* name) {
    MeshLoadReport r;
    load_mesh(write_bytes(name, binary_stl(square(side), "units")), {}, &r);
    return r.warnings.empty() ? std::string() : r.warnings[0];
  };
  const std::string half = warning(0.5f, "half.stl");  // 0.5 m; 12.7 mm in inches, 5 mm in cm
  EXPECT_NE(half.find("--units m (500 mm)"), std::string::npos) << half;
  EXPECT_EQ(half.find("--units in"), std::string::npos) << half;
  EXPECT_EQ(half.find("--units cm"), std::string::npos) << half;
  const std::string fifteen = warning(15, "fifteen.stl");  // 15 m, 381 mm, 150 mm: all three
  EXPECT_LT(fifteen.find("--units m (15000 mm)"), fifteen.find("--units in (381 mm)")) << fifteen;
  EXPECT_LT(fifteen.find("--units in (381 mm)"), fifteen.find("--units cm (150 mm)")) << fifteen;
  const std::string speck = warning(0.01f, "speck.stl");  // 10 mm even in metres: no unit fits
  EXPECT_NE(speck.find("check its units (--units, --unit-scale)"), std::string::npos) << speck;
  EXPECT_EQ(warning(25, "plate25.stl"), "");
  EXPECT_EQ(warning(40000, "hall.stl"), "");  // 40 m
  EXPECT_NE(warning(2e5f, "town.stl").find("larger than any coating cell"), std::string::npos);
}

TEST(MeshIo, TopologyWarnings) {
  // Three triangles on the edge 1-2, and a fourth wound against its neighbour.
  const std::string obj =
      "v 0 0 0\nv 100 0 0\nv 100 100 0\nv 0 100 0\nv 100 0 100\nv 200 0 0\nv 200 100 0\n"
      "f 1 2 3\nf 1 3 4\nf 2 5 3\nf 2 6 3\nf 3 7 6\n";
  MeshLoadReport r;
  load_mesh(write_bytes("nonmanifold.obj", obj), {}, &r);
  EXPECT_EQ(r.non_manifold_edges, 1);
  EXPECT_GE(r.inconsistently_oriented_edges, 1);
  bool nm = false, inc = false;
  for (const auto& w : r.warnings) {
    nm |= w.find("non-manifold") != std::string::npos;
    inc |= w.find("opposite winding") != std::string::npos;
  }
  EXPECT_TRUE(nm);
  EXPECT_TRUE(inc);
}

TEST(MeshIo, StlAndObjWritersRoundTrip) {
  const Mesh m = load_mesh(write_bytes("cube_for_writers.obj", kCubeObj));
  write_stl(tmp_path("written.stl"), m);
  write_obj(tmp_path("written.obj"), m);
  for (const char* name : {"written.stl", "written.obj"}) {
    MeshLoadReport r;
    const Mesh back = load_mesh(tmp_path(name), {}, &r);
    EXPECT_EQ(back.num_faces(), 12) << name;
    EXPECT_EQ(back.num_vertices(), 8) << name;
    EXPECT_EQ(r.boundary_edges, 0) << name;
    EXPECT_EQ(r.inconsistently_oriented_edges, 0) << name;
    EXPECT_NEAR(surface_area(back), 600.0, 1e-9) << name;
  }
  // The binary STL header must not start with "solid".
  std::ifstream in(tmp_path("written.stl"), std::ios::binary);
  std::string head(5, '\0');
  in.read(head.data(), 5);
  EXPECT_NE(head, "solid");
}

// ---- bad input: every case is Error(kInput), one line, naming the file ----

TEST(MeshIoBadInput, MissingFileAndDirectory) {
  expect_input_error(tmp_path("does_not_exist.stl"), "no such file");
  expect_input_error(tmp_path(""), "directory");
}

TEST(MeshIoBadInput, EmptyFile) {
  for (const char* name : {"empty.stl", "empty.ply", "empty.obj", "empty.off", "empty.gltf"})
    expect_input_error(write_bytes(name, ""), "file is empty");
}

TEST(MeshIoBadInput, TruncatedBinaryStl) {
  expect_input_error(write_bytes("truncated.stl", binary_stl(cube(10), "cut", 5)),
                     "file is truncated (expected 12 triangles, found 5)");
  // A header starting with "solid" must not make it pass as ASCII.
  expect_input_error(write_bytes("truncated_solid.stl", binary_stl(cube(10), "solid cut", 5)),
                     "file is truncated (expected 12 triangles, found 5)");
  expect_input_error(write_bytes("short.stl", std::string("\x01\x02\x03", 3)), "not an STL file");
}

TEST(MeshIoBadInput, TruncatedBinaryPly) {
  const std::string full = tmp_path("full.ply");
  write_ply(full, jittered_grid());
  std::ifstream in(full, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Cut in the faces, then in the vertices.
  expect_input_error(write_bytes("truncated_faces.ply", bytes.substr(0, bytes.size() - 13 * 10 - 5)),
                     "file is truncated (expected 40 faces, found 29)");
  const std::size_t header = bytes.find("end_header\n") + 11;
  expect_input_error(write_bytes("truncated_vertices.ply", bytes.substr(0, header + 32 * 7 + 3)),
                     "file is truncated (expected 30 vertices, found 7)");
  expect_input_error(write_bytes("header_only.ply", bytes.substr(0, 40)), "end_header");
}

TEST(MeshIoBadInput, RandomBytes) {
  std::mt19937 rng(12345);
  std::string noise(4096, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xff);
  for (const char* name :
       {"noise.stl", "noise.obj", "noise.ply", "noise.off", "noise.gltf", "noise.glb", "noise.bin", "noise"}) {
    expect_input_error(write_bytes(name, noise), "");
  }
}

TEST(MeshIoBadInput, TextThatIsNotAMesh) {
  const std::string text = "Dear colleague,\nplease find the part attached.\nRegards\n";
  for (const char* name : {"letter.txt", "letter.obj", "letter.stl", "letter.off", "letter.ply", "letter.gltf"}) {
    expect_input_error(write_bytes(name, text), "");
  }
  expect_input_error(write_bytes("words.obj", "Hello world\nGoodbye\n"), "no triangles");
}

TEST(MeshIoBadInput, NonFiniteCoordinates) {
  const std::string ply_head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_input_error(write_bytes("nan.ply", ply_head + "0 0 0\n1 0 0\n0 nan 0\n3 0 1 2\n"),
                     "vertex 2 (numbered from 0) has a non-finite coordinate (0, nan, 0)");
  expect_input_error(write_bytes("inf.ply", ply_head + "0 0 0\n1e999 0 0\n0 1 0\n3 0 1 2\n"), "vertex 1");
  expect_input_error(write_bytes("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n"), "non-finite coordinate");
  expect_input_error(write_bytes("nan.off", "OFF\n3 1 0\n0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n"),
                     "vertex 1 (numbered from 0) has a non-finite coordinate (1, 0, inf)");
  expect_input_error(write_bytes("nan.stl",
                                 "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\n"
                                 "vertex 0 1 0\nendloop\nendfacet\nendsolid x\n"),
                     "non-finite coordinate");
}

TEST(MeshIoBadInput, OutOfRangeIndex) {
  expect_input_error(write_bytes("range.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "property list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
                     "face 0 refers to vertex 3, but there are 3 vertices");
  expect_input_error(write_bytes("negative.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "property list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"),
                     "refers to vertex -1");
  expect_input_error(write_bytes("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
                     "face 0 refers to vertex 7, but there are 3 vertices");
  expect_input_error(write_bytes("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"), "");
}

TEST(MeshIoBadInput, OtherBrokenFiles) {
  expect_input_error(write_bytes("bad_target.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nproperty float target_mm\n"
                                 "element face 1\nproperty list uchar int vertex_indices\n"
                                 "end_header\n0 0 0 1\n1 0 0 -1\n0 1 0 1\n3 0 1 2\n"),
                     "vertex 1 has target_mm -1");
  expect_input_error(write_bytes("no_z.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                 "property float y\nend_header\n0 0\n"),
                     "no property 'z'");
  expect_input_error(write_bytes("word.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                 "property float y\nproperty float z\nend_header\n0 zero 0\n"),
                     "line 8: expected a number for property 'y', found 'zero'");
  expect_input_error(write_bytes("points.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                 "property float y\nproperty float z\nend_header\n0 0 0\n"),
                     "no triangles");
  expect_input_error(write_bytes("truncated.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n"),
                     "file is truncated (expected 2 faces, found 1)");
  expect_input_error(write_bytes("all_degenerate.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n"), "degenerate");
}

// A count larger than the file can hold ends when the bytes do, without allocating for it.
TEST(MeshIoBadInput, HugeCountsAreRefusedAtOnce) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string tri =
      "property float x\nproperty float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  // An element without properties takes no bytes: any count is harmless, 2^64 - 1 included.
  MeshLoadReport r;
  const Mesh m = load_mesh(write_bytes("empty_element.ply",
                                       "ply\nformat ascii 1.0\nelement marker 18446744073709551615\n"
                                       "element vertex 3\n" +
                                           tri + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                           {}, &r);
  EXPECT_EQ(m.num_faces(), 1);
  // An element with properties promising more items than the bytes left could hold.
  std::string bin = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n" + tri;
  for (const float c : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) append(bin, c);
  expect_input_error(write_bytes("huge_vertex.ply", bin), "file is truncated (expected 1000000000 vertices, found 3)");
  expect_input_error(
      write_bytes("huge_ascii.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" +
                                        tri.substr(0, tri.find("element face")) + "element face 4294967295\n" +
                                        tri.substr(tri.find("property list")) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
      "file is truncated (expected 4294967295 faces, found 1)");
  expect_input_error(write_bytes("huge.off", "OFF\n2147483647 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                     "file is truncated (expected 2147483647 vertices, found 4)");
  expect_input_error(write_bytes("huge2.off", "OFF\n9223372036854775807 1 0\n0 0 0\n"), "too many vertices or faces");
  std::string stl = binary_stl(square(10), "huge count");
  const std::uint32_t many = 0xffffffffu;
  std::memcpy(&stl[80], &many, 4);
  expect_input_error(write_bytes("huge_count.stl", stl), "file is truncated (expected 4294967295 triangles, found 2)");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
}

TEST(MeshIoBadInput, GltfOutOfRangeIndexIsAnError) {
  // The square of GltfNodeTransformsAreApplied with index 7 of 4 vertices: assimp would drop the
  // face and say so only in its log.
  const std::string gltf = square_gltf({0, 1, 2, 0, 2, 7}, R"([{"mesh": 0}])");
  expect_input_error(write_bytes("range.gltf", gltf), "some faces refer to vertices that do not exist");
}

// A 20 × 20 grid of 5 mm cells (441 vertices) as ASCII PLY, vertex `v` moved to z.
std::string grid_ply(int v, double z) {
  std::string out =
      "ply\nformat ascii 1.0\nelement vertex 441\nproperty double x\nproperty double y\n"
      "property double z\nelement face 800\nproperty list uchar int vertex_indices\nend_header\n";
  for (int j = 0; j <= 20; ++j)
    for (int i = 0; i <= 20; ++i)
      out += std::to_string(5 * i) + " " + std::to_string(5 * j) + " " + (21 * j + i == v ? std::to_string(z) : "0") +
             "\n";
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 20; ++i) {
      const int a = 21 * j + i;
      out += "3 " + std::to_string(a) + " " + std::to_string(a + 1) + " " + std::to_string(a + 22) + "\n";
      out += "3 " + std::to_string(a) + " " + std::to_string(a + 22) + " " + std::to_string(a + 21) + "\n";
    }
  return out;
}

TEST(MeshIoBadInput, AVertexFarOutsideThePartIsACorruptCoordinate) {
  // 1e11 mm: what a flipped exponent bit makes of a coordinate. Left in, it would make every
  // other triangle "degenerate" against the bounding box and the rest slivers kilometres long.
  expect_input_error(write_bytes("spike.ply", grid_ply(200, 1e11)),
                     "vertex 200 (numbered from 0) at (55, 45, 1e+11) lies 1e+11 units outside the rest of the part, "
                     "which is 100 across: a corrupt coordinate?");
  expect_input_error(write_bytes("spike2.ply", grid_ply(7, -2e4)), "vertex 7 (numbered from 0)");
  // Through assimp (STL, de-indexed) the message names the triangle.
  std::vector<Tri> tris;
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i)
      for (Tri t : square(10)) {
        for (auto& p : t) p[0] += 10.f * i, p[1] += 10.f * j;
        tris.push_back(t);
      }
  tris[57][2][2] = 1e11f;
  expect_input_error(write_bytes("spike.stl", binary_stl(tris, "spike")),
                     "a corner of triangle 57 (numbered from 0) at (80, 30, 99999997952) lies");
  // Five times the part's size away is odd but possible (a bracket on a long arm): it loads.
  const Mesh m = load_mesh(write_bytes("arm.ply", grid_ply(7, 500)));
  EXPECT_EQ(m.num_faces(), 800);
  // A finite coordinate that the unit scale makes infinite.
  MeshLoadOptions o;
  o.unit_scale = 1e307;
  expect_input_error(write_bytes("overflow.ply", grid_ply(7, 50)), "overflows to infinity", o);
}

// ---- real meshes (../shared/data) ----

std::string shared_mesh(const char* name) {
  const fs::path p = fs::path(SPRAYPLAN_SHARED_DATA_DIR) / name;
  return fs::exists(p) ? p.string() : std::string();
}

double timed_load(const std::string& path, MeshLoadReport& r, Mesh& m) {
  const auto t0 = std::chrono::steady_clock::now();
  m = load_mesh(path, {}, &r);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ load     ] %s: %d triangles in %.3f s\n", fs::path(path).filename().c_str(), m.num_faces(), s);
  return s;
}

TEST(MeshIoRealMeshes, FandiskIsClosed) {
  const std::string path = shared_mesh("fandisk.off");
  if (path.empty()) GTEST_SKIP() << "fandisk.off not in " SPRAYPLAN_SHARED_DATA_DIR;
  MeshLoadReport r;
  Mesh m;
  timed_load(path, r, m);
  EXPECT_EQ(m.num_faces(), 12946);
  EXPECT_EQ(m.num_vertices(), 6475);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.inconsistently_oriented_edges, 0);
  // Unitless, 1 across: read as mm, far smaller than a sprayed part, so the loader says which
  // units would make it one.
  EXPECT_NEAR(r.bounds_mm.sizes().maxCoeff(), 1.0, 0.01);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("--units m (1000 mm)"), std::string::npos) << r.warnings[0];
}

TEST(MeshIoRealMeshes, AlstomIsOpen) {
  const std::string path = shared_mesh("ALSTOM_TEST4.off");
  if (path.empty()) GTEST_SKIP() << "ALSTOM_TEST4.off not in " SPRAYPLAN_SHARED_DATA_DIR;
  MeshLoadReport r;
  Mesh m;
  timed_load(path, r, m);
  EXPECT_EQ(m.num_faces(), 2033);
  EXPECT_EQ(r.boundary_edges, 231);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
}

TEST(MeshIoRealMeshes, DtcHullWeldsClosed) {
  const std::string path = shared_mesh("DTC-scaled.stl");
  if (path.empty()) GTEST_SKIP() << "DTC-scaled.stl not in " SPRAYPLAN_SHARED_DATA_DIR;
  MeshLoadReport r;
  Mesh m;
  timed_load(path, r, m);
  EXPECT_EQ(r.input_triangles, 116062);
  EXPECT_EQ(r.input_vertices, 3 * 116062);
  EXPECT_EQ(m.num_faces(), 116062 - r.dropped_degenerate);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.inconsistently_oriented_edges, 0);
  EXPECT_NEAR(r.bounds_mm.sizes().x(), 6.28, 0.01);
  // A 6.3 m hull stored in metres: the warning names --units m first.
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("only 6.28 mm across"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("if it is in metres use --units m (6276 mm)"), std::string::npos) << r.warnings[0];
  // Read in metres it is a hull, and nothing is said.
  MeshLoadOptions metres;
  metres.unit_scale = 1000;
  MeshLoadReport rm;
  load_mesh(path, metres, &rm);
  EXPECT_TRUE(rm.warnings.empty()) << rm.warnings.front();
}

}  // namespace
}  // namespace sprayplan
