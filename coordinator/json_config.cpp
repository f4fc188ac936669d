#include "json_config.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sprayplan/error.h"
#include "sprayplan/options_json.h"

namespace sprayplan::cli {

namespace {

// An options file is one object of scalars and arrays of scalars: depth 2. Deeper nesting is
// refused while parsing, before it can exhaust the stack in the recursive dump or destruction
// of the value.
constexpr int kMaxDepth = 8;

// A value for a message: short and printable, however long or binary the file.
std::string excerpt(const nlohmann::ordered_json& x) {
  const std::string text = x.dump(-1, ' ', true, nlohmann::ordered_json::error_handler_t::replace);
  constexpr std::size_t kMax = 60;
  return text.size() > kMax ? text.substr(0, kMax) + "..." : text;
}

// nlohmann quotes what it last read, which in a binary file is anything: printable, and short.
std::string printable(const std::string& text) {
  constexpr std::size_t kMax = 160;
  std::string out;
  for (const char c : text.substr(0, kMax))
    out += static_cast<unsigned char>(c) < ' ' || static_cast<unsigned char>(c) >= 127 ? '?' : c;
  return text.size() > kMax ? out + "..." : out;
}

std::string as_text(const nlohmann::ordered_json& x, const std::string& where) {
  if (x.is_string()) return x.get<std::string>();
  if (x.is_boolean()) return x.get<bool>() ? "true" : "false";
  if (x.is_number_integer()) return std::to_string(x.get<long long>());
  if (x.is_number()) {
    std::ostringstream o;
    o.precision(17);
    o << x.get<double>();
    return o.str();
  }
  throw usage_error(where + ": the value must be a string, number or boolean, got " + excerpt(x));
}

}  // namespace

std::optional<std::pair<std::string, std::vector<std::string>>> option_given(CLI::App& command, const std::string& key,
                                                                             const nlohmann::ordered_json& value,
                                                                             const nlohmann::ordered_json& all,
                                                                             const std::string& where) {
  const auto no_such = [&] {
    return usage_error(where + ": no such option of 'sprayplan " + command.get_name() + "'");
  };
  if (key == "config") throw no_such();
  if (command.get_option_no_throw("--" + key)) {
    std::vector<std::string> texts;
    if (value.is_array())
      for (const auto& x : value) texts.push_back(as_text(x, where));
    else
      texts.push_back(as_text(value, where));
    if (texts.empty()) throw usage_error(where + ": an empty array gives the option no value");
    return std::make_pair(key, texts);
  }
  // report.json's spelling of the options (options_json.h): a run repeats from its parameters.
  const OptionKey* k = find_option_key(key);
  if (!k) throw no_such();
  if (value.is_array() || value.is_object() || value.is_null())
    throw usage_error(where + ": the value must be a string, number or boolean, got " + excerpt(value));
  const std::optional<std::string> text = option_text(*k, value, all);
  if (!text) return std::nullopt;  // recorded only, or given by another of the keys
  const std::string flag(k->flag);
  // An option that this command does not take (--workers of a service's request) is not silently
  // dropped.
  if (!command.get_option_no_throw("--" + flag))
    throw usage_error(where + " (--" + flag + "): no such option of 'sprayplan " + command.get_name() + "'");
  return std::make_pair(flag, std::vector<std::string>{*text});
}

void apply_json_config(CLI::App& command, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw usage_error("cannot read config file '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  apply_json_options(command, text.str(), "config file '" + path + "'");
}

void apply_json_options(CLI::App& command, const std::string& text, const std::string& source) {
  nlohmann::ordered_json j;
  bool too_deep = false;
  const nlohmann::ordered_json::parser_callback_t limit_depth =
      [&too_deep](int depth, nlohmann::json::parse_event_t event, nlohmann::ordered_json&) {
        if (depth >= kMaxDepth && (event == nlohmann::json::parse_event_t::object_start ||
                                   event == nlohmann::json::parse_event_t::array_start)) {
          too_deep = true;
          // Unwinds the parser at once: it builds nothing deeper.
          throw usage_error("too deep");
        }
        return true;
      };
  try {
    j = nlohmann::ordered_json::parse(text, limit_depth);
  } catch (const nlohmann::json::exception& e) {
    throw usage_error(source + " is not valid JSON: " + printable(e.what()));
  } catch (const Error&) {
    if (!too_deep) throw;
    throw usage_error(source + " nests objects or arrays more than " + std::to_string(kMaxDepth) +
                      " deep; it must be one object of option names and values");
  }
  if (!j.is_object()) throw usage_error(source + " must hold one JSON object of option names and values");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string where = source + " key '" + it.key() + "'";
    const auto given = option_given(command, it.key(), it.value(), j, where);
    if (!given) continue;
    CLI::Option* opt = command.get_option_no_throw("--" + given->first);
    if (opt->count() > 0) continue;  // given on the command line: that wins
    try {
      if (opt->get_expected_min() == 0) {
        // A flag: CLI11 turns the value of one that sets false (--no-crease-guns{false}).
        opt->add_result(opt->get_flag_value(given->first, given->second.front()));
      } else {
        for (const std::string& v : given->second) opt->add_result(v);
      }
      opt->run_callback();
    } catch (const CLI::Error& e) {
      throw usage_error(where + ": " + e.what());
    }
  }
}

}  // namespace sprayplan::cli
