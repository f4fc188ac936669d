#include "sprayplan/outputs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "mesh_io_internal.h"
#include "process_report.h"
#include "sprayplan/atomic_file.h"
#include "sprayplan/colour_scale.h"
#include "sprayplan/error.h"
#include "sprayplan/options_json.h"
#include "sprayplan/report_html.h"
#include "sprayplan/resident_memory.h"

namespace sprayplan {

namespace {

using json = nlohmann::ordered_json;

}  // namespace

nlohmann::ordered_json error_stats_json(const ErrorStats& s) {
  return {{"mean_abs_rel_error", s.mean_abs_rel_error},
          {"max_abs_rel_error", s.max_abs_rel_error},
          {"p95_abs_rel_error", s.p95_abs_rel_error},
          {"count", s.count}};
}

namespace {

json stats_json(const ErrorStats& s) { return error_stats_json(s); }

json terms_json(const Objective::Terms& t) { return {{"z", t.z}, {"ze", t.ze}, {"zd", t.zd}, {"zt", t.zt}}; }

}  // namespace

nlohmann::ordered_json solver_summary_json(const SolverSummary& s) {
  return {{"solver", s.solver},           {"termination", std::string(termination_name(s.termination))},
          {"iterations", s.iterations},   {"evaluations", s.evaluations},
          {"products", s.products},       {"initial", terms_json(s.initial)},
          {"final", terms_json(s.final)}, {"seconds", s.seconds}};
}

namespace {

json summary_json(const SolverSummary& s) { return solver_summary_json(s); }

void write_samples_csv(const std::string& path, const EvaluatedPoints& e,
                       const std::vector<std::pair<std::string, std::vector<Index>>>& columns) {
  AtomicFile out(path);
  std::FILE* f = out.file();
  const bool masks = std::find(e.masked.begin(), e.masked.end(), 1) != e.masked.end();
  std::string extra;
  for (const auto& c : columns) {
    if (c.second.size() != static_cast<size_t>(e.points.size()))
      throw std::logic_error("samples.csv column " + c.first + " has the wrong length");
    extra += "," + c.first;
  }
  std::fprintf(f, "id,x,y,z,nx,ny,nz,target_mm,thickness_mm,rel_error,interior,boundary_distance_mm,reachable%s%s\n",
               extra.c_str(), masks ? ",masked" : "");
  for (Index i = 0; i < e.points.size(); ++i) {
    const auto& p = e.points.position;
    const auto& n = e.points.normal;
    const double bd = e.boundary_distance_mm[i];
    std::fprintf(f, "%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,", i, p(i, 0), p(i, 1), p(i, 2),
                 n(i, 0), n(i, 1), n(i, 2), e.target_mm[i], e.thickness_mm[i], e.rel_error[i], e.interior[i]);
    if (std::isfinite(bd)) std::fprintf(f, "%.17g", bd);  // empty: farther than R (interior), not computed
    std::fprintf(f, ",%d", static_cast<size_t>(i) < e.reachable.size() ? e.reachable[i] : 1);
    for (const auto& c : columns) std::fprintf(f, ",%d", c.second[static_cast<size_t>(i)]);
    if (masks) std::fprintf(f, ",%d", e.masked[static_cast<size_t>(i)]);
    std::fprintf(f, "\n");
  }
  out.commit();
}

}  // namespace

VertexColors error_colors(const Eigen::VectorXd& e, double scale) {
  VertexColors c(e.size(), 3);
  for (Index i = 0; i < e.size(); ++i) {
    const double x = std::clamp(e[i] / scale, -1.0, 1.0);
    const auto fade = static_cast<std::uint8_t>(std::lround(255 * (1 - std::abs(x))));
    if (x >= 0)
      c.row(i) << 255, fade, fade;
    else
      c.row(i) << fade, fade, 255;
  }
  return c;
}

void write_result_texts(const std::string& dir, const std::string& guns_csv, const std::string& report_json) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw environment_error("cannot create " + dir + ": " + ec.message());
  AtomicFile g(dir + "/guns.csv");
  g.write(guns_csv);
  g.commit();
  AtomicFile j(dir + "/report.json");
  j.write(report_json);
  j.commit();
}

