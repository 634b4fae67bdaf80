#include "ecompass/dds/participant.hpp"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <spdlog/spdlog.h>
#include <tinyxml2.h>

#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <filesystem>
#include <mutex>
#include <set>

#include "ecompass/data_dir.hpp"
#include "ecompass/dds/exit_watchdog.hpp"
#include "ecompass/dds/sensor_filter.hpp"

#ifndef ECOMPASS_DEFAULT_PROFILES
#define ECOMPASS_DEFAULT_PROFILES ""
#endif

namespace ecompass::dds {

using eprosima::fastdds::dds::DataReaderQos;
using eprosima::fastdds::dds::DataWriterQos;
using eprosima::fastdds::dds::DomainParticipantFactory;
using eprosima::fastdds::dds::DomainParticipantQos;
using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;

namespace {

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' && std::string(v) != "0";
}

// Profiles are loaded once per process: the factory keeps them for every participant, and
// loading the same file twice logs duplicate-profile errors.
void load_profiles_once(const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  if (path.empty() || loaded.count(path) != 0) return;
  // Fast DDS reports any XML mistake as "Error opening"; tinyxml2 (Fast DDS's own parser)
  // names the line first, so a typo in a hand-edited profile is found at once.
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw DdsError("Fast DDS XML profiles " + path + ": line " +
                   std::to_string(doc.ErrorLineNum()) + ": " +
                   (doc.ErrorStr() != nullptr ? doc.ErrorStr() : "not well-formed XML"));
  }
  auto* factory = DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(path) != ReturnCode::RETCODE_OK) {
    throw DdsError("cannot load Fast DDS XML profiles from " + path +
                   " (well-formed XML, but not a valid Fast DDS profiles document)");
  }
  loaded.insert(path);
}

// Receive and send buffer of each UDP socket, bytes (the kernel caps it at net.core.rmem_max /
// wmem_max). Fast DDS 2.9 leaves the system default (net.core.rmem_default, 208 KiB on Debian
// 12): a burst of samples arriving while the receiving process is not scheduled overflows it, and
// a RELIABLE sample dropped there is repaired only after the writer's next heartbeat
// (tests/bench/bench_scale prints the drops). Env ECOMPASS_UDP_BUFFER_BYTES overrides (0: the
// system default).
std::uint32_t udp_buffer_bytes() {
  constexpr std::uint32_t kDefault = 4u << 20;
  const char* b = std::getenv("ECOMPASS_UDP_BUFFER_BYTES");
  if (b == nullptr || *b == '\0') return kDefault;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(b, &end, 10);
  if (*end != '\0' || v > (1ull << 30)) {
    throw DdsError(std::string("ECOMPASS_UDP_BUFFER_BYTES must be 0..1073741824 bytes, got '") + b +
                   "'");
  }
  return static_cast<std::uint32_t>(v);
}

// The transports: UDPv4 (only 127.0.0.1 when loopback_only), plus shared memory when asked for
// (ParticipantConfig::shared_memory says why not by default).
void choose_transports(DomainParticipantQos& qos, bool loopback_only, bool shared_memory) {
  using namespace eprosima::fastdds::rtps;
  auto udp = std::make_shared<UDPv4TransportDescriptor>();
  udp->receiveBufferSize = udp_buffer_bytes();
  udp->sendBufferSize = udp->receiveBufferSize;
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.clear();
  if (shared_memory)
    qos.transport().user_transports.push_back(std::make_shared<SharedMemTransportDescriptor>());
  qos.transport().user_transports.push_back(udp);
  if (!loopback_only) return;
  udp->interfaceWhiteList.emplace_back("127.0.0.1");
  // Unicast discovery on 127.0.0.1 reaches this many participants per host.
  udp->maxInitialPeersRange = 32;
  eprosima::fastrtps::rtps::Locator_t peer;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
  qos.wire_protocol().builtin.initialPeersList.clear();
  qos.wire_protocol().builtin.initialPeersList.push_back(peer);
}

// The topic's own name; for a content-filtered one, the name of the topic it filters.
std::string topic_name(const eprosima::fastdds::dds::TopicDescription& topic) {
  if (const auto* f = dynamic_cast<const eprosima::fastdds::dds::ContentFilteredTopic*>(&topic)) {
    return f->get_related_topic()->get_name();
  }
  return topic.get_name();
}

}  // namespace

ParticipantConfig with_environment(ParticipantConfig config) {
  if (const char* domain = std::getenv("ECOMPASS_DOMAIN"); domain != nullptr && *domain) {
    char* end = nullptr;
    long v = std::strtol(domain, &end, 10);
    if (*end != '\0' || v < 0 || v > 232) {
      throw DdsError(std::string("ECOMPASS_DOMAIN must be a domain id 0..232, got '") + domain +
                     "'");
    }
    if (!config.domain_given) {
      config.domain_id = static_cast<int>(v);
    } else if (v != config.domain_id) {
      spdlog::warn("domain {} as given (--domain or --config); ECOMPASS_DOMAIN={} not used",
                   config.domain_id, v);
    }
  }
  if (env_flag("ECOMPASS_LOOPBACK")) config.loopback_only = true;
  if (env_flag("ECOMPASS_SHM")) config.shared_memory = true;
  if (const char* p = std::getenv("ECOMPASS_PROFILES");
      p != nullptr && *p && config.profiles_file.empty()) {
    config.profiles_file = p;
  }
  if (const char* p = std::getenv("ECOMPASS_PARTICIPANT_PROFILE");
      p != nullptr && *p && config.participant_profile.empty()) {
    config.participant_profile = p;
  }
  if (const char* s = std::getenv("ECOMPASS_SECURITY");
      s != nullptr && *s && config.security_dir.empty()) {
    config.security_dir = s;
  }
  return config;
}

