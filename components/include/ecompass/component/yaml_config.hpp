// YAML configuration files for every component, through CLI11's config mechanism: a key in the
// file sets the option of the same long name (`state: /var/lib/x.json` sets --state), and a flag
// given on the command line overrides the file. Nested maps address subcommands/sections.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

namespace ecompass::component {

class YamlConfig : public CLI::Config {
 public:
  std::string to_config(const CLI::App* app, bool default_also, bool write_description,
                        std::string prefix) const override;
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;
};

// Adds `--config FILE` (YAML) to `app`.
void add_yaml_config_option(CLI::App& app);

}  // namespace ecompass::component
