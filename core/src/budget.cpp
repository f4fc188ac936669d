#include "sprayplan/budget.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "sprayplan/error.h"
#include "sprayplan/planner.h"

namespace sprayplan {

namespace {

// Bytes per item; budget.h says where each figure comes from.
constexpr double kBytesPerSolvePair = 72;
constexpr double kBytesPerFinalPair = 24;
constexpr double kFixedBytes = 48e6;  // the libraries, Embree's scene, the allocator's slack
constexpr double kBytesPerPoint = 240;
constexpr double kBytesPerGun = 300;
constexpr double kBytesPerTriangle = 250;
constexpr double kBytesPerProbe = 40;  // boundary probes of Turk's mirror: position, edge, hash slot
constexpr double kIndexMax = static_cast<double>(std::numeric_limits<Index>::max());

// Three significant digits, without an exponent below 10^7: "0.65", "161", "321855", "3.22e9".
std::string fmt(double v) {
  char buf[48];
  if (std::isfinite(v) && std::abs(v) >= 1e7) {
    const int e = static_cast<int>(std::floor(std::log10(std::abs(v))));
    std::snprintf(buf, sizeof buf, "%.3ge%d", v / std::pow(10.0, e), e);
  } else {
    std::snprintf(buf, sizeof buf, std::abs(v) >= 100 ? "%.0f" : "%.3g", v);
  }
  return buf;
}

std::string count_text(double n) { return fmt(std::round(n)); }

std::string bytes_text(double b) {
  if (b >= 1e9) return fmt(b / 1e9) + " GB";
  return fmt(b / 1e6) + " MB";
}

double boundary_length(const Mesh& mesh, const MeshTopology& topo) {
  double length = 0;
  for (const auto& e : topo.boundary_edges) length += (mesh.vertices.row(e[0]) - mesh.vertices.row(e[1])).norm();
  return length;
}

// "Name: N kB" lines of /proc files.
double proc_kb(const char* file, const char* key) {
  std::ifstream in(file);
  std::string k;
  double v = -1;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    if (s >> k && k == key && s >> v) return v * 1024;
  }
  return -1;
}

double file_number(const char* path) {
  std::ifstream in(path);
  double v = -1;
  if (!(in >> v)) return -1;  // absent, or "max"
  return v;
}

// Boundary probes of Turk's mirror (sampling.cpp): one every quarter of the repulsion radius
// 2·spacing·√(2/√3) along each boundary edge.
double probes_for(double boundary_mm, double spacing_mm) {
  return boundary_mm / (0.5 * spacing_mm * std::sqrt(2.0 / std::sqrt(3.0)));
}

}  // namespace

BudgetEstimate estimate_budget(const Mesh& mesh, const MeshTopology& topo, const PlanOptions& o) {
  BudgetEstimate b;
  b.area_mm2 = surface_area(mesh);
  b.boundary_mm = boundary_length(mesh, topo);
  b.largest_extent_mm = mesh.num_vertices() > 0 ? bounding_box(mesh).sizes().maxCoeff() : 0;
  b.footprint_radius_mm = o.footprint_radius_mm();
  b.strip_area_mm2 = b.boundary_mm * o.strip_width_mm();
  b.vertices = mesh.num_vertices();
  b.triangles = mesh.num_faces();
  const double s = o.sample_spacing_mm;
  b.samples = std::round(b.area_mm2 / (s * s));
  b.dense_samples = o.dense_factor > 0 ? std::round(b.area_mm2 / (s * s) * o.dense_factor * o.dense_factor) : 0;
  if (o.wls_judge_factor > 0 && o.wls_rounds > 0 && o.solver != SolverKind::kNone)
    b.judge_samples = std::round(b.area_mm2 / (s * s) * o.wls_judge_factor * o.wls_judge_factor);

  const double gun_area = b.area_mm2 + b.strip_area_mm2;
  const double r = o.distance_max_mm * std::tan(o.deposition.opening_angle_deg * std::numbers::pi / 180);
  const double footprint = std::numbers::pi * r * r;
  const int first = o.solver == SolverKind::kNone ? o.levels - 1 : 0;  // "none" lays out the finest level only
  for (int l = first; l < o.levels; ++l) {
    const double g = o.gun_spacing_mm * std::pow(std::sqrt(2.0), o.levels - 1 - l);
    const double guns = gun_area / (g * g);
    const double per_point = std::min(guns, footprint / (g * g));
    b.guns_all_levels += guns;
    b.pairs_total += b.samples * per_point;
    if (l == o.levels - 1) {
      b.guns_finest = guns;
      b.guns_per_footprint = per_point;
    }
  }
  // During the weighted rounds the judge set's pairs are held beside the samples'.
  b.pairs_solve = (b.samples + b.judge_samples) * b.guns_per_footprint;
  const double final_points = std::max({b.samples, b.dense_samples, b.vertices});
  b.pairs_final = final_points * b.guns_per_footprint;
  b.pairs_total += (b.samples + b.dense_samples + b.judge_samples + b.vertices) * b.guns_per_footprint;

  const double probes = probes_for(b.boundary_mm, s) + probes_for(b.boundary_mm, o.gun_spacing_mm);
  const double resident = kFixedBytes + kBytesPerTriangle * b.triangles +
                          kBytesPerPoint * (b.samples + b.dense_samples + b.judge_samples) +
                          kBytesPerGun * b.guns_all_levels + kBytesPerProbe * probes;
  b.bytes = resident + std::max(kBytesPerSolvePair * b.pairs_solve, kBytesPerFinalPair * b.pairs_final);

  if (b.largest_extent_mm < 2 * b.footprint_radius_mm) {
    b.warnings.push_back("the part is " + fmt(b.largest_extent_mm) +
                         " mm across, less than one spray footprint (2R = " + fmt(2 * b.footprint_radius_mm) +
                         " mm): most of the spray misses it and the cover will be poor");
  }
  return b;
}

