// Options every component shares (DDS domain, confinement, profiles, identity, logging, run
// bounds), added once to each subcommand so they are spelled the same everywhere.
#pragma once

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "ecompass/dds/participant.hpp"

namespace ecompass::component {

struct CommonOptions {
  std::string component_id;  // unique per process; default "<kind>-<host>-<pid>"
  std::string sensor_id = "imu0";
  int domain = 0;                   // DDS domain id
  bool domain_given = false;        // --domain on the command line or in --config
  bool loopback = false;            // keep DDS traffic on 127.0.0.1 (also env ECOMPASS_LOOPBACK=1)
  std::string profiles;             // Fast DDS XML profiles file (default deploy/profiles/...)
  std::string participant_profile;  // participant profile in it (default ecompass.participant)
  std::string security;             // DDS Security material dir (also env ECOMPASS_SECURITY)
  std::string security_identity;    // --security-identity: overrides the identity of the kind
  // Identity in `security`: set by finalize() from --security-identity, else the kind (reader,
  // calibrator, fusion; every other tool is "tools"). Each identity's permissions name the
  // topics it may publish and subscribe (deploy/security/make_security.sh).
  std::string security_name = "tools";
  std::string log_level = "info";
  std::uint64_t samples = 0;  // stop after this many output samples (0: no bound)
  double duration_s = 0.0;    // stop after this many seconds (0: no bound)
};

// Adds --id, --sensor-id (when with_sensor), --domain, --loopback, --profiles,
// --participant-profile, --security,
// --security-identity, --log-level,
// --samples, --duration and --config (YAML) to `app`.
void add_common_options(CLI::App& app, CommonOptions& options, bool with_sensor = true);

// An option's value or combination refused after parsing: main() ends with the usage exit code.
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// Fills defaults that depend on the environment (component id, security identity), applies the log
// level, and validates (sensor id length). Throws UsageError with a message naming the option.
// `identity`: the security identity of this kind when --security-identity is not given (default:
// the kind itself for reader, calibrator and fusion, "tools" for every other kind).
void finalize(CommonOptions& options, const std::string& kind, const std::string& identity = "");

// What finalize() refuses of a command's common options that its options alone cannot see
// (--security-identity without --security or ECOMPASS_SECURITY), checked by main() once a
// --config file was applied, so that --print-config refuses it as the run does. The message, or
// empty.
std::string common_options_error(const CLI::App& command);

dds::ParticipantConfig participant_config(const CommonOptions& options);

// The --samples / --duration bound and the shutdown request, checked by run loops.
class RunBound {
 public:
  explicit RunBound(const CommonOptions& options);
  // True once the run should end: stop requested, duration elapsed, or `produced` reached
  // --samples.
  bool done(std::uint64_t produced = 0) const;

 private:
  std::uint64_t samples_;
  std::chrono::steady_clock::time_point deadline_;
  bool has_deadline_;
};

}  // namespace ecompass::component