void write_guns_csv(const std::string& path, const GunState& g, const std::vector<std::uint8_t>& on_strip) {
  AtomicFile out(path);
  std::FILE* f = out.file();
  const bool own = g.interval.size() == g.size();
  std::fprintf(f, "id,base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s,gun_x,gun_y,gun_z,on_strip%s\n",
               own ? ",distance_lo_mm,distance_hi_mm" : "");
  const Points pos = g.positions();
  for (Index j = 0; j < g.size(); ++j) {
    std::fprintf(f, "%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d", j, g.base(j, 0),
                 g.base(j, 1), g.base(j, 2), g.direction(j, 0), g.direction(j, 1), g.direction(j, 2), g.distance_mm[j],
                 g.time_s[j], pos(j, 0), pos(j, 1), pos(j, 2),
                 static_cast<size_t>(j) < on_strip.size() ? on_strip[j] : 0);
    if (own) std::fprintf(f, ",%.17g,%.17g", g.interval.lo_mm[j], g.interval.hi_mm[j]);
    std::fprintf(f, "\n");
  }
  out.commit();
}

GunState read_guns_csv(const std::string& path, std::vector<std::uint8_t>* on_strip) {
  std::ifstream in(path);
  if (!in) throw input_error("cannot read gun table '" + path + "': no such readable file");
  std::string line;
  if (!std::getline(in, line)) throw input_error("cannot read gun table '" + path + "': file is empty");
  const auto split = io::split_csv_cells;
  const std::vector<std::string> header = split(line);
  std::map<std::string, size_t> col;
  for (size_t k = 0; k < header.size(); ++k) col[header[k]] = k;
  const char* required[] = {"base_x", "base_y", "base_z", "dir_x", "dir_y", "dir_z", "distance_mm", "time_s"};
  for (const char* r : required)
    if (!col.count(r))
      throw input_error("gun table '" + path + "' line 1: missing column '" + r +
                        "' (the header must name base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s)");
  const bool has_gun = col.count("gun_x") && col.count("gun_y") && col.count("gun_z");
  const bool has_interval = col.count("distance_lo_mm") && col.count("distance_hi_mm");
  std::vector<std::array<double, 2>> intervals;
  std::vector<std::array<double, 8>> rows;
  std::vector<std::array<double, 3>> guns_xyz;
  std::vector<std::uint8_t> strip;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = split(line);
    auto where = [&] { return "gun table '" + path + "' line " + std::to_string(number); };
    auto number_at = [&](const std::string& name) {
      const size_t k = col.at(name);
      if (k >= cells.size()) throw input_error(where() + ": too few columns (no " + name + ")");
      char* end = nullptr;
      const double v = std::strtod(cells[k].c_str(), &end);
      if (cells[k].empty() || *end != '\0')
        throw input_error(where() + ": " + name + " is not a number: '" + io::quote_token(cells[k]) + "'");
      if (!std::isfinite(v)) throw input_error(where() + ": " + name + " is not finite");
      return v;
    };
    std::array<double, 8> r{};
    for (int k = 0; k < 8; ++k) r[k] = number_at(required[k]);
    const double len = std::sqrt(r[3] * r[3] + r[4] * r[4] + r[5] * r[5]);
    if (!(len > 1e-9)) throw input_error(where() + ": the direction (dir_x, dir_y, dir_z) is zero");
    for (int k = 3; k < 6; ++k) r[k] /= len;
    if (r[6] < 0) throw input_error(where() + ": distance_mm must be >= 0, got " + cells[col.at("distance_mm")]);
    if (r[7] < 0) throw input_error(where() + ": time_s must be >= 0, got " + cells[col.at("time_s")]);
    // Beyond these a gun is a typing error or a corrupt file, not a cell's: and positions that far
    // out break the ray caster's single-precision arithmetic (Embree asserts on them).
    constexpr double kMaxCoordinateMm = 1e7, kMaxDistanceMm = 1e5;
    for (int k = 0; k < 3; ++k)
      if (std::abs(r[k]) > kMaxCoordinateMm)
        throw input_error(where() + ": " + required[k] + " " + cells[col.at(required[k])] +
                          " mm is farther than 1e7 mm (10 km) from the origin");
    if (r[6] > kMaxDistanceMm)
      throw input_error(where() + ": distance_mm must be at most 1e5 mm (100 m), got " + cells[col.at("distance_mm")]);
    if (has_gun) {
      const std::array<double, 3> g{number_at("gun_x"), number_at("gun_y"), number_at("gun_z")};
      const double scale = 1e-6 * (1 + std::abs(r[0]) + std::abs(r[1]) + std::abs(r[2]) + r[6]);
      for (int c = 0; c < 3; ++c)
        if (std::abs(g[c] - (r[c] + r[6] * r[3 + c])) > scale)
          throw input_error(where() + ": gun_x/y/z disagree with base + distance_mm·dir");
    }
    if (has_interval) {
      const std::array<double, 2> iv{number_at("distance_lo_mm"), number_at("distance_hi_mm")};
      if (!(iv[0] > 0 && iv[0] <= iv[1]))
        throw input_error(where() + ": distance_lo_mm must be > 0 and <= distance_hi_mm");
      intervals.push_back(iv);
    }
    strip.push_back(col.count("on_strip") && col.at("on_strip") < cells.size() && cells[col.at("on_strip")] == "1");
    rows.push_back(r);
  }
  if (rows.empty()) throw input_error("gun table '" + path + "': no guns (only a header)");
  GunState g;
  const Index n = static_cast<Index>(rows.size());
  g.base.resize(n, 3);
  g.direction.resize(n, 3);
  g.distance_mm.resize(n);
  g.time_s.resize(n);
  for (Index j = 0; j < n; ++j) {
    for (int c = 0; c < 3; ++c) g.base(j, c) = rows[j][c], g.direction(j, c) = rows[j][3 + c];
    g.distance_mm[j] = rows[j][6];
    g.time_s[j] = rows[j][7];
  }
  if (has_interval) {
    g.interval.lo_mm.resize(n);
    g.interval.hi_mm.resize(n);
    for (Index j = 0; j < n; ++j) g.interval.lo_mm[j] = intervals[j][0], g.interval.hi_mm[j] = intervals[j][1];
  }
  if (on_strip) *on_strip = strip;
  return g;
}

