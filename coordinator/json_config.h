#pragma once
// `--config FILE`: a JSON object whose keys are the long option names ("gun-spacing": 4.7),
// applied to one subcommand after its command line was parsed, so that options given on the
// command line win; an unknown key or a bad value is a usage error naming the key.

#include <CLI/CLI.hpp>
#include <string>

namespace sprayplan::cli {

void apply_json_config(CLI::App& command, const std::string& path);
/// The same from JSON text (a service's job request); `source` names it in messages.
void apply_json_options(CLI::App& command, const std::string& text, const std::string& source);

}  // namespace sprayplan::cli
