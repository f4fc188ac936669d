#pragma once
// The output contract of SPEC §6: guns.csv, samples.csv, report.json, coating.ply, written so
// that anyone with the mesh, guns.csv and report.json can recompute every thickness: positions,
// distances and times with 17 significant digits, and the deposition tables exactly as used.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sprayplan/coating.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/planner.h"

namespace sprayplan {

/// What the run was: for report.json.
struct RunInfo {
  std::string command;       // "plan" or "evaluate"
  std::string workpiece;     // the input path
  std::string command_line;  // as typed
  MeshLoadReport load;
  std::string guns_input;  // evaluate: the gun file
};

struct ReportHtmlOptions;

/// Writes the files into `dir` (created if missing): the four of SPEC §6, dense.csv (the dense
/// evaluation points, samples.csv's columns) and report.html with its PNGs (report_html.h).
/// Error(kEnvironment) when it cannot.
void write_outputs(const std::string& dir, const PlanResult& result, const RunInfo& info,
                   const ReportHtmlOptions& html);
void write_outputs(const std::string& dir, const PlanResult& result, const RunInfo& info);

/// The gun table of SPEC §6 (columns found by name; id and gun_x/y/z optional, gun_x/y/z
/// checked against base + distance·dir; `on_strip` optional). Directions are renormalised.
/// Error(kInput) naming the file and line for anything unreadable or inconsistent.
GunState read_guns_csv(const std::string& path, std::vector<std::uint8_t>* on_strip = nullptr);

void write_guns_csv(const std::string& path, const GunState& guns, const std::vector<std::uint8_t>& on_strip);
/// A job's result as a client receives it (service result topic): guns.csv, then report.json last,
/// each atomically, into `dir` (created). Error(kEnvironment) when the folder cannot be made.
void write_result_texts(const std::string& dir, const std::string& guns_csv, const std::string& report_json);

/// Red for too thick, blue for too thin, white on target; |e| ≥ scale saturates.
/// report.json's forms of error statistics ({mean_abs_rel_error, max_abs_rel_error,
/// p95_abs_rel_error, count}) and of a solve's summary, for sections that callers add
/// (PlanResult::additions).
nlohmann::ordered_json error_stats_json(const ErrorStats& stats);
nlohmann::ordered_json solver_summary_json(const SolverSummary& summary);

VertexColors error_colors(const Eigen::VectorXd& rel_error, double scale);

}  // namespace sprayplan
