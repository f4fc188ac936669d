#include "sprayplan/options_json.h"

#include <functional>
#include <limits>
#include <type_traits>

#include "sprayplan/error.h"

namespace sprayplan {

namespace {

using json = nlohmann::ordered_json;

struct Entry {
  OptionKey name;
  std::function<json(const PlanOptions&)> get;
  std::function<void(const json&, PlanOptions&, const std::string&)> set;
  /// Written only where this holds (null: always): the process settings when Q came from them,
  /// the distribution when the run was cut into patches.
  std::function<bool(const PlanOptions&)> written;
};

std::string excerpt(const json& v) {
  const std::string text = v.dump(-1, ' ', true, json::error_handler_t::replace);
  return text.size() > 60 ? text.substr(0, 60) + "..." : text;
}

template <class T>
T read_value(const json& v, const std::string& where) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw usage_error(where + " must be true or false, got " + excerpt(v));
    return v.get<bool>();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw usage_error(where + " must be a string, got " + excerpt(v));
    return v.get<std::string>();
  } else if constexpr (std::is_integral_v<T>) {
    constexpr auto most = static_cast<std::uint64_t>(std::numeric_limits<T>::max());
    constexpr auto least = static_cast<std::int64_t>(std::numeric_limits<T>::min());
    bool fits = false;
    if (v.is_number_unsigned())
      fits = v.get<std::uint64_t>() <= most;
    else if (v.is_number_integer())
      fits = v.get<std::int64_t>() >= least &&
             (v.get<std::int64_t>() < 0 || static_cast<std::uint64_t>(v.get<std::int64_t>()) <= most);
    if (!fits) throw usage_error(where + " must be an integer in range, got " + excerpt(v));
    return v.is_number_unsigned() ? static_cast<T>(v.get<std::uint64_t>()) : static_cast<T>(v.get<std::int64_t>());
  } else {
    if (!v.is_number()) throw usage_error(where + " must be a number, got " + excerpt(v));
    return v.get<T>();
  }
}

/// A member read and written as it is; `access` returns a reference to it for a const or a
/// mutable PlanOptions.
template <class Access>
Entry field(std::string_view key, std::string_view flag, Access access, bool inverted = false) {
  using T = std::decay_t<decltype(access(std::declval<PlanOptions&>()))>;
  return {{key, flag, inverted},
          [access](const PlanOptions& o) { return json(access(o)); },
          [access](const json& v, PlanOptions& o, const std::string& where) { access(o) = read_value<T>(v, where); },
          nullptr};
}

SolverKind read_solver(const json& v, const std::string& where, bool none_allowed) {
  const std::string name = read_value<std::string>(v, where);
  const auto kind = parse_solver(name);
  if (!kind || (!none_allowed && *kind == SolverKind::kNone))
    throw usage_error(where + " must be lbfgsb, gauss-newton, descent" + (none_allowed ? " or none" : "") + ", got '" +
                      name + "'");
  return *kind;
}

bool process_given(const PlanOptions& o) { return o.process.given(); }
bool distributed(const PlanOptions& o) { return o.distribution.distributed(); }
// `sprayplan coordinator` and the service have no in-process workers: no key, so that their
// report's parameters repeat the job through either.
bool in_process_workers(const PlanOptions& o) { return o.distribution.workers > 0; }