AvailableMemory available_memory() {
  AvailableMemory m;
  auto consider = [&m](double bytes, const std::string& source) {
    if (bytes < 0) return;
    if (m.bytes < 0 || bytes < m.bytes) m = {bytes, source};
  };
  consider(proc_kb("/proc/meminfo", "MemAvailable:"), "MemAvailable in /proc/meminfo");
  const double cg_max = file_number("/sys/fs/cgroup/memory.max"), cg_cur = file_number("/sys/fs/cgroup/memory.current");
  if (cg_max > 0 && cg_cur >= 0)
    consider(std::max(0.0, cg_max - cg_cur), "the cgroup's memory.max less memory.current");
  rlimit as{};
  if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) {
    const double used = std::max(0.0, proc_kb("/proc/self/status", "VmSize:"));
    consider(std::max(0.0, static_cast<double>(as.rlim_cur) - used),
             "the address-space limit (ulimit -v) less what is in use");
  }
  return m;
}

BudgetEstimate check_budget(const Mesh& mesh, const MeshTopology& topo, const PlanOptions& o) {
  BudgetEstimate b = estimate_budget(mesh, topo, o);
  const double s = o.sample_spacing_mm;
  if (b.samples < kMinimumSamples) {
    throw input_error("the part is too small for the sample spacing: " + fmt(b.area_mm2) + " mm² at --sample-spacing " +
                      fmt(s) + " mm gives about " + count_text(b.samples) + " samples, fewer than the " +
                      count_text(kMinimumSamples) + " a cover needs (use --sample-spacing " +
                      fmt(0.99 * std::sqrt(b.area_mm2 / kMinimumSamples)) + " or less, or check the units)");
  }
  if (b.guns_finest < 1) {
    throw input_error("the part is too small for the gun spacing: " + fmt(b.area_mm2 + b.strip_area_mm2) +
                      " mm² of gun surface at --gun-spacing " + fmt(o.gun_spacing_mm) +
                      " mm holds no gun (lower --gun-spacing, or check the units)");
  }

  // Counts beyond Index: the options' doing, unless the part overflows even at the defaults.
  struct Count {
    const char* what;
    double n;
    const char* option;
  };
  const double probes = probes_for(b.boundary_mm, std::min(s, o.gun_spacing_mm));
  const Count counts[] = {{"samples", b.samples, "--sample-spacing"},
                          {"dense evaluation points", b.dense_samples, "--dense-factor"},
                          {"guns on the finest level", b.guns_finest, "--gun-spacing or --extend-boundary"},
                          {"boundary probes", probes, "--sample-spacing"}};
  PlanOptions defaults;
  defaults.deposition.opening_angle_deg = o.deposition.opening_angle_deg;  // R sets the default strip
  defaults.distance_min_mm = o.distance_min_mm;
  defaults.distance_max_mm = o.distance_max_mm;
  const BudgetEstimate at_defaults = estimate_budget(mesh, topo, defaults);
  const double default_counts[] = {
      at_defaults.samples, at_defaults.dense_samples, at_defaults.guns_finest,
      probes_for(at_defaults.boundary_mm, std::min(defaults.sample_spacing_mm, defaults.gun_spacing_mm))};
  for (std::size_t k = 0; k < std::size(counts); ++k) {
    if (!(counts[k].n > kIndexMax)) continue;
    const std::string figures = count_text(counts[k].n) + " " + counts[k].what + " (an index counts to 2^31 - 1)";
    if (!(default_counts[k] <= kIndexMax)) {
      throw input_error("the part is too large to plan: " + fmt(b.area_mm2) + " mm² of surface, " + fmt(b.boundary_mm) +
                        " mm of boundary, " + fmt(b.largest_extent_mm) + " mm across, would need " + figures +
                        " even at the default densities; a corrupt coordinate, or the wrong units?");
    }
    throw usage_error(std::string(counts[k].option) + " makes " + figures + " on " + fmt(b.area_mm2) +
                      " mm² of surface; raise it");
  }

  const AvailableMemory mem = available_memory();
  if (mem.bytes >= 0 && b.bytes > mem.bytes) {
    // Name the option that moved the estimate most from what the defaults would need.
    const PlanOptions paper;
    const double paper_r =
        paper.distance_max_mm * std::tan(paper.deposition.opening_angle_deg * std::numbers::pi / 180);
    const double paper_gpf = std::numbers::pi * paper_r * paper_r / (o.gun_spacing_mm * o.gun_spacing_mm);
    std::string advice;
    if (b.guns_per_footprint > 4 * paper_gpf) {
      advice = "--opening-angle " + fmt(o.deposition.opening_angle_deg) + " and --distance-max " +
               fmt(o.distance_max_mm) + " put about " + count_text(b.guns_per_footprint) + " guns in each footprint (" +
               count_text(paper_gpf) + " at " + fmt(paper.deposition.opening_angle_deg) + "° and " +
               fmt(paper.distance_max_mm) + " mm): lower them";
    } else if (s < 0.5 * defaults.sample_spacing_mm) {
      advice = "raise --sample-spacing (" + fmt(s) + " mm)";
    } else if (o.gun_spacing_mm < 0.5 * defaults.gun_spacing_mm) {
      advice = "raise --gun-spacing (" + fmt(o.gun_spacing_mm) + " mm)";
    } else if (kBytesPerFinalPair * b.pairs_final > kBytesPerSolvePair * b.pairs_solve && o.dense_factor > 1) {
      advice = "lower --dense-factor (" + fmt(o.dense_factor) + ")";
    } else if (b.strip_area_mm2 > b.area_mm2) {
      advice = "lower --extend-boundary (" + fmt(o.strip_width_mm()) + " mm)";
    } else {
      advice = "raise --sample-spacing and --gun-spacing, or use a machine with more memory";
    }
    throw environment_error(
        "the run would need about " + bytes_text(b.bytes) + " of memory (estimated: " + count_text(b.samples) +
        " samples, " + count_text(b.guns_all_levels) + " guns, " + count_text(std::max(b.pairs_solve, b.pairs_final)) +
        " visible pairs) but " + bytes_text(mem.bytes) + " is available (" + mem.source + "); " + advice);
  }
  return b;
}

