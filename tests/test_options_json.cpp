// The plan options' one JSON form (options_json.h): report.json "parameters", the DDS job's
// settings and the second spelling of --config.
#include <gtest/gtest.h>

#include <set>

#include "sprayplan/error.h"
#include "sprayplan/options_json.h"

namespace sprayplan {
namespace {

using json = nlohmann::ordered_json;

/// Options with every field away from its default, all valid together.
PlanOptions unusual() {
  PlanOptions o;
  o.target_mm = 0.08;
  o.sample_spacing_mm = 3.9;
  o.gun_spacing_mm = 4.4;
  o.levels = 2;
  o.distance_min_mm = 30;
  o.distance_max_mm = 70;
  o.clearance_mm = 12;
  o.max_tilt_deg = 30;
  o.crease_angle_deg = 50;
  o.crease_directions = true;
  o.crease_guns = false;
  o.crease_strips = false;
  o.min_reach_pct = 5;
  o.warn_above_pct = 12;
  o.deposition.opening_angle_deg = 20;
  o.deposition.flow_rate_mm3_per_s = 61;
  o.deposition.profile_samples = 600;
  o.deposition.flow_source = "--flow-rate";
  o.process.feed_rate_ml_per_min = 120;
  o.process.solids_volume_fraction = 0.45;
  o.process.transfer_efficiency = 0.8;
  o.tolerance_pct = 7;
  o.density_g_per_cm3 = 1.4;
  o.mask.tolerance_um = 8;
  o.mask.mesh_distance_mm = 0.7;
  o.mask.rim_spacing = 0.3;
  o.cd = 4;
  o.ct = 6;
  o.neighbour_angle_deg = 33;
  o.solver = SolverKind::kGaussNewton;
  o.max_iterations = 17;
  o.coarse_max_iterations = 4;
  o.coarse_polish_iterations = 12;
  o.wls_solver = SolverKind::kDescent;
  o.cg_max_iterations = 9;
  o.cg_tolerance = 0.05;
  o.relative_decrease = 3e-5;
  o.wls_rounds = 2;
  o.wls_max_iterations = 33;
  o.wls_judge_factor = 2;
  o.visibility = "egl";
  o.extend_boundary_mm = 11.5;
  o.seed = 12345678901234ULL;
  o.turk_iterations = 25;
  o.dense_factor = 3;
  o.orient = false;
  o.flip = true;
  o.unit_scale = 25.4;
  o.units = "in";
  o.distribution.workers = 3;
  o.distribution.patches = 5;
  o.distribution.overlap = 2;
  o.distribution.global_iterations = 7;
  o.distribution.global_wls_rounds = 1;
  o.distribution.reconcile = "seam";
  return o;
}

PlanOptions read(const json& j) {
  PlanOptions o;
  options_from_json(j, o, "test");
  return o;
}

TEST(OptionsJson, TheFormReadsBackToTheSameOptions) {
  const PlanOptions o = unusual();
  std::string why;
  ASSERT_TRUE(o.validate(&why)) << why;
  const json j = options_to_json(o);
  const PlanOptions back = read(j);
  EXPECT_EQ(options_to_json(back), j);
  // The derived settings a worker solves with are the same.
  const HierarchyOptions a = o.hierarchy(), b = back.hierarchy();
  EXPECT_EQ(b.solver.kind, SolverKind::kGaussNewton);
  EXPECT_EQ(b.solver.max_iterations, a.solver.max_iterations);
  EXPECT_EQ(b.solver.relative_decrease, a.solver.relative_decrease);
  EXPECT_EQ(b.coarse_max_iterations, 4);
  EXPECT_EQ(b.coarse_polish_iterations, 12);
  EXPECT_EQ(b.wls_solver, SolverKind::kDescent);
  EXPECT_EQ(b.wls_relative_decrease, a.wls_relative_decrease);
  EXPECT_EQ(b.reach_min_fraction, 0.05);
  EXPECT_EQ(b.objective.neighbour_max_angle_deg, 33);
  EXPECT_EQ(back.seed, 12345678901234ULL);
  EXPECT_EQ(back.unit_scale, 25.4);
  EXPECT_EQ(back.units, "in");
  EXPECT_EQ(back.distribution.patches, 5);
  EXPECT_EQ(back.distribution.global_wls_rounds, 1);
  EXPECT_EQ(back.mask.rim_spacing, 0.3);
}

TEST(OptionsJson, DefaultsAreWrittenResolved) {
  PlanOptions o;
  const json j = options_to_json(o);
  EXPECT_EQ(j["max_iterations"], 200);  // L-BFGS-B's
  EXPECT_EQ(j["relative_decrease"], 1e-5);
  EXPECT_EQ(j["wls_solver"], "lbfgsb");
  EXPECT_EQ(j["coarse_polish_iterations"], 0);  // only after Gauss–Newton
  EXPECT_DOUBLE_EQ(j["extend_boundary_mm"].get<double>(), o.footprint_radius_mm());
  // A local run has no cut; Q from no process settings.
  EXPECT_FALSE(j.contains("patches"));
  EXPECT_FALSE(j.contains("feed_rate_ml_per_min"));
  o.solver = SolverKind::kGaussNewton;
  EXPECT_EQ(options_to_json(o)["max_iterations"], 20);
  EXPECT_EQ(options_to_json(o)["coarse_max_iterations"], 5);
}

TEST(OptionsJson, EveryKeyReadsAndWritesItsOwnField) {
  // Each key changed alone comes back changed, and no other key moves: a table entry that read
  // one member and wrote another would show here.
  const PlanOptions base = unusual();
  const json j0 = options_to_json(base);
  std::set<std::string> seen;
  for (const OptionKey& k : option_keys()) {
    const std::string key(k.key);
    EXPECT_TRUE(seen.insert(key).second) << "twice: " << key;
    ASSERT_TRUE(j0.contains(key)) << key;
    json changed = j0[key];
    if (changed.is_boolean())
      changed = !changed.get<bool>();
    else if (changed.is_number_unsigned())
      changed = changed.get<std::uint64_t>() + 1;
    else if (changed.is_number_integer())
      changed = changed.get<std::int64_t>() + 1;
    else if (changed.is_number())
      changed = changed.get<double>() * 1.01;
    else if (key == "solver")
      changed = "lbfgsb";
    else if (key == "wls_solver")
      changed = "gauss-newton";
    else if (key == "visibility")
      changed = "embree";
    else if (key == "file_units")
      changed = "cm";
    else
      changed = changed.get<std::string>() + "x";
    PlanOptions o = base;
    options_from_json(json{{key, changed}}, o, "test");
    const json j = options_to_json(o);
    for (auto it = j0.begin(); it != j0.end(); ++it) {
      // The solver's own defaults follow it.
      const bool follows =
          key == "solver" && (it.key() == "max_iterations" || it.key() == "relative_decrease" ||
                              it.key() == "coarse_polish_iterations" || it.key() == "coarse_max_iterations");
      if (it.key() == key) {
        EXPECT_EQ(j[it.key()], changed) << key;
      } else if (!follows) {
        EXPECT_EQ(j[it.key()], it.value()) << "setting " << key << " moved " << it.key();
      }
    }
  }
  EXPECT_EQ(seen.size(), j0.size());
}

TEST(OptionsJson, BadKeysAndValuesNameTheKey) {
  PlanOptions o;
  const auto fails = [&](const json& j, const std::string& needle) {
    try {
      options_from_json(j, o, "the job");
      ADD_FAILURE() << "accepted " << j.dump();
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kUsage);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  fails(json{{"gun_spacing", 4}}, "no such option 'gun_spacing'");
  fails(json{{"levels", 2.5}}, "'levels' must be an integer");
  fails(json{{"levels", 1e12}}, "'levels' must be an integer");
  fails(json{{"seed", -1}}, "'seed' must be an integer");
  fails(json{{"cd", "five"}}, "'cd' must be a number");
  fails(json{{"flip", 1}}, "'flip' must be true or false");
  fails(json{{"solver", "newton"}}, "'solver' must be lbfgsb");
  fails(json{{"wls_solver", "none"}}, "'wls_solver' must be lbfgsb, gauss-newton, descent,");
  fails(json::array(), "one JSON object");
}

TEST(OptionsJson, OptionTextIsWhatTheCommandLineTakes) {
  const auto text = [](const std::string& key, const json& all) {
    return option_text(*find_option_key(key), all[key], all);
  };
  const json j = options_to_json(unusual());
  EXPECT_EQ(text("crease_guns", j), "true");  // crease_guns false: --no-crease-guns given
  EXPECT_EQ(text("orient", j), "true");       // orient false: --keep-orientation
  EXPECT_EQ(text("flip", j), "true");
  EXPECT_EQ(text("seed", j), "12345678901234");
  EXPECT_EQ(text("solver", j), "gauss-newton");
  EXPECT_EQ(text("flow_rate_mm3_per_s", j), "61.0");
  EXPECT_FALSE(text("file_units", j));       // unit_scale carries the factor
  EXPECT_FALSE(text("profile_samples", j));  // no option sets it
  EXPECT_FALSE(text("profile_csv", j));      // empty: nothing to give
  json calibrated = j;
  calibrated["flow_rate_source"] = "calibration /x/calibration.json";
  EXPECT_EQ(text("flow_rate_source", calibrated), "/x/calibration.json");
  EXPECT_FALSE(text("flow_rate_mm3_per_s", calibrated));
  EXPECT_FALSE(text("opening_angle_deg", calibrated));
  json defaulted = j;
  defaulted["flow_rate_source"] = "default";
  EXPECT_FALSE(text("flow_rate_mm3_per_s", defaulted));
  EXPECT_FALSE(text("flow_rate_source", defaulted));
}

}  // namespace
}  // namespace sprayplan