const std::vector<Entry>& entries() {
  static const std::vector<Entry> table = [] {
    std::vector<Entry> t;
    // Sampling and the gun surface.
    t.push_back(field(
        "target_mm", "target", [](auto& o) -> auto& { return o.target_mm; }));
    t.push_back(field(
        "sample_spacing_mm", "sample-spacing", [](auto& o) -> auto& { return o.sample_spacing_mm; }));
    t.push_back(field(
        "gun_spacing_mm", "gun-spacing", [](auto& o) -> auto& { return o.gun_spacing_mm; }));
    t.push_back(field(
        "levels", "levels", [](auto& o) -> auto& { return o.levels; }));
    t.push_back(field(
        "distance_min_mm", "distance-min", [](auto& o) -> auto& { return o.distance_min_mm; }));
    t.push_back(field(
        "distance_max_mm", "distance-max", [](auto& o) -> auto& { return o.distance_max_mm; }));
    t.push_back(field(
        "clearance_mm", "clearance", [](auto& o) -> auto& { return o.clearance_mm; }));
    t.push_back(field(
        "max_tilt_deg", "max-tilt", [](auto& o) -> auto& { return o.max_tilt_deg; }));
    t.push_back(field(
        "crease_angle_deg", "crease-angle", [](auto& o) -> auto& { return o.crease_angle_deg; }));
    t.push_back(field(
        "crease_directions", "crease-directions", [](auto& o) -> auto& { return o.crease_directions; }));
    t.push_back(field(
        "crease_guns", "no-crease-guns", [](auto& o) -> auto& { return o.crease_guns; }, true));
    t.push_back(field(
        "crease_strips", "no-crease-strips", [](auto& o) -> auto& { return o.crease_strips; }, true));
    t.push_back(field(
        "warn_above_pct", "warn-above", [](auto& o) -> auto& { return o.warn_above_pct; }));
    t.push_back(field(
        "min_reach_pct", "min-reach", [](auto& o) -> auto& { return o.min_reach_pct; }));
    // The deposition model (DepositionOptions).
    t.push_back(field(
        "opening_angle_deg", "opening-angle", [](auto& o) -> auto& { return o.deposition.opening_angle_deg; }));
    t.push_back(field(
        "flow_rate_mm3_per_s", "flow-rate", [](auto& o) -> auto& { return o.deposition.flow_rate_mm3_per_s; }));
    t.push_back(field(
        "profile_samples", "", [](auto& o) -> auto& { return o.deposition.profile_samples; }));
    t.push_back(field(
        "profile_csv", "profile-csv", [](auto& o) -> auto& { return o.deposition.profile_csv; }));
    t.push_back(field(
        "efficiency_csv", "efficiency-csv", [](auto& o) -> auto& { return o.deposition.efficiency_csv; }));
    // The objective.
    t.push_back(field(
        "cd", "cd", [](auto& o) -> auto& { return o.cd; }));
    t.push_back(field(
        "ct", "ct", [](auto& o) -> auto& { return o.ct; }));
    t.push_back(field(
        "neighbour_angle_deg", "neighbour-angle", [](auto& o) -> auto& { return o.neighbour_angle_deg; }));
    // The solver, with the defaults that depend on it resolved.
    t.push_back(
        {{"solver", "solver", false},
         [](const PlanOptions& o) { return json(std::string(solver_name(o.solver))); },
         [](const json& v, PlanOptions& o, const std::string& where) { o.solver = read_solver(v, where, true); },
         nullptr});
    t.push_back(
        {{"max_iterations", "max-iterations", false},
         [](const PlanOptions& o) { return json(o.hierarchy().solver.max_iterations); },
         [](const json& v, PlanOptions& o, const std::string& where) { o.max_iterations = read_value<int>(v, where); },
         nullptr});
    t.push_back({{"relative_decrease", "relative-decrease", false},
                 [](const PlanOptions& o) { return json(o.hierarchy().solver.relative_decrease); },
                 [](const json& v, PlanOptions& o, const std::string& where) {
                   o.relative_decrease = read_value<double>(v, where);
                 },
                 nullptr});
    t.push_back(field(
        "wls_rounds", "wls-rounds", [](auto& o) -> auto& { return o.wls_rounds; }));
    t.push_back(field(
        "wls_judge_factor", "wls-judge", [](auto& o) -> auto& { return o.wls_judge_factor; }));
    t.push_back(field(
        "wls_max_iterations", "wls-iterations", [](auto& o) -> auto& { return o.wls_max_iterations; }));
    t.push_back({{"coarse_polish_iterations", "coarse-polish", false},
                 [](const PlanOptions& o) { return json(o.hierarchy().coarse_polish_iterations); },
                 [](const json& v, PlanOptions& o, const std::string& where) {
                   o.coarse_polish_iterations = read_value<int>(v, where);
                 },
                 nullptr});
    t.push_back(
        {{"wls_solver", "wls-solver", false},
         [](const PlanOptions& o) { return json(std::string(solver_name(o.wls_solver_kind()))); },
         [](const json& v, PlanOptions& o, const std::string& where) { o.wls_solver = read_solver(v, where, false); },
         nullptr});
    t.push_back({{"coarse_max_iterations", "coarse-iterations", false},
                 [](const PlanOptions& o) { return json(o.hierarchy().coarse_max_iterations); },
                 [](const json& v, PlanOptions& o, const std::string& where) {
                   o.coarse_max_iterations = read_value<int>(v, where);
                 },
                 nullptr});
    t.push_back(field(
        "cg_max_iterations", "cg-iterations", [](auto& o) -> auto& { return o.cg_max_iterations; }));
    t.push_back(field(
        "cg_tolerance", "cg-tolerance", [](auto& o) -> auto& { return o.cg_tolerance; }));
    t.push_back(field(
        "visibility", "visibility", [](auto& o) -> auto& { return o.visibility; }));
    t.push_back({{"extend_boundary_mm", "extend-boundary", false},
                 [](const PlanOptions& o) { return json(o.strip_width_mm()); },
                 [](const json& v, PlanOptions& o, const std::string& where) {
                   o.extend_boundary_mm = read_value<double>(v, where);
                 },
                 nullptr});
    t.push_back(field(
        "seed", "seed", [](auto& o) -> auto& { return o.seed; }));
    t.push_back(field(
        "turk_iterations", "turk-iterations", [](auto& o) -> auto& { return o.turk_iterations; }));
    t.push_back(field(
        "dense_factor", "dense-factor", [](auto& o) -> auto& { return o.dense_factor; }));
    t.push_back(field(
        "flip", "flip", [](auto& o) -> auto& { return o.flip; }));
    t.push_back(field(
        "orient", "keep-orientation", [](auto& o) -> auto& { return o.orient; }, true));
    // The whole factor from the file's units to mm, --units folded in: a repeat gives it alone.
    t.push_back(field(
        "unit_scale", "unit-scale", [](auto& o) -> auto& { return o.unit_scale; }));
    t.push_back(field(
        "file_units", "", [](auto& o) -> auto& { return o.units; }));
    // Where Q came from, and the process settings (ProcessSettings) when they gave it.
    t.push_back(field(
        "flow_rate_source", "calibration", [](auto& o) -> auto& { return o.deposition.flow_source; }));
    for (Entry e :
         {field(
              "feed_rate_ml_per_min", "feed-rate", [](auto& o) -> auto& { return o.process.feed_rate_ml_per_min; }),
          field(
              "solids_volume_fraction", "solids", [](auto& o) -> auto& { return o.process.solids_volume_fraction; }),
          field(
              "transfer_efficiency_input", "transfer-efficiency",
              [](auto& o) -> auto& { return o.process.transfer_efficiency; })}) {
      e.written = process_given;
      t.push_back(e);
    }
    // The quality sheet, masks (MaskOptions) and keep-out volumes.
    t.push_back(field(
        "tolerance_pct", "tolerance", [](auto& o) -> auto& { return o.tolerance_pct; }));
    t.push_back(field(
        "density_g_per_cm3", "density", [](auto& o) -> auto& { return o.density_g_per_cm3; }));
    t.push_back(field(
        "mask_tolerance_um", "mask-tolerance-um", [](auto& o) -> auto& { return o.mask.tolerance_um; }));
    t.push_back(field(
        "mask_mesh", "mask", [](auto& o) -> auto& { return o.mask.mesh_path; }));
    t.push_back(field(
        "mask_mesh_distance_mm", "", [](auto& o) -> auto& { return o.mask.mesh_distance_mm; }));
    t.push_back(field(
        "mask_rim_spacing", "", [](auto& o) -> auto& { return o.mask.rim_spacing; }));
    t.push_back(field(
        "keep_out", "keep-out", [](auto& o) -> auto& { return o.keep_out; }));
    // The cut into patches (DistributionOptions), for a distributed run.
    for (Entry e : {field(
                        "workers", "workers", [](auto& o) -> auto& { return o.distribution.workers; }),
                    field(
                        "patches", "patches", [](auto& o) -> auto& { return o.distribution.patches; }),
                    field(
                        "overlap", "overlap", [](auto& o) -> auto& { return o.distribution.overlap; }),
                    field(
                        "global_iterations", "global-iterations",
                        [](auto& o) -> auto& { return o.distribution.global_iterations; }),
                    field(
                        "global_wls_rounds", "", [](auto& o) -> auto& { return o.distribution.global_wls_rounds; })}) {
      e.written = e.name.key == "workers" ? in_process_workers : distributed;
      t.push_back(e);
    }
    return t;
  }();
  return table;
}

