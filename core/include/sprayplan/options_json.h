#pragma once
// The plan options' one JSON form (SPEC §6 "parameters": every option in force, so a run can be
// repeated). The same object is report.json's `parameters`, what a worker receives with its job
// over DDS (it solves with the very options the coordinator resolved, through the same
// PlanOptions::hierarchy()), and, beside the command line's long names, what --config and a
// service's job request accept. One table (options_json.cpp) lists every key once, grouped by
// the part of PlanOptions it sets, with the long option of `sprayplan plan` that sets it.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sprayplan/planner.h"

namespace sprayplan {

/// One key of the options' JSON form and how the command line spells it.
struct OptionKey {
  std::string_view key;   // in report.json "parameters"
  std::string_view flag;  // long option of `sprayplan plan` (no dashes); empty: no option sets it
  /// The option is a flag that sets the key to false (--no-crease-guns sets crease_guns false).
  bool inverted = false;
};

/// Every key, in the order report.json writes them.
const std::vector<OptionKey>& option_keys();
/// nullptr for a key that is not one of option_keys().
const OptionKey* find_option_key(std::string_view key);

/// The options in force, defaults resolved (the solver's iteration limits, the strip width, the
/// rounds' solver): options_from_json of it gives the same plan.
nlohmann::ordered_json options_to_json(const PlanOptions& options);

/// Sets the options that `j` names, on top of `options`. Throws Error(kUsage) naming the key
/// (and `source`) for a key that is not one of option_keys() or a value of the wrong type; the
/// caller validates the result.
void options_from_json(const nlohmann::ordered_json& j, PlanOptions& options, const std::string& source);

/// The value of `key` of a parameters object `all` as the command line's option takes it, or
/// nothing where the option must not be given: a key no option sets, Q where it came from the
/// process settings or a calibration, the opening angle from a calibration. `flow_rate_source`
/// "calibration FILE" gives FILE (for --calibration).
std::optional<std::string> option_text(const OptionKey& key, const nlohmann::ordered_json& value,
                                       const nlohmann::ordered_json& all);

}  // namespace sprayplan
