#include "process_report.h"

namespace sprayplan {

using json = nlohmann::ordered_json;

json flow_rate_source_json(const PlanOptions& o, double q) {
  json j = {{"source", o.deposition.flow_source}, {"flow_rate_mm3_per_s", q}};
  if (o.process.given())
    j.update({{"feed_rate_ml_per_min", o.process.feed_rate_ml_per_min},
              {"solids_volume_fraction", o.process.solids_volume_fraction},
              {"transfer_efficiency", o.process.transfer_efficiency},
              {"formula", "Q = feed_rate_ml_per_min * 1000/60 * solids_volume_fraction * transfer_efficiency"}});
  return j;
}

namespace {

json band_json(const ToleranceBand& b) {
  return {{"inside", b.inside}, {"above", b.above}, {"below", b.below}, {"points", b.points}, {"area_mm2", b.area_mm2}};
}

json deposit_json(const MaskDeposit& m) {
  return {{"points", m.points},
          {"area_mm2", m.area_mm2},
          {"mean_um", m.mean_um},
          {"max_um", m.max_um},
          {"p95_um", m.p95_um},
          {"above_tolerance_share", m.above_tolerance},
          {"deposited_volume_mm3", m.volume_mm3}};
}

}  // namespace

json quality_json(const PlanResult& r) {
  const PlanOptions& o = r.options;
  json q = {
      {"tolerance_pct", o.tolerance_pct},
      {"rule",
       "area shares of the reachable coated surface with |A - S| <= tolerance * S (inside), A above or below; "
       "each point of an even (Turk) distribution stands for the same area; masked and unreachable surface apart"},
      {"samples", band_json(r.samples.band)}};
  if (r.dense.points.size() > 0) q["dense"] = band_json(r.dense.band);
  const double sprayed = r.model->flow_rate() * r.total_spray_time_s;
  json material = {{"sprayed_volume_mm3", sprayed},
                   {"deposited_volume_mm3", r.deposited_volume_mm3},
                   {"deposited_on_mask_volume_mm3", (r.dense.points.size() > 0 ? r.dense : r.samples).mask.volume_mm3},
                   {"note", "dried film volumes: Q is the film rate at normal impact (report.json deposition)"}};
  if (o.density_g_per_cm3 > 0)
    material.update({{"density_g_per_cm3", o.density_g_per_cm3},
                     {"sprayed_g", grams(sprayed, o.density_g_per_cm3)},
                     {"deposited_g", grams(r.deposited_volume_mm3, o.density_g_per_cm3)}});
  q["material"] = material;
  return q;
}

json masks_json(const PlanResult& r) {
  json m = {{"source",
             r.options.mask.mesh_path.empty() ? std::string("PLY vertex property 'mask'") : r.options.mask.mesh_path},
            {"tolerance_um", r.options.mask.tolerance_um},
            {"rule",
             "a sample is masked where the interpolated vertex mask is >= 0.5; its target is 0 and its term in Z_e is "
             "w * (e_mask * S_mean / tolerance)^2 * (A / S_mean)^2 with e_mask = 3 (a deposit of the tolerance weighs "
             "like missing three times the target); no gun stands on masked surface; masked samples are left out of "
             "every error statistic and of reachability; the objective also sees rim_samples masked samples on the "
             "mask's rim (rim_spacing * the sample spacing apart), where the deposit is largest; they are not in "
             "'samples' below, and the dense set judges the result between them"},
            {"rim_samples", r.mask_rim_samples},
            {"rim_spacing_mm", r.options.mask.rim_spacing * r.options.sample_spacing_mm},
            {"guns_on_mask_removed", r.guns_on_mask},
            {"samples", deposit_json(r.samples.mask)}};
  if (r.dense.points.size() > 0) m["dense"] = deposit_json(r.dense.mask);
  auto stats = [](const ErrorStats& e) {
    return json{{"mean_abs_rel_error", e.mean_abs_rel_error},
                {"max_abs_rel_error", e.max_abs_rel_error},
                {"p95_abs_rel_error", e.p95_abs_rel_error},
                {"count", e.count}};
  };
  m["ramp_band_mm"] = r.options.mask_band_mm();
  m["beyond_ramp_band"] = {
      {"rule", "coated reachable points farther than ramp_band_mm (2 d_max tan gamma) from the mask's rim"},
      {"samples", stats(r.samples.beyond_mask_band)}};
  if (r.dense.points.size() > 0) m["beyond_ramp_band"]["dense"] = stats(r.dense.beyond_mask_band);
  return m;
}

}  // namespace sprayplan
