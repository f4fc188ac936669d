#include "sprayplan/keep_out.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/surface_query.h"

namespace sprayplan {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

KeepOut::KeepOut() = default;
KeepOut::~KeepOut() = default;
KeepOut::KeepOut(KeepOut&&) noexcept = default;
KeepOut& KeepOut::operator=(KeepOut&&) noexcept = default;

void KeepOut::add_box(const Eigen::AlignedBox3d& box) { boxes_.push_back(box); }

void KeepOut::add_mesh(const Mesh& closed) { query_ = std::make_unique<SurfaceQuery>(closed); }

Index KeepOut::mesh_triangles() const { return query_ ? query_->mesh().num_faces() : 0; }

bool KeepOut::contains(const Eigen::Vector3d& p) const {
  for (const auto& b : boxes_)
    if (b.contains(p)) return true;
  // An odd number of crossings towards +z (a slightly skewed axis, so that the ray misses the
  // edges of axis-aligned CAD meshes).
  return query_ && query_->crossings(p, Eigen::Vector3d(1e-3, 2e-3, 1).normalized(), 0) % 2 == 1;
}

double KeepOut::entry(const Eigen::Vector3d& o, const Eigen::Vector3d& dir, double t_max) const {
  double best = kInf;
  for (const auto& b : boxes_) {
    // Slabs: the ray is inside on [t0, t1].
    double t0 = 0, t1 = t_max;
    for (int k = 0; k < 3 && t0 <= t1; ++k) {
      if (std::abs(dir[k]) < 1e-300) {
        if (o[k] < b.min()[k] || o[k] > b.max()[k]) t0 = kInf;
        continue;
      }
      double a = (b.min()[k] - o[k]) / dir[k], c = (b.max()[k] - o[k]) / dir[k];
      if (a > c) std::swap(a, c);
      t0 = std::max(t0, a), t1 = std::min(t1, c);
    }
    if (t0 <= t1) best = std::min(best, t0);
  }
  if (query_) {
    if (contains(o)) return 0;
    best = std::min(best, query_->first_hit(o, dir, 0, t_max));
  }
  return best <= t_max ? best : kInf;
}

KeepOut KeepOut::load(const std::string& path, double unit_scale) {
  KeepOut k;
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext != ".json") {
    MeshLoadOptions lo;
    lo.unit_scale = unit_scale;
    const Mesh mesh = load_mesh(path, lo);
    if (!build_topology(mesh).closed())
      throw input_error("keep-out mesh '" + path +
                        "' is not closed: its inside is undefined (give closed solids or boxes)");
    k.add_mesh(mesh);
    return k;
  }
  std::ifstream in(path);
  if (!in) throw input_error("cannot read keep-out file '" + path + "': no such readable file");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false, true);
  if (j.is_discarded() || !j.is_object() || !j.contains("boxes") || !j["boxes"].is_array())
    throw input_error("keep-out file '" + path +
                      "': expected {\"boxes\": [{\"min\": [x, y, z], \"max\": [x, y, z]}, ...]}");
  int n = 0;
  for (const auto& b : j["boxes"]) {
    auto corner = [&](const char* key) {
      Eigen::Vector3d v;
      if (!b.is_object() || !b.contains(key) || !b[key].is_array() || b[key].size() != 3)
        throw input_error("keep-out file '" + path + "' box " + std::to_string(n) + ": '" + key +
                          "' must be [x, y, z] in mm");
      for (int c = 0; c < 3; ++c) {
        if (!b[key][static_cast<size_t>(c)].is_number() || !std::isfinite(b[key][static_cast<size_t>(c)].get<double>()))
          throw input_error("keep-out file '" + path + "' box " + std::to_string(n) + ": '" + key +
                            "' holds a non-number");
        v[c] = b[key][static_cast<size_t>(c)].get<double>();
      }
      return v;
    };
    const Eigen::Vector3d lo = corner("min"), hi = corner("max");
    if (!(lo.array() < hi.array()).all())
      throw input_error("keep-out file '" + path + "' box " + std::to_string(n) +
                        ": min must be below max on every axis");
    k.add_box(Eigen::AlignedBox3d(lo, hi));
    ++n;
  }
  if (n == 0) throw input_error("keep-out file '" + path + "': no boxes");
  return k;
}

}  // namespace sprayplan