void write_outputs(const std::string& dir, const PlanResult& r, const RunInfo& info,
                   const ReportHtmlOptions& html_options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw environment_error("cannot create output folder '" + dir + "': " + ec.message());
  CommitGroup outputs;  // the four files replace an earlier run's together, report.json last
  write_guns_csv(dir + "/guns.csv", r.guns, r.on_strip);
  write_samples_csv(dir + "/samples.csv", r.samples, r.additions.sample_columns);

  if (r.dense.points.size() > 0) write_samples_csv(dir + "/dense.csv", r.dense, {});

  // coating.ply: the coating map (the workpiece with its long edges split, planner.h
  // CoatingMap), coloured by the fixed error classes of colour_scale.h, so that a viewer shows
  // the thickness between the workpiece's own vertices and two runs compare by eye.
  const CoatingMap& map = r.coating_map;
  const bool have_map = map.mesh.num_vertices() > 0 && map.rel_error.size() == map.mesh.num_vertices();
  const Mesh& ply_mesh = have_map ? map.mesh : r.mesh;
  const Eigen::VectorXd& ply_e = have_map ? map.rel_error : r.vertex_rel_error;
  const ColourScale errors = error_scale();
  VertexColors colors(ply_e.size(), 3);
  for (Index i = 0; i < ply_e.size(); ++i) {
    Rgb c = errors.rgb(ply_e[i]);
    if (have_map && map.masked[static_cast<size_t>(i)])
      c = kMaskedColour;
    else if (have_map && !map.reachable[static_cast<size_t>(i)])
      c = kUnreachableColour;
    colors.row(i) << c[0], c[1], c[2];
  }
  PlyWriteOptions po;
  po.colors = &colors;
  Eigen::VectorXd reachable_column;
  if (have_map) {
    reachable_column.resize(map.mesh.num_vertices());
    for (Index i = 0; i < reachable_column.size(); ++i) reachable_column[i] = map.reachable[static_cast<size_t>(i)];
    write_ply(dir + "/coating.ply", ply_mesh,
              {{"thickness_mm", &map.thickness_mm},
               {"target_mm", &map.target_mm},
               {"rel_error", &map.rel_error},
               {"reachable", &reachable_column}},
              po);
  } else {
    write_ply(dir + "/coating.ply", ply_mesh,
              {{"thickness_mm", &r.vertex_thickness_mm},
               {"target_mm", &r.vertex_target_mm},
               {"rel_error", &r.vertex_rel_error}},
              po);
  }
  const ReportHtmlSummary html = write_report_html(dir, r, info, html_options);

  json rep;
  rep["sprayplan_version"] = SPRAYPLAN_VERSION;
  rep["command"] = info.command;
  rep["command_line"] = info.command_line;
  rep["units"] = "mm";
  rep["workpiece"] = {{"path", info.workpiece},
                      {"format", info.load.format},
                      {"triangles", r.mesh.num_faces()},
                      {"vertices", r.mesh.num_vertices()},
                      {"area_mm2", r.surface_area_mm2},
                      {"boundary_loops", r.topology.boundary_loops.size()},
                      {"boundary_edges", r.topology.boundary_edges.size()},
                      {"non_manifold_edges", r.topology.non_manifold_edges},
                      {"welded_vertices", info.load.welded_vertices},
                      {"dropped_degenerate_triangles", info.load.dropped_degenerate},
                      {"per_vertex_target", r.mesh.has_target()},
                      {"warnings", info.load.warnings}};
  if (!info.guns_input.empty()) rep["guns_input"] = info.guns_input;
  {
    json runs = json::array();
    for (const auto& [b, e] : r.orientation.flipped_face_runs) runs.push_back({b, e});
    rep["orientation"] = {
        {"rule",
         "per component: winding made consistent; closed components turned so that normals point out of the "
         "material (ray parity); open sheets keep the side most of their area faced; then --flip reverses all. "
         "flipped_face_runs are [begin, end) face indices, in the order the faces are read and cleaned "
         "(coating.ply has the faces as coated)"},
        {"components", r.orientation.components},
        {"closed_components", r.orientation.closed_components},
        {"turned_components", r.orientation.turned_components},
        {"non_orientable_edges", r.orientation.non_orientable_edges},
        {"flipped_faces", r.orientation.flipped_faces},
        {"flipped_face_runs", runs}};
  }
  const DepositionModel& m = *r.model;
  rep["deposition"] = {
      {"opening_angle_deg", m.opening_angle_deg()},
      {"flow_rate_mm3_per_s", m.flow_rate()},
      {"model",
       "A_i = Q * sum_j f_ij * t_j; f_ij = v_ij * cos(theta_imp) * H(theta) * zeta(theta_imp) / |r|^2, r = s_i - g_j, "
       "g_j = b_j + d_j * n_j, theta = angle(r, -n_j), cos(theta_imp) = -(r . m_i)/|r|, m_i the normal of the face "
       "holding s_i; f = 0 when theta > opening angle or cos(theta_imp) <= 0; H and zeta by linear interpolation in "
       "degrees of the tables below"},
      {"profile", {{"theta_deg", m.profile_theta_deg()}, {"h_per_sr", m.profile_h_per_sr()}}},
      {"efficiency", {{"impact_deg", m.efficiency_impact_deg()}, {"zeta", m.efficiency_zeta()}}},
      {"profile_integral", m.profile_integral()},
      {"flow_rate_source", flow_rate_source_json(r.options, m.flow_rate())}};
  rep["visibility"] = {{"backend", r.visibility_backend},
                       {"description", r.visibility_description},
                       {"hit_tolerance_mm", VisibilityOptions{}.hit_tolerance_mm},
                       {"rule",
                        "v_ij = 1 when theta <= opening angle, cos(theta_imp) > 0 and the segment from g_j to s_i "
                        "crosses no workpiece triangle (hits within hit_tolerance_mm of s_i ignored); no length "
                        "limit; guns at their final distances; the boundary strip occludes nothing; a point is "
                        "reachable when, for some gun j, it lies inside the cone with apex b_j + distance_hi_mm*n_j "
                        "(the union of the cones over the interval), faces the gun at distance_lo_mm or "
                        "distance_hi_mm, the segment from the gun's final position to it is clear, and f_ij at one of "
                        "five evenly spaced distances over [distance_lo_mm, distance_hi_mm] or at distance_mm is at "
                        "least parameters.min_reach_pct percent of H(0)*zeta(0)/d_mid^2 (d_mid: the middle of "
                        "[distance_min_mm, distance_max_mm]); min_reach_pct 0: any such pair"}};
  json stats = {{"all", stats_json(r.samples.all)},
                {"interior", stats_json(r.samples.inner)},
                {"interior_definition_mm", r.options.footprint_radius_mm()}};
  if (r.dense.points.size() > 0)
    stats["dense"] = {{"all", stats_json(r.dense.all)},
                      {"interior", stats_json(r.dense.inner)},
                      {"spacing_mm", r.options.sample_spacing_mm / r.options.dense_factor}};
  stats["away_from_creases"] = {{"all", stats_json(r.samples.away_from_creases)},
                                {"band_mm", r.options.footprint_radius_mm()},
                                {"crease_angle_deg", r.options.crease_angle_deg},
                                {"crease_edges", r.creases.size()}};
  if (r.dense.points.size() > 0) stats["dense"]["away_from_creases"] = stats_json(r.dense.away_from_creases);
  stats["statistics_over"] =
      "reachable points only: a point that no gun can coat at min_reach_pct of the nominal rate from anywhere in "
      "its admissible interval is counted in 'reachability' and never averaged in";
  rep["stats"] = stats;
  auto reach_json = [&](const EvaluatedPoints& e) {
    return json{{"points", e.points.size()},
                {"unreachable", e.unreachable},
                {"unreachable_area_share", e.unreachable_share()},
                {"unreachable_area_mm2", e.unreachable_share() * r.surface_area_mm2}};
  };
  rep["reachability"] = {{"samples", reach_json(r.samples)}};
  rep["recomputation_check"] = {
      {"points", r.recompute.points},
      {"max_abs_diff_over_target", r.recompute.max_abs_diff_over_target},
      {"worst_sample", r.recompute.worst_point},
      {"method", "every gun tried per point, std::acos, own table interpolation, robust ray cast"}};
  if (r.dense.points.size() > 0) rep["reachability"]["dense"] = reach_json(r.dense);
  {
    auto far_json = [](const EvaluatedPoints& e) {
      return json{
          {"pairs", e.far_pairs},
          {"share_of_pairs", e.pairs > 0 ? static_cast<double>(e.far_pairs) / static_cast<double>(e.pairs) : 0.0},
          {"share_of_deposit", e.far_share_of_deposit}};
    };
    rep["far_pairs"] = {{"beyond_mm", r.options.far_pair_mm()},
                        {"rule",
                         "pairs whose gun, at its final distance, stands farther than beyond_mm (twice "
                         "distance_max_mm) from the point; share_of_deposit: their thickness summed over the "
                         "points, over all the pairs' (the cone has no length limit, SPEC §2)"},
                        {"samples", far_json(r.samples)}};
    if (r.dense.points.size() > 0) rep["far_pairs"]["dense"] = far_json(r.dense);
  }
  {
    json levels_adm = json::array();
    Index dropped = 0, shortened = 0;
    for (const AdmissibilitySummary& a : r.admissibility) {
      levels_adm.push_back({{"placed", a.guns},
                            {"dropped", a.dropped},
                            {"shortened", a.shortened},
                            {"reaimed", a.reaimed},
                            {"seconds", a.seconds}});
      dropped += a.dropped;
      shortened += a.shortened;
    }
    const AdmissibilitySummary finest = r.admissibility.empty() ? AdmissibilitySummary{} : r.admissibility.back();
    rep["admissibility"] = {
        {"rule",
         "gun j may stand at b_j + d*n_j for d in [distance_lo_mm, distance_hi_mm] (guns.csv): the segment from b_j to "
         "the gun crosses no triangle and no triangle comes within clearance_mm of the gun; a gun with no such d "
         "along its smoothed direction is re-aimed (tilted up to max_tilt_deg in 15-degree rings, the least tilt "
         "with room and then the longest interval wins; guns.csv "
         "dir is the direction it stands in) or dropped"},
        {"clearance_mm", r.options.clearance_mm},
        {"finest_dropped", finest.dropped},
        {"finest_shortened", finest.shortened},
        {"finest_reaimed", finest.reaimed},
        {"dropped_all_levels", dropped},
        {"shortened_all_levels", shortened},
        {"per_level", levels_adm}};
  }
  rep["counts"] = {{"samples", r.samples.points.size()},
                   {"guns", r.guns.size()},
                   {"triangles", r.mesh.num_faces()},
                   {"dense_samples", r.dense.points.size()},
                   {"visible_pairs", r.samples.pairs},
                   {"guns_per_level", r.level_sizes},
                   {"guns_on_strip", std::count(r.on_strip.begin(), r.on_strip.end(), 1)}};
  rep["totals"] = {{"spray_time_s", r.total_spray_time_s},
                   {"sprayed_volume_mm3", m.flow_rate() * r.total_spray_time_s},
                   {"deposited_volume_mm3", r.deposited_volume_mm3},
                   {"transfer_efficiency", r.transfer_efficiency},
                   {"strip_width_mm", r.strip_width_mm},
                   {"strip_area_mm2", r.strip_area_mm2}};
  if (r.guns.size() > 0)
    rep["guns"] = {
        {"distance_mm",
         {{"min", r.guns.distance_mm.minCoeff()},
          {"mean", r.guns.distance_mm.mean()},
          {"max", r.guns.distance_mm.maxCoeff()}}},
        {"time_s",
         {{"min", r.guns.time_s.minCoeff()}, {"mean", r.guns.time_s.mean()}, {"max", r.guns.time_s.maxCoeff()}}}};
  json timings = json::object();
  double total = 0;
  for (const auto& [name, s] : r.timings_s) {
    timings[name] = s;
    total += s;
  }
  timings["total"] = total;
  rep["timings_s"] = timings;
  json peaks = json::object();
  for (const auto& [name, mib] : r.peak_resident_mib) peaks[name] = mib;
  peaks["process"] = peak_resident_mib();
  rep["peak_resident_mib"] = peaks;

  json history = json::array(), levels = json::array(), wls = json::array();
  for (const LevelReport& l : r.hierarchy.levels) {
    levels.push_back({{"level", l.level},
                      {"spacing_mm", l.spacing_mm},
                      {"guns", l.guns},
                      {"pairs", l.pairs},
                      {"unreached_samples", l.unreached_samples},
                      {"candidates", l.visibility.candidates},
                      {"transfer_scale", l.transfer_scale},
                      {"global_correction", l.global_correction},
                      {"initial_time_s", l.initial_time_s},
                      {"correction", summary_json(l.correction)},
                      {"solve", summary_json(l.solve)},
                      {"polish", summary_json(l.polish)},
                      {"seconds", l.seconds}});
    history.push_back({{"level", l.level}, {"phase", "solve"}, {"z", l.solve.history}});
    if (!l.polish.history.empty())
      history.push_back({{"level", l.level}, {"phase", "polish"}, {"z", l.polish.history}});
  }
  for (const WlsRound& w : r.hierarchy.wls) {
    wls.push_back({{"round", w.round},
                   {"solve", summary_json(w.solve)},
                   {"interior_mean_abs_rel_error", w.interior_mean_abs_rel_error},
                   {"interior_max_abs_rel_error", w.interior_max_abs_rel_error},
                   {"judged_on", w.judged_apart ? "judge set" : "samples"}});
    if (w.round > 0)
      history.push_back(
          {{"level", r.hierarchy.levels.back().level}, {"phase", "wls"}, {"round", w.round}, {"z", w.solve.history}});
  }
  rep["objective_history"] = history;
  rep["solver"] = {{"levels", levels},
                   {"wls_rounds", wls},
                   {"kept_wls_round", r.hierarchy.kept_round},
                   {"pair_evaluations", r.hierarchy.pair_evaluations},
                   {"jacobian_pair_passes", r.hierarchy.jacobian_pair_passes}};
  rep["parameters"] = options_to_json(r.options);
  rep["quality"] = quality_json(r);
  if (r.mesh.has_mask()) rep["masks"] = masks_json(r);
  for (const auto& [name, section] : r.additions.report_sections) rep[name] = section;
  {
    json classes = json::array();
    for (size_t k = 0; k < errors.colours.size(); ++k)
      classes.push_back({{"from_pct", k == 0 ? json(nullptr) : json(100 * errors.bounds[k - 1])},
                         {"to_pct", k == errors.bounds.size() ? json(nullptr) : json(100 * errors.bounds[k])},
                         {"color", hex(errors.colours[k])}});
    rep["coating_ply"] = {
        {"vertices", ply_mesh.num_vertices()},
        {"triangles", ply_mesh.num_faces()},
        {"max_edge_mm", map.max_edge_mm},
        {"subdivision_complete", map.complete},
        {"rule",
         "the workpiece with every edge longer than max_edge_mm split at its midpoint (no new "
         "geometry); its first vertices are the workpiece's; each vertex evaluated like a sample with "
         "the vertex normal; colours: the fixed relative-error classes below (red thicker, blue "
         "thinner), unreachable and masked surface apart"},
        {"color_classes_rel_error", classes},
        {"color_unreachable", hex(kUnreachableColour)},
        {"color_masked", hex(kMaskedColour)}};
    const ColourScale thick = report_thickness_scale(r);
    rep["report_html"] = {{"file", "report.html"},
                          {"bytes", html.bytes},
                          {"pictures", html.pictures},
                          {"renderer", html.renderer},
                          {"images", html.images},
                          {"render_s", html.render_s},
                          {"thickness_scale_um", {{"from", 1000 * thick.lo}, {"to", 1000 * thick.hi}}},
                          {"error_scale_pct_bounds", [&] {
                             json b = json::array();
                             for (double x : errors.bounds) b.push_back(100 * x);
                             return b;
                           }()}};
    if (r.dense.points.size() > 0) rep["dense_csv"] = {{"file", "dense.csv"}, {"points", r.dense.points.size()}};
  }
  rep["warnings"] = r.warnings;

  const std::string path = dir + "/report.json";
  AtomicFile out(path);
  std::FILE* f = out.file();
  const std::string text = rep.dump(2);
  std::fwrite(text.data(), 1, text.size(), f);
  std::fputc('\n', f);
  out.commit();
  outputs.commit();
}

void write_outputs(const std::string& dir, const PlanResult& r, const RunInfo& info) {
  write_outputs(dir, r, info, ReportHtmlOptions{});
}

}  // namespace sprayplan
