#include "ecompass/component/yaml_config.hpp"

#include <sys/stat.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "ecompass/component/option_checks.hpp"

namespace ecompass::component {

namespace {

// A config file is a few dozen lines; anything larger is not one (e.g. --config /dev/zero).
constexpr off_t kMaxConfigBytes = 1 << 20;
// Options that steer the config mechanism itself and may not appear inside a file.
const std::set<std::string> kNotConfigurable = {"help", "config", "print-config", "version",
                                                "list-params"};

std::string where(const std::string& source, int line) {
  return "config " + source + (line > 0 ? ":" + std::to_string(line) : "");
}

ConfigEntry entry_of(const std::string& source, const YAML::Node& key, const YAML::Node& value) {
  ConfigEntry e;
  e.key = key.as<std::string>();
  e.line = key.Mark().line + 1;
  if (value.IsMap()) {
    throw CLI::FileError(where(source, e.line) + ": '" + e.key +
                         "' holds a map; a component's options are flat (key: value)");
  }
  if (value.IsSequence()) {
    for (const auto& v : value) {
      if (!v.IsScalar()) {
        throw CLI::FileError(where(source, e.line) + ": '" + e.key +
                             "': a list may hold only values");
      }
      e.values.push_back(v.as<std::string>());
    }
  } else if (value.IsScalar()) {
    e.values.push_back(value.as<std::string>());
  }
  // `key:` with nothing after it (or `key: []`) is a value left out, not a request for the
  // default: taking the default there would run with a setting the file seems to change.
  if (e.values.empty()) {
    throw CLI::FileError(where(source, e.line) + ": '" + e.key +
                         "' has no value; write one, or delete the line to keep the default");
  }
  return e;
}

std::string read_config_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw CLI::FileError("--config: no such file '" + path + "'");
  if (!S_ISREG(st.st_mode)) throw CLI::FileError("--config: '" + path + "' is not a regular file");
  if (st.st_size > kMaxConfigBytes) {
    throw CLI::FileError("--config: '" + path + "' is larger than 1 MiB; not a config file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CLI::FileError("--config: cannot read '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Given, and for a flag also true: a config file's `pace: false` (as --print-config writes every
// flag) is the default, and needs or excludes nothing.
bool is_set(const CLI::Option& opt) {
  if (opt.count() == 0) return false;
  return opt.get_expected_max() != 0 || opt.as<bool>();
}

// A file's option the command line replaced with one of its alternatives (the file's --can by
// the command line's --candump), and what replaced it.
using Replaced = std::map<const CLI::Option*, const CLI::Option*>;

void check_relations(const CLI::App& app, const CLI::Option& opt, const Replaced& replaced) {
  if (!is_set(opt)) return;
  for (const CLI::Option* other : opt.get_excludes()) {
    if (is_set(*other)) {
      throw CLI::ExcludesError(
          opt.get_name() + " excludes " + other->get_name() + " (one of them set by --config)",
          CLI::ExitCodes::ExcludesError);
    }
  }
  for (const CLI::Option* other : opt.get_needs()) {
    if (!is_set(*other)) {
      const auto by = replaced.find(other);
      throw CLI::RequiresError(
          opt.get_name() + " requires " + other->get_name() + " (in `ecompass " + app.get_name() +
              "`" +
              (by == replaced.end() ? std::string()
                                    : "; the file's " + other->get_name() + " was replaced by " +
                                          by->second->get_name() + " on the command line") +
              ")",
          CLI::ExitCodes::RequiresError);
    }
  }
}

constexpr const char* kPathType = "PATH";

// `~` and `~/...` in a file mean the home folder, as a shell would read them on the command line
// (left as they are, they named a folder called `~` beside the file). `~user` is refused: no
// shell reads the file to expand it, and guessing the user's home is not this tool's job.
std::string home_expanded(const std::string& at, const std::string& key, const std::string& v) {
  if (v.empty() || v.front() != '~') return v;
  if (v.size() > 1 && v[1] != '/')
    throw CLI::ValidationError(at + ": '" + key + "': '" + v +
                               "': only ~ and ~/ (the home folder) are expanded; write the path");
  const char* home = std::getenv("HOME");
  if (home == nullptr || *home != '/')
    throw CLI::ValidationError(at + ": '" + key + "': '" + v +
                               "' needs the home folder, but HOME is not set to an absolute path");
  return std::string(home) + v.substr(1);
}

// A path-valued entry's values: `~` expanded, relative ones made relative to the config file's
// folder.
std::vector<std::string> resolved_values(const CLI::Option& opt, const std::string& source,
                                         const ConfigEntry& e) {
  if (opt.get_type_name() != kPathType) return e.values;
  const std::filesystem::path folder = std::filesystem::path(source).parent_path();
  std::vector<std::string> out;
  for (const auto& given : e.values) {
    const std::string v = home_expanded(where(source, e.line), e.key, given);
    out.push_back(v.empty() || v.front() == '/' ? v : (folder / v).lexically_normal().string());
  }
  return out;
}

constexpr const char* kAlternativesMark = " (give one)";

bool is_alternatives_group(const std::string& group) {
  const std::string mark = kAlternativesMark;
  return group.size() > mark.size() &&
         group.compare(group.size() - mark.size(), mark.size(), mark) == 0;
}

// What the command line gave in place of the file's `opt`: `opt` itself, or one of the
// alternatives it is marked with; null when it gave neither.
const CLI::Option* given_instead(const std::set<const CLI::Option*>& given,
                                 const CLI::Option& opt) {
  if (given.count(&opt) != 0) return &opt;
  if (!is_alternatives_group(opt.get_group())) return nullptr;
  for (const CLI::Option* other : given)
    if (other->get_group() == opt.get_group()) return other;
  return nullptr;
}

void apply_entry(CLI::App& app, const std::string& source, const ConfigEntry& e,
                 const std::set<const CLI::Option*>& given, Replaced& replaced) {
  const std::string at = where(source, e.line);
  CLI::Option* opt =
      kNotConfigurable.count(e.key) != 0 ? nullptr : app.get_option_no_throw("--" + e.key);
  if (opt == nullptr) {
    throw CLI::ValidationError(at + ": '" + e.key + "' is not an option of `ecompass " +
                               app.get_name() + "` (see `ecompass " + app.get_name() + " --help`)");
  }
  if (const CLI::Option* instead = given_instead(given, *opt)) {  // the command line wins
    if (instead != opt) replaced[opt] = instead;
    return;
  }
  // A flag takes a boolean: CLI11 would read `loopback: 2` (or `loopback: fast`) as true.
  static const std::set<std::string> kBooleans = {"true", "false", "yes", "no", "on", "off"};
  std::string lower = e.values.front();
  for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (opt->get_expected_max() == 0 && (e.values.size() != 1 || kBooleans.count(lower) == 0))
    throw CLI::ValidationError(at + ": '" + e.key + "' is a flag: true or false, got '" +
                               e.values.front() + "'");
  const int n = static_cast<int>(e.values.size());
  if (opt->get_expected_max() > 0 &&
      (n < opt->get_items_expected_min() || n > opt->get_items_expected_max())) {
    throw CLI::ValidationError(
        at + ": '" + e.key + "' takes " + std::to_string(opt->get_items_expected_min()) +
        (opt->get_items_expected_max() != opt->get_items_expected_min() ? " or more" : "") +
        " value(s), got " + std::to_string(n));
  }
  try {
    for (const auto& v : resolved_values(*opt, source, e)) opt->add_result(v);
    opt->run_callback();
  } catch (const CLI::ParseError& err) {
    throw CLI::ValidationError(at + ": '" + e.key + "': " + err.what());
  }
}

}  // namespace

std::vector<ConfigEntry> parse_yaml_config(std::istream& input, const std::string& source) {
  YAML::Node root;
  try {
    // Every document, so that a second one (after `---`) is refused rather than ignored.
    const std::vector<YAML::Node> documents = YAML::LoadAll(input);
    if (documents.size() > 1)
      throw CLI::FileError(where(source, documents[1].Mark().line + 1) +
                           ": a second YAML document (after ---); a config file holds one");
    if (!documents.empty()) root = documents.front();
  } catch (const YAML::Exception& e) {
    throw CLI::FileError(where(source, e.mark.line + 1) + ": " + e.msg);
  }
  std::vector<ConfigEntry> entries;
  if (root.IsNull()) return entries;
  if (!root.IsMap())
    throw CLI::FileError(where(source, 0) + ": the top level must be a map of options");
  std::set<std::string> seen;
  for (const auto& kv : root) {
    if (!kv.first.IsScalar())
      throw CLI::FileError(where(source, kv.first.Mark().line + 1) + ": a key must be a name");
    ConfigEntry e = entry_of(source, kv.first, kv.second);
    if (!seen.insert(e.key).second) {
      throw CLI::FileError(where(source, e.line) + ": '" + e.key + "' is given twice");
    }
    entries.push_back(std::move(e));
  }
  return entries;
}

CLI::Option* path_option(CLI::Option* option) {
  return option->type_name(kPathType);
}

void alternative_options(const std::vector<CLI::Option*>& options, const std::string& what) {
  for (CLI::Option* opt : options) opt->group(what + kAlternativesMark);
}

void add_yaml_config_option(CLI::App& app) {
  app.add_option("--config",
                 "YAML file of options (keys are the long option names; a relative path in it is "
                 "relative to its folder); command-line flags override it");
  app.add_flag("--print-config", "Print the effective options (file + flags) as YAML and exit");
}

void apply_yaml_config(CLI::App& app) {
  const CLI::Option* config = app.get_option_no_throw("--config");
  if (config == nullptr || config->count() == 0) return;
  const std::string path = config->as<std::string>();
  std::istringstream text(read_config_file(path));
  // What the command line gave, before the file adds to it.
  std::set<const CLI::Option*> given;
  for (const CLI::Option* opt : app.get_options())
    if (opt->count() > 0) given.insert(opt);
  Replaced replaced;
  for (const ConfigEntry& e : parse_yaml_config(text, path))
    apply_entry(app, path, e, given, replaced);
  for (const CLI::Option* opt : app.get_options()) {
    if (opt->count() > 0) check_relations(app, *opt, replaced);
  }
}

bool print_config_requested(const CLI::App& app) {
  const CLI::Option* opt = app.get_option_no_throw("--print-config");
  return opt != nullptr && opt->count() > 0;
}

namespace {

// Options whose default an environment variable replaces (dds::with_environment), or null.
// Not given, their value is the variable's or the default, which --print-config must show, but
// as a comment, since feeding the printout back as a --config would pin what the environment
// chose (or, for the default, keep the variable from ever replacing it).
const char* replacing_environment(const std::string& name) {
  static const std::map<std::string, const char*> vars = {
      {"domain", "ECOMPASS_DOMAIN"},
      {"loopback", "ECOMPASS_LOOPBACK"},
      {"profiles", "ECOMPASS_PROFILES"},
      {"participant-profile", "ECOMPASS_PARTICIPANT_PROFILE"},
      {"security", "ECOMPASS_SECURITY"}};
  const auto it = vars.find(name);
  return it == vars.end() ? nullptr : it->second;
}

const char* environment_value(const char* var) {
  const char* value = var != nullptr ? std::getenv(var) : nullptr;
  return value != nullptr && *value != '\0' ? value : nullptr;
}

}  // namespace

std::string effective_config_yaml(const CLI::App& app) {
  YAML::Emitter out;
  std::string from_environment;
  out << YAML::BeginMap;
  for (const CLI::Option* opt : app.get_options()) {
    if (opt->get_lnames().empty()) continue;
    const std::string& name = opt->get_lnames().front();
    if (kNotConfigurable.count(name) != 0) continue;
    const char* var = opt->count() == 0 ? replacing_environment(name) : nullptr;
    if (const char* value = environment_value(var)) {
      from_environment += "# " + name + ": " + value + "   (from " + var + ")\n";
      continue;
    }
    // A flag's false is no pin (a file's `false` leaves the variable free); a value would be.
    if (var != nullptr && opt->get_expected_max() != 0) {
      if (!opt->get_default_str().empty())
        from_environment += "# " + name + ": " + opt->get_default_str() + "   (the default; " +
                            var + " replaces it)\n";
      continue;
    }
    std::vector<std::string> values = opt->results();
    if (opt->get_expected_max() == 0) {  // a flag; not given, its default (false unless set)
      const bool on = opt->count() > 0 ? opt->as<bool>() : opt->get_default_str() == "true";
      values = {on ? "true" : "false"};
    } else if (values.empty() && !opt->get_default_str().empty()) {
      values = {opt->get_default_str()};
      // CLI11 writes a vector's default as "[a,b,c]": one value per item, as a user writes them.
      const std::string& d = values.front();
      if (opt->get_items_expected_max() > 1 && d.size() >= 2 && d.front() == '[' &&
          d.back() == ']') {
        std::vector<std::string> items;
        std::stringstream in(d.substr(1, d.size() - 2));
        for (std::string item; std::getline(in, item, ',');) items.push_back(item);
        values = items;
      }
    }
    if (values.empty()) continue;
    if (is_position_option(*opt)) values = position_items(values);
    // A relative path is printed absolute: in a file it would be read relative to wherever the
    // printout is saved (resolved_values), not the folder it was given in.
    if (opt->get_type_name() == kPathType)
      for (auto& v : values)
        if (!v.empty() && v.front() != '/') v = std::filesystem::absolute(v).lexically_normal();
    out << YAML::Key << name << YAML::Value;
    if (values.size() == 1 && opt->get_items_expected_max() <= 1) {
      out << values.front();
    } else {
      out << YAML::Flow << values;
    }
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n" + from_environment;
}

}  // namespace ecompass::component
