#include "json_config.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sprayplan/error.h"

namespace sprayplan::cli {

namespace {

std::string as_text(const nlohmann::json& x, const std::string& where) {
  if (x.is_string()) return x.get<std::string>();
  if (x.is_boolean()) return x.get<bool>() ? "true" : "false";
  if (x.is_number_integer()) return std::to_string(x.get<long long>());
  if (x.is_number()) {
    std::ostringstream o;
    o.precision(17);
    o << x.get<double>();
    return o.str();
  }
  throw usage_error(where + ": the value must be a string, number or boolean, got " + x.dump());
}

}  // namespace

void apply_json_config(CLI::App& command, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw usage_error("cannot read config file '" + path + "'");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw usage_error("config file '" + path + "' is not valid JSON: " + std::string(e.what()));
  }
  if (!j.is_object()) throw usage_error("config file '" + path + "' must hold one JSON object of option names and values");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string where = "config file '" + path + "' key '" + it.key() + "'";
    CLI::Option* opt = command.get_option_no_throw("--" + it.key());
    if (!opt || it.key() == "config")
      throw usage_error(where + ": no such option of 'sprayplan " + command.get_name() + "'");
    if (opt->count() > 0) continue;  // given on the command line: that wins
    try {
      if (it.value().is_array()) {
        for (const auto& x : it.value()) opt->add_result(as_text(x, where));
      } else {
        opt->add_result(as_text(it.value(), where));
      }
      opt->run_callback();
    } catch (const CLI::Error& e) {
      throw usage_error(where + ": " + e.what());
    }
  }
}

}  // namespace sprayplan::cli
