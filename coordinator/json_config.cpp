#include "json_config.h"

#include <nlohmann/json.hpp>
#include <sstream>

namespace sprayplan::cli {

std::string JsonConfig::to_config(const CLI::App* app, bool default_also, bool, std::string) const {
  nlohmann::json j = nlohmann::json::object();
  for (const CLI::Option* opt : app->get_options({})) {
    if (opt->get_lnames().empty() || !opt->get_configurable()) continue;
    const std::string name = opt->get_lnames()[0];
    if (opt->count() > 0) j[name] = opt->as<std::string>();
    else if (default_also && !opt->get_default_str().empty()) j[name] = opt->get_default_str();
  }
  return j.dump(2);
}

std::vector<CLI::ConfigItem> JsonConfig::from_config(std::istream& input) const {
  nlohmann::json j;
  try {
    input >> j;
  } catch (const nlohmann::json::exception& e) {
    throw CLI::ConversionError("config file is not valid JSON: " + std::string(e.what()));
  }
  if (!j.is_object()) throw CLI::ConversionError("config file must hold one JSON object of option names and values");
  std::vector<CLI::ConfigItem> out;
  for (auto it = j.begin(); it != j.end(); ++it) {
    CLI::ConfigItem item;
    item.name = it.key();
    const nlohmann::json& v = it.value();
    auto text = [](const nlohmann::json& x) -> std::string {
      if (x.is_string()) return x.get<std::string>();
      if (x.is_boolean()) return x.get<bool>() ? "true" : "false";
      if (x.is_number_integer()) return std::to_string(x.get<long long>());
      if (x.is_number()) {
        std::ostringstream o;
        o.precision(17);
        o << x.get<double>();
        return o.str();
      }
      throw CLI::ConversionError("config value must be a string, number or boolean, got " + x.dump());
    };
    if (v.is_array()) {
      for (const auto& x : v) item.inputs.push_back(text(x));
    } else {
      item.inputs.push_back(text(v));
    }
    out.push_back(std::move(item));
  }
  return out;
}

}  // namespace sprayplan::cli
