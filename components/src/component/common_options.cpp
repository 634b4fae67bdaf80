#include "ecompass/component/common_options.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

#include "ecompass.h"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/shutdown.hpp"
#include "ecompass/component/yaml_config.hpp"
#include "ecompass/dds/fastdds_log.hpp"

namespace ecompass::component {

void add_common_options(CLI::App& app, CommonOptions& o, bool with_sensor) {
  add_yaml_config_option(app);
  app.add_option("--id", o.component_id, "Component id on the status topic (unique per process)")
      ->check(text_of(1, COMPONENT_ID_MAX_LENGTH));
  if (with_sensor) {
    app.add_option("--sensor-id", o.sensor_id, "Sensor module id (the DDS key)")
        ->check(text_of(1, SENSOR_ID_MAX_LENGTH))
        ->capture_default_str();
  }
  app.add_option("--domain", o.domain,
                 "DDS domain id (env ECOMPASS_DOMAIN replaces the default, never this option)")
      ->check(CLI::Range(0, 232))
      ->each([&o](const std::string&) { o.domain_given = true; })
      ->capture_default_str();
  app.add_flag(
      "--loopback", o.loopback,
      "Keep all DDS traffic on 127.0.0.1 (loopback UDP; shared memory only with ECOMPASS_SHM=1)");
  path_option(app.add_option("--profiles", o.profiles, "Fast DDS XML QoS profiles file"));
  app.add_option("--participant-profile", o.participant_profile,
                 "Participant profile in the profiles file (default ecompass.participant; "
                 "ecompass.participant.discovery_client: a Discovery Server client; also env "
                 "ECOMPASS_PARTICIPANT_PROFILE)");
  path_option(app.add_option("--security", o.security,
                             "DDS Security material dir from deploy/security/make_security.sh "
                             "(also env ECOMPASS_SECURITY)"));
  app.add_option(
         "--security-identity", o.security_identity,
         "Identity inside the --security dir (default: reader, calibrator or fusion for those "
         "components, tools for the other commands)")
      ->check(text_of(1, 64, "_-"));  // a folder name, as make_security.sh makes them
  app.add_option("--log-level", o.log_level, "trace|debug|info|warn|error|off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  app.add_option("--samples", o.samples,
                 "Stop after this many output samples (0: run until stopped)");
  app.add_option("--duration", o.duration_s, "Stop after this many seconds (0: run until stopped)")
      ->check(finite_in(0, 1e9, "s"));
}

namespace {

std::string security_identity_error(const std::string& identity, const std::string& security) {
  const char* env = std::getenv("ECOMPASS_SECURITY");
  if (identity.empty() || !security.empty() || (env != nullptr && *env != '\0')) return "";
  return "--security-identity: has no effect without --security DIR (or ECOMPASS_SECURITY)";
}

std::string given_value(const CLI::App& command, const std::string& name) {
  const CLI::Option* opt = command.get_option_no_throw(name);
  return opt != nullptr && opt->count() > 0 ? opt->as<std::string>() : "";
}

}  // namespace

std::string common_options_error(const CLI::App& command) {
  return security_identity_error(given_value(command, "--security-identity"),
                                 given_value(command, "--security"));
}

void finalize(CommonOptions& o, const std::string& kind, const std::string& identity) {
  spdlog::set_level(spdlog::level::from_str(o.log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] [" + kind + "] [%^%l%$] %v");
  dds::route_fastdds_log_to_spdlog(spdlog::get_level());
  if (!o.security_identity.empty()) {  // its characters are checked by the option (text_of)
    if (const auto error = security_identity_error(o.security_identity, o.security); !error.empty())
      throw UsageError(error);
    o.security_name = o.security_identity;
  } else if (!identity.empty()) {
    o.security_name = identity;
  } else {
    o.security_name =
        (kind == "reader" || kind == "calibrator" || kind == "fusion") ? kind : "tools";
  }
  if (o.component_id.empty()) {
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    // A long host name is cut so that the default id fits the IDL's bound (it used to make the
    // default exceed it, and every component refuse to start with an --id error never given).
    const std::string pid = "-" + std::to_string(getpid());
    const std::size_t room =
        COMPONENT_ID_MAX_LENGTH -
        std::min<std::size_t>(COMPONENT_ID_MAX_LENGTH, kind.size() + 1 + pid.size());
    o.component_id = kind + "-" + std::string(host).substr(0, room) + pid;
  }
  if (o.sensor_id.empty() || o.sensor_id.size() > SENSOR_ID_MAX_LENGTH) {
    throw UsageError("--sensor-id: 1 to " + std::to_string(SENSOR_ID_MAX_LENGTH) +
                     " characters, got '" + o.sensor_id + "'");
  }
  install_shutdown_handlers();
}

dds::ParticipantConfig participant_config(const CommonOptions& o) {
  dds::ParticipantConfig c;
  c.domain_id = o.domain;
  c.domain_given = o.domain_given;
  c.loopback_only = o.loopback;
  c.profiles_file = o.profiles;
  c.participant_profile = o.participant_profile;
  c.name = o.component_id;
  c.security_dir = o.security;
  c.security_name = o.security_name;
  return dds::with_environment(c);
}

RunBound::RunBound(const CommonOptions& o)
    : samples_(o.samples),
      deadline_(std::chrono::steady_clock::now() +
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(o.duration_s))),
      has_deadline_(o.duration_s > 0) {}

bool RunBound::done(std::uint64_t produced) const {
  if (shutdown_requested()) return true;
  if (samples_ > 0 && produced >= samples_) return true;
  return has_deadline_ && std::chrono::steady_clock::now() >= deadline_;
}

}  // namespace ecompass::component
