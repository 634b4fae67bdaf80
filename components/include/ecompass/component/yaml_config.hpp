// YAML configuration files for every component: a key in the file sets the option of the same
// long name (`state: /var/lib/x.json` sets --state), and a flag given on the command line
// overrides the file.
//
// Why not CLI11's own config mechanism: CLI11 (2.1, Debian 12) reads a config file only for the
// top-level app, so `ecompass fusion --config f.yaml` parsed the option and then ignored the
// file. The file is applied here instead, to the subcommand that was selected, after the command
// line was parsed, through the same option objects (so every value passes the option's checks).
#pragma once

#include <CLI/CLI.hpp>
#include <istream>
#include <string>
#include <utility>
#include <vector>

namespace ecompass::component {

// One `key: value` of a config file: the option's long name and its value(s) as text.
struct ConfigEntry {
  std::string key;
  std::vector<std::string> values;
  int line = 0;  // 1-based line of the key in the file
};

// Parses a config file's text. Throws CLI::FileError naming the line on malformed YAML, a
// top level that is not a map, a nested map (components have no sections), a list of non-scalars,
// or a repeated key.
std::vector<ConfigEntry> parse_yaml_config(std::istream& input, const std::string& source);

// Marks an option whose value is a file or folder: in a config file, a relative one is taken
// relative to the file's folder (/etc/ecompass/reader.yaml's `dbc: car.dbc` is
// /etc/ecompass/car.dbc, whatever the folder the component was started in); on the command line,
// relative to the working folder as usual.
CLI::Option* path_option(CLI::Option* option);

// Marks options of which a run takes one (the reader's --can, --candump and --sim): they are
// listed together in --help under "<what> (give one)", and one of them given on the command line
// replaces the file's, as any option given there replaces the file's value of that option (a
// reader.yaml with `can: can0` run with `--candump drive.log` replays the log; it used to be
// refused as two sources). Two of them in the file, or two on the command line, stay refused by
// the command's own check.
void alternative_options(const std::vector<CLI::Option*>& options, const std::string& what);

// Adds `--config FILE` (YAML) and `--print-config` to `app`.
void add_yaml_config_option(CLI::App& app);

// If `app` (a parsed subcommand) was given --config FILE: reads it and sets every option it names
// that the command line did not set, through the option's own validators. Throws CLI::ParseError
// subclasses with a message naming the file, key and line: a missing or unreadable file, a key
// that is not an option of this command, a value the option refuses.
void apply_yaml_config(CLI::App& app);

// True if `app` was given --print-config: the effective options (file + flags) are then printed
// as YAML by print_effective_config() instead of running the command.
bool print_config_requested(const CLI::App& app);
std::string effective_config_yaml(const CLI::App& app);

}  // namespace ecompass::component