const Entry* find_entry(std::string_view key) {
  for (const Entry& e : entries())
    if (e.name.key == key) return &e;
  return nullptr;
}

}  // namespace

const std::vector<OptionKey>& option_keys() {
  static const std::vector<OptionKey> keys = [] {
    std::vector<OptionKey> k;
    for (const Entry& e : entries()) k.push_back(e.name);
    return k;
  }();
  return keys;
}

const OptionKey* find_option_key(std::string_view key) {
  const Entry* e = find_entry(key);
  return e ? &e->name : nullptr;
}

json options_to_json(const PlanOptions& o) {
  json j = json::object();
  for (const Entry& e : entries())
    if (!e.written || e.written(o)) j[std::string(e.name.key)] = e.get(o);
  return j;
}

void options_from_json(const json& j, PlanOptions& o, const std::string& source) {
  if (!j.is_object()) throw usage_error(source + " must be one JSON object of option names and values");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const Entry* e = find_entry(it.key());
    if (!e) throw usage_error(source + ": no such option '" + it.key() + "'");
    e->set(it.value(), o, source + " key '" + it.key() + "'");
  }
}

std::optional<std::string> option_text(const OptionKey& key, const json& value, const json& all) {
  if (key.flag.empty()) return std::nullopt;
  // Empty is every file option's default: nothing to give.
  if (value.is_string() && value.get<std::string>().empty()) return std::nullopt;
  const std::string source = all.contains("flow_rate_source") && all["flow_rate_source"].is_string()
                                 ? all["flow_rate_source"].get<std::string>()
                                 : std::string("--flow-rate");
  const std::string calibration = "calibration ";
  const bool calibrated = source.rfind(calibration, 0) == 0;
  if (key.key == "flow_rate_source") {
    if (!calibrated) return std::nullopt;
    return source.substr(calibration.size());
  }
  // Q is the option only where it was given as one (its default needs nothing); a calibration
  // also gives the opening angle and the profile.
  if (key.key == "flow_rate_mm3_per_s" && source != "--flow-rate") return std::nullopt;
  if ((key.key == "opening_angle_deg" || key.key == "profile_csv") && calibrated) return std::nullopt;
  if (value.is_boolean()) return (value.get<bool>() != key.inverted) ? "true" : "false";
  if (value.is_string()) return value.get<std::string>();
  return value.dump();
}

}  // namespace sprayplan
