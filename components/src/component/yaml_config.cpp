#include "ecompass/component/yaml_config.hpp"

#include <yaml-cpp/yaml.h>

#include <sstream>

namespace ecompass::component {

namespace {

void flatten(const YAML::Node& node, std::vector<std::string> parents,
             std::vector<CLI::ConfigItem>& out) {
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& value = kv.second;
    CLI::ConfigItem item;
    item.parents = parents;
    item.name = key;
    if (value.IsMap()) {
      auto sub = parents;
      sub.push_back(key);
      flatten(value, sub, out);
      continue;
    }
    if (value.IsSequence()) {
      for (const auto& v : value) {
        if (!v.IsScalar()) {
          throw CLI::ConversionError("config key '" + key + "': a list may hold only scalars");
        }
        item.inputs.push_back(v.as<std::string>());
      }
    } else if (value.IsScalar()) {
      item.inputs.push_back(value.as<std::string>());
    } else {
      continue;  // null: leave the option at its default
    }
    out.push_back(std::move(item));
  }
}

}  // namespace

std::vector<CLI::ConfigItem> YamlConfig::from_config(std::istream& input) const {
  YAML::Node root;
  try {
    root = YAML::Load(input);
  } catch (const YAML::Exception& e) {
    throw CLI::FileError("YAML config, line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  std::vector<CLI::ConfigItem> parsed;
  if (root.IsNull()) return parsed;
  if (!root.IsMap()) throw CLI::FileError("YAML config: the top level must be a map of options");
  flatten(root, {}, parsed);
  return parsed;
}

std::string YamlConfig::to_config(const CLI::App* app, bool default_also, bool,
                                  std::string prefix) const {
  std::ostringstream out;
  for (const CLI::Option* opt : app->get_options()) {
    if (opt->get_lnames().empty() || opt->get_configurable() == false) continue;
    const std::string name = prefix + opt->get_lnames().front();
    if (name == "help" || name == "config") continue;
    std::string value = opt->as<std::string>();
    if (value.empty() && default_also) value = opt->get_default_str();
    if (value.empty()) continue;
    out << name << ": " << value << "\n";
  }
  return out.str();
}

void add_yaml_config_option(CLI::App& app) {
  app.config_formatter(std::make_shared<YamlConfig>());
  app.set_config("--config", "", "YAML file of options (keys are the long option names); "
                 "command-line flags override it");
}

}  // namespace ecompass::component
