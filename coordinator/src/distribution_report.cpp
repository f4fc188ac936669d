#include "sprayplan/dist/distribution_report.h"

#include <cstdio>

#include "sprayplan/outputs.h"

namespace sprayplan::dist {

namespace {

using json = nlohmann::ordered_json;

std::string fixed(const char* format, double v) {
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

std::string pct(double e) { return fixed("%.3f", 100 * e); }

}  // namespace

void add_to_outputs(DistributedResult& r) {
  const DistributionReport& dr = r.distribution;
  OutputAdditions& out = r.additions;
  out = {};
  if (dr.patches <= 0) return;
  json patches = json::array();
  for (const PatchReport& p : dr.patch)
    patches.push_back({{"patch", p.patch_id},
                       {"worker", p.worker},
                       {"attempts", p.attempts},
                       {"owned_samples", p.owned_samples},
                       {"halo_samples", p.halo_samples},
                       {"owned_guns", p.owned_guns},
                       {"halo_guns", p.halo_guns},
                       {"area_mm2", p.area_mm2},
                       {"pairs", p.pairs},
                       {"solve_s", p.solve_s},
                       {"round_trip_s", p.round_trip_s},
                       {"task_bytes", p.task_bytes},
                       {"result_bytes", p.result_bytes},
                       {"objective", p.objective},
                       {"stats_owned", error_stats_json(p.owned)}});
  json section = {{"transport", dr.transport},
                  {"job_id", dr.job_id},
                  {"job_key", dr.job_key},
                  {"patches", dr.patches},
                  {"patches_reused", dr.patches_reused},
                  {"workers", dr.workers},
                  {"partition",
                   {{"method", "METIS k-way, area-weighted dual graph"},
                    {"imbalance", dr.partition_imbalance},
                    {"edge_cut", dr.partition_edge_cut}}},
                  {"reassignments", dr.reassignments},
                  {"duplicate_results", dr.duplicate_results},
                  {"rejected_messages", dr.rejected_messages},
                  {"timings_s",
                   {{"setup", dr.setup_s},
                    {"decomposition", dr.decomposition_s},
                    {"patches", dr.patches_s},
                    {"global_descent", dr.global_descent_s},
                    {"waiting_for_workers", dr.worker_wait_s}}},
                  {"job_bytes", dr.job_bytes},
                  {"global_descent", solver_summary_json(dr.global)},
                  {"global_descent_scope", {{"free_guns", dr.reconciled_guns}, {"samples", dr.reconciled_samples}}},
                  {"global_wls_rounds",
                   [&] {
                     json a = json::array();
                     for (const WlsRound& w : dr.global_wls)
                       a.push_back({{"round", w.round},
                                    {"solve", solver_summary_json(w.solve)},
                                    {"interior_max_abs_rel_error", w.interior_max_abs_rel_error},
                                    {"judged_on", w.judged_apart ? "judge set" : "samples"}});
                     return a;
                   }()},
                  {"global_kept_round", dr.global_kept_round},
                  {"seam_band", error_stats_json(dr.seam_band)},
                  {"per_patch", patches}};
  out.report_sections.emplace_back("distribution", std::move(section));

  if (dr.sample_patch.size() == static_cast<size_t>(r.samples.points.size()) &&
      dr.sample_seam_band.size() == dr.sample_patch.size()) {
    out.sample_columns.emplace_back("patch", dr.sample_patch);
    out.sample_columns.emplace_back("seam_band",
                                    std::vector<Index>(dr.sample_seam_band.begin(), dr.sample_seam_band.end()));
    out.sample_region = dr.sample_patch;
    out.region_caption = "Patches from the front (colours in turn: patch 0 first)";
    out.region_file = "patches_front.png";
  }

  if (!dr.coarse.solve.history.empty())
    out.convergence.emplace_back("coarse level (coordinator)", dr.coarse.solve.history);
  out.convergence.emplace_back("global descent", dr.global.history);
  for (const WlsRound& w : dr.global_wls)
    if (w.round > 0) out.convergence.emplace_back("global weighted round " + std::to_string(w.round), w.solve.history);

  OutputAdditions::Table t;
  t.title = "Patches (" + std::to_string(dr.patches) + " patches, " + std::to_string(dr.workers) + " workers, " +
            dr.transport + ")";
  t.note = "Reassignments " + std::to_string(dr.reassignments) + ", duplicate results " +
           std::to_string(dr.duplicate_results) + ", seam band mean / max error " +
           pct(dr.seam_band.mean_abs_rel_error) + " / " + pct(dr.seam_band.max_abs_rel_error) + " %.";
  t.columns = {"patch",    "colour", "worker",  "attempts",     "owned samples", "halo samples", "owned guns",
               "area mm²", "pairs",  "solve s", "round trip s", "mean |e| %",    "max |e| %"};
  for (const PatchReport& p : dr.patch) {
    t.rows.push_back({std::to_string(p.patch_id), p.worker, std::to_string(p.attempts), std::to_string(p.owned_samples),
                      std::to_string(p.halo_samples), std::to_string(p.owned_guns), fixed("%.0f", p.area_mm2),
                      std::to_string(p.pairs), fixed("%.2f", p.solve_s), fixed("%.2f", p.round_trip_s),
                      pct(p.owned.mean_abs_rel_error), pct(p.owned.max_abs_rel_error)});
    t.row_region.push_back(p.patch_id);
  }
  out.tables.push_back(std::move(t));
}

}  // namespace sprayplan::dist
