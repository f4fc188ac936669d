#pragma once
// `--config FILE`: a JSON object whose keys are the long option names ("gun-spacing": 4.7) or
// report.json's "parameters" keys ("gun_spacing_mm": 4.7, options_json.h), applied to one
// subcommand after its command line was parsed, so that options given on the command line win;
// an unknown key or a bad value is a usage error naming the key. A run's parameters as a config
// repeat it.

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace sprayplan::cli {

void apply_json_config(CLI::App& command, const std::string& path);
/// The long option (no dashes) and value texts that `key` of the object `all` gives `command`;
/// nothing for a parameters key that no option sets or another key gives (options_json.h
/// option_text). Throws Error(kUsage) naming `where` for a key the command has no option for.
std::optional<std::pair<std::string, std::vector<std::string>>> option_given(CLI::App& command, const std::string& key,
                                                                             const nlohmann::ordered_json& value,
                                                                             const nlohmann::ordered_json& all,
                                                                             const std::string& where);
/// The same from JSON text (a service's job request); `source` names it in messages.
void apply_json_options(CLI::App& command, const std::string& text, const std::string& source);

}  // namespace sprayplan::cli