void check_gun_budget(const Mesh& mesh, const MeshTopology& topo, const Eigen::VectorXd& distance_mm,
                      const PlanOptions& o) {
  const BudgetEstimate b = estimate_budget(mesh, topo, o);
  if (!(b.area_mm2 > 0) || distance_mm.size() == 0) return;
  const double tan_gamma = std::tan(o.deposition.opening_angle_deg * std::numbers::pi / 180);
  double share = 0;  // Σ_j of the share of a point set gun j sees
  for (Index j = 0; j < distance_mm.size(); ++j) {
    const double r = std::max(distance_mm[j], o.distance_max_mm) * tan_gamma;
    share += std::min(1.0, std::numbers::pi * r * r / b.area_mm2);
  }
  const double points = std::max({b.samples, b.dense_samples, b.vertices});
  const double pairs = share * points;
  const double bytes = kFixedBytes + kBytesPerTriangle * b.triangles + kBytesPerPoint * (b.samples + b.dense_samples) +
                       kBytesPerGun * static_cast<double>(distance_mm.size()) + kBytesPerFinalPair * pairs;
  const AvailableMemory mem = available_memory();
  if (mem.bytes < 0 || bytes <= mem.bytes) return;
  throw environment_error("evaluating the " + count_text(static_cast<double>(distance_mm.size())) + " guns (up to " +
                          fmt(distance_mm.maxCoeff()) + " mm away) would need about " + bytes_text(bytes) +
                          " of memory (" + count_text(pairs) + " visible pairs on " + count_text(points) +
                          " points) but " + bytes_text(mem.bytes) + " is available (" + mem.source +
                          "); far guns see the whole part: bring them closer, or lower --dense-factor (" +
                          fmt(o.dense_factor) + ")");
}

}  // namespace sprayplan
