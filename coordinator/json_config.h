#pragma once
// `--config FILE`: a JSON object whose keys are the long option names ("gun-spacing": 4.7).
// Plugged into CLI11 as its config formatter, so options on the command line win over it and
// an unknown key is an error, exactly as for command-line options.

#include <CLI/CLI.hpp>

namespace sprayplan::cli {

class JsonConfig : public CLI::Config {
 public:
  std::string to_config(const CLI::App* app, bool default_also, bool write_description, std::string prefix) const override;
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;
};

}  // namespace sprayplan::cli