std::map<std::string, std::string> security_properties(const std::string& security_dir,
                                                       const std::string& security_name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = fs::absolute(security_dir, ec);
  if (ec || !fs::is_directory(dir, ec)) {
    throw DdsError("DDS Security directory not found: " + security_dir +
                   " (make it with deploy/security/make_security.sh)");
  }
  // Fast DDS only says "initialization error" when one is missing: name it here.
  auto uri = [&](const fs::path& relative) {
    const fs::path file = (dir / relative).lexically_normal();
    if (!fs::is_regular_file(file, ec)) {
      throw DdsError("DDS Security file missing: " + file.string() + " (identity '" +
                     security_name + "'; make it with deploy/security/make_security.sh)");
    }
    return "file://" + file.string();
  };
  const fs::path own(security_name);
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", uri("ca.pem")},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(own / "cert.pem")},
      {"dds.sec.auth.builtin.PKI-DH.private_key", uri(own / "key.pem")},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", uri("ca.pem")},
      {"dds.sec.access.builtin.Access-Permissions.governance", uri("governance.p7s")},
      {"dds.sec.access.builtin.Access-Permissions.permissions", uri(own / "permissions.p7s")},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

std::string resolve_profiles_file(const ParticipantConfig& config) {
  if (!config.profiles_file.empty()) return config.profiles_file;
  // Beside the binary (an installed tree's share/ecompass/profiles), else the source tree's.
  const std::filesystem::path compiled(ECOMPASS_DEFAULT_PROFILES);
  const std::string file = compiled.filename().string();
  const std::string found =
      data_dir("profiles", compiled.parent_path().string(), file) + "/" + file;
  std::error_code ec;
  if (!file.empty() && std::filesystem::exists(found, ec)) return found;
  return {};
}

Participant::Participant(ParticipantConfig config) : config_(std::move(config)) {
  auto* factory = DomainParticipantFactory::get_instance();
  const std::string profiles = resolve_profiles_file(config_);
  if (!profiles.empty()) {
    if (!std::filesystem::exists(profiles)) {
      throw DdsError("Fast DDS XML profiles file not found: " + profiles);
    }
    load_profiles_once(profiles);
  }
  // The profiles' participant settings (ecompass.participant: the lease) when the file has them;
  // Fast DDS 2.9 does not apply an XML default participant profile by itself here.
  DomainParticipantQos qos = factory->get_default_participant_qos();
  const std::string participant_profile = config_.participant_profile.empty()
                                              ? std::string(kDefaultParticipantProfile)
                                              : config_.participant_profile;
  const bool found = !profiles.empty() && factory->get_participant_qos_from_profile(
                                              participant_profile, qos) == ReturnCode::RETCODE_OK;
  if (!found && !config_.participant_profile.empty()) {
    throw DdsError("participant profile '" + participant_profile + "' not found in " +
                   (profiles.empty() ? std::string("(no profiles file)") : profiles));
  }
  qos.name(config_.name);
  choose_transports(qos, config_.loopback_only, config_.shared_memory);
  spdlog::debug("participant '{}': profile {}, lease {} s, {}{}", config_.name,
                found ? participant_profile : "(Fast DDS defaults)",
                qos.wire_protocol().builtin.discovery_config.leaseDuration.seconds,
                config_.shared_memory ? "shared memory + " : "",
                config_.loopback_only ? "UDP on 127.0.0.1" : "UDP");
  if (!config_.security_dir.empty()) {
    for (const auto& [name, value] :
         security_properties(config_.security_dir, config_.security_name)) {
      qos.properties().properties().emplace_back(name, value);
    }
  }

  participant_ = factory->create_participant(config_.domain_id, qos);
  if (participant_ == nullptr) {
    throw DdsError("cannot create DDS participant '" + config_.name + "' on domain " +
                   std::to_string(config_.domain_id) +
                   (config_.security_dir.empty()
                        ? std::string()
                        : " with DDS Security from " + config_.security_dir + " as '" +
                              config_.security_name +
                              "' (check the signatures: openssl smime -verify -in FILE.p7s "
                              "-CAfile ca.pem -text; the domain must be in governance and "
                              "permissions)"));
  }
  // Before any endpoint exists, so this participant's writers filter for restricted readers.
  participant_->register_content_filter_factory(kSensorFilterClass,
                                                &SensorIdFilterFactory::instance());
  publisher_ = participant_->create_publisher(eprosima::fastdds::dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(eprosima::fastdds::dds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw DdsError("cannot create publisher/subscriber for participant '" + config_.name + "'");
  }
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  const ExitWatchdog watchdog(kDeletionGrace, exit_status_,
                              "deleting DDS participant '" + config_.name + "'");
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

eprosima::fastdds::dds::Topic& Participant::topic_for(const std::string& name,
                                                      eprosima::fastdds::dds::TypeSupport type) {
  if (auto it = topics_.find(name); it != topics_.end()) return *it->second;
  // Cyclone DDS 0.10 rejects the TYPE_INFORMATION parameter and silently receives nothing.
  type->auto_fill_type_information(false);
  type->auto_fill_type_object(false);
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty() &&
      type.register_type(participant_) != ReturnCode::RETCODE_OK) {
    throw DdsError("cannot register DDS type " + type_name);
  }
  auto* topic =
      participant_->create_topic(name, type_name, eprosima::fastdds::dds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) {
    throw DdsError("cannot create topic " + name + " of type " + type_name);
  }
  topics_.emplace(name, topic);
  return *topic;
}

eprosima::fastdds::dds::ContentFilteredTopic& Participant::sensor_topic(
    eprosima::fastdds::dds::Topic& topic, const std::string& sensor_id) {
  const std::string name = topic.get_name() + "|sensor_id=" + sensor_id;
  if (auto it = sensor_topics_.find(name); it != sensor_topics_.end()) return *it->second;
  auto* filtered = participant_->create_contentfilteredtopic(
      name, &topic, "sensor_id = %0", {"'" + sensor_id + "'"}, kSensorFilterClass);
  if (filtered == nullptr) {
    throw DdsError("cannot restrict " + topic.get_name() + " of type " + topic.get_type_name() +
                   " to sensor_id '" + sensor_id +
                   "' (at most 32 bytes, a type keyed by sensor_id)");
  }
  sensor_topics_.emplace(name, filtered);
  return *filtered;
}

DataWriterQos Participant::writer_qos(const std::string& profile) const {
  DataWriterQos qos = eprosima::fastdds::dds::DATAWRITER_QOS_DEFAULT;
  if (publisher_->get_datawriter_qos_from_profile(profile, qos) != ReturnCode::RETCODE_OK) {
    spdlog::warn("DataWriter QoS profile '{}' not found in {}; using defaults", profile,
                 resolve_profiles_file(config_).empty() ? "(no profiles file)"
                                                        : resolve_profiles_file(config_));
    qos = eprosima::fastdds::dds::DATAWRITER_QOS_DEFAULT;
  }
  return qos;
}

DataReaderQos Participant::reader_qos(const std::string& profile) const {
  DataReaderQos qos = eprosima::fastdds::dds::DATAREADER_QOS_DEFAULT;
  if (subscriber_->get_datareader_qos_from_profile(profile, qos) != ReturnCode::RETCODE_OK) {
    spdlog::warn("DataReader QoS profile '{}' not found in {}; using defaults", profile,
                 resolve_profiles_file(config_).empty() ? "(no profiles file)"
                                                        : resolve_profiles_file(config_));
    qos = eprosima::fastdds::dds::DATAREADER_QOS_DEFAULT;
  }
  return qos;
}

std::string Participant::permission_hint(const std::string& action) const {
  if (config_.security_dir.empty()) return "";
  return " (DDS Security: identity '" + config_.security_name + "' may not " + action +
         " it? see " +
         (std::filesystem::path(config_.security_dir) / config_.security_name / "permissions.xml")
             .string() +
         ")";
}

eprosima::fastdds::dds::DataWriter& Participant::create_writer(
    eprosima::fastdds::dds::Topic& topic, const DataWriterQos& qos,
    eprosima::fastdds::dds::DataWriterListener* listener) {
  auto* writer = publisher_->create_datawriter(&topic, qos, listener);
  if (writer == nullptr)
    throw DdsError("cannot create DataWriter on " + topic.get_name() + permission_hint("publish"));
  return *writer;
}

eprosima::fastdds::dds::DataReader& Participant::create_reader(
    eprosima::fastdds::dds::TopicDescription& topic, const DataReaderQos& qos,
    eprosima::fastdds::dds::DataReaderListener* listener, eprosima::fastdds::dds::StatusMask mask) {
  auto* reader = subscriber_->create_datareader(&topic, qos, listener, mask);
  if (reader == nullptr)
    throw DdsError("cannot create DataReader on " + topic_name(topic) +
                   permission_hint("subscribe"));
  return *reader;
}

eprosima::fastdds::dds::DataReader& Participant::create_reader(
    eprosima::fastdds::dds::TopicDescription& topic, const DataReaderQos& qos,
    DataCallback& on_data) {
  if (!on_data.bound()) {
    throw DdsError(
        "DataReader on " + topic_name(topic) +
        ": bind the DataCallback's handler before creating its readers (a sample that arrived "
        "first would go unnoticed)");
  }
  return create_reader(topic, qos, &on_data, eprosima::fastdds::dds::StatusMask::data_available());
}

}  // namespace ecompass::dds
