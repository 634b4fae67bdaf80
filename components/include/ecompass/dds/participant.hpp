// Shared DDS set-up for every eCompass component and tool: participant creation (with XML
// profiles and optional loopback confinement), type registration with the Cyclone interop fix,
// topics, and RAII cleanup of everything the participant created.
#pragma once
#include <chrono>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "ecompass/dds/data_callback.hpp"
#include "ecompass/dds/dds_error.hpp"

namespace ecompass::dds {

struct ParticipantConfig {
  int domain_id = 0;  // DDS domain; env ECOMPASS_DOMAIN overrides the default (not domain_given)
  // The domain was chosen explicitly (--domain, a config file): the environment's does not
  // replace it. Otherwise `ECOMPASS_DOMAIN=9 ecompass fusion --domain 7` ran on 9 without a word.
  bool domain_given = false;
  std::string name = "ecompass";  // participant name shown by discovery tools
  // Keep all traffic on this host: UDP on 127.0.0.1 only (plus shared memory if asked), discovery
  // by unicast to 127.0.0.1 (and multicast where loopback allows it). Env ECOMPASS_LOOPBACK=1
  // forces it on.
  bool loopback_only = false;
  // Fast DDS's shared-memory transport between processes on one host. Off by default: in Fast
  // DDS 2.9 a process killed (SIGKILL, a crash) and restarted on the same host is never sent
  // data again by the processes that talked to it over shared memory (they keep writing into the
  // dead process's segment: eProsima/Fast-DDS issues 2811, 5053; fixed after 2.9), so a
  // restarted calibrator received no samples at all (tests/integration/fault_test). UDP recovers
  // by itself. Env ECOMPASS_SHM=1 turns it on, for the lower per-sample cost, where no component
  // ever dies without a clean stop.
  bool shared_memory = false;
  // Fast DDS XML profiles file; empty means env ECOMPASS_PROFILES, else the installed
  // deploy/profiles/ecompass_profiles.xml when it exists.
  std::string profiles_file;
  // The participant profile in those files (lease, discovery). Empty means env
  // ECOMPASS_PARTICIPANT_PROFILE, else "ecompass.participant" (Fast DDS's defaults when the files
  // lack it). One that is named and missing is an error. deploy/profiles has a second one,
  // "ecompass.participant.discovery_client": discovery through a Discovery Server on networks
  // without multicast (deploy/README.md, "Running on separate machines").
  std::string participant_profile;
  // DDS Security: a directory made by deploy/security/make_security.sh (ca.pem, governance.p7s,
  // <security_name>/{cert.pem,key.pem,permissions.p7s}). Empty means env ECOMPASS_SECURITY,
  // else no security. When set, the participant authenticates (builtin.PKI-DH), is access
  // controlled (builtin.Access-Permissions) and encrypts (builtin.AES-GCM-GMAC).
  std::string security_dir;
  // The identity inside security_dir: reader, calibrator, fusion or tools.
  std::string security_name = "tools";
};

// Applies environment overrides (ECOMPASS_DOMAIN, ECOMPASS_LOOPBACK, ECOMPASS_SHM,
// ECOMPASS_PROFILES, ECOMPASS_PARTICIPANT_PROFILE, ECOMPASS_SECURITY). Fast DDS itself reads
// ROS_DISCOVERY_SERVER (IP:PORT[;IP:PORT...]): set, it makes every participant whose profile
// asks for plain (multicast) discovery a client of those Discovery Servers.
ParticipantConfig with_environment(ParticipantConfig config);

// The Fast DDS security properties (dds.sec.*) for `security_name` in `security_dir`, file://
// absolute URIs. Throws DdsError naming the first missing file.
std::map<std::string, std::string> security_properties(const std::string& security_dir,
                                                       const std::string& security_name);

// The profiles file a participant would load for `config` (empty if none is found).
std::string resolve_profiles_file(const ParticipantConfig& config);

class Participant {
 public:
  explicit Participant(ParticipantConfig config);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  eprosima::fastdds::dds::DomainParticipant& get() { return *participant_; }

  // The process's exit status should deleting this participant not finish within
  // kDeletionGrace (Fast DDS 2.9 sometimes hangs there: dds/exit_watchdog.hpp). 1 (failure)
  // unless the component sets its result before the participant goes, e.g. 0 after a clean end.
  void set_exit_status(int status) { exit_status_ = status; }
  static constexpr std::chrono::milliseconds kDeletionGrace{10000};
  const ParticipantConfig& config() const { return config_; }

  // Registers T (a fastddsgen PubSubType) once, without TypeObject/TypeInformation, and returns
  // the topic `name` of that type (created once, cached).
  template <typename PubSubType>
  eprosima::fastdds::dds::Topic& topic(const std::string& name) {
    return topic_for(name, eprosima::fastdds::dds::TypeSupport(new PubSubType()));
  }

  // `topic` restricted to the samples of one sensor_id (a content-filtered topic, created once).
  // The filter is this project's own class (kSensorFilterClass), which every Participant
  // registers: a writer in another eCompass process then filters before sending, so a reader
  // restricted to one sensor is not sent the others' samples at all; writers that do not know
  // the class (another vendor's) send everything and the reader filters on arrival. The filter
  // reads the key (sensor_id, the first member of every sample type) from the serialized
  // sample. Throws DdsError for a type without that key or an over-long id.
  eprosima::fastdds::dds::ContentFilteredTopic& sensor_topic(eprosima::fastdds::dds::Topic& topic,
                                                             const std::string& sensor_id);

  // Writer/reader QoS from the named XML profile, or the default QoS when the profile is not
  // defined in the loaded files (logged once).
  eprosima::fastdds::dds::DataWriterQos writer_qos(const std::string& profile) const;
  eprosima::fastdds::dds::DataReaderQos reader_qos(const std::string& profile) const;

  eprosima::fastdds::dds::DataWriter& create_writer(
      eprosima::fastdds::dds::Topic& topic, const eprosima::fastdds::dds::DataWriterQos& qos,
      eprosima::fastdds::dds::DataWriterListener* listener = nullptr);
  eprosima::fastdds::dds::DataReader& create_reader(
      eprosima::fastdds::dds::TopicDescription& topic,
      const eprosima::fastdds::dds::DataReaderQos& qos,
      eprosima::fastdds::dds::DataReaderListener* listener = nullptr,
      eprosima::fastdds::dds::StatusMask mask = eprosima::fastdds::dds::StatusMask::all());
  // A reader whose data goes to `on_data`'s handler, which must be bound already (throws
  // DdsError otherwise): so no sample, not even a durable one that arrives only once, can come
  // before the handler (data_callback.hpp).
  eprosima::fastdds::dds::DataReader& create_reader(
      eprosima::fastdds::dds::TopicDescription& topic,
      const eprosima::fastdds::dds::DataReaderQos& qos, DataCallback& on_data);

 private:
  // With DDS Security on, why creating an endpoint most likely failed; empty otherwise.
  std::string permission_hint(const std::string& action) const;
  eprosima::fastdds::dds::Topic& topic_for(const std::string& name,
                                           eprosima::fastdds::dds::TypeSupport type);

  ParticipantConfig config_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::map<std::string, eprosima::fastdds::dds::ContentFilteredTopic*> sensor_topics_;
  int exit_status_ = 1;  // set_exit_status
};

// The participant profile used when none is named.
inline constexpr const char* kDefaultParticipantProfile = "ecompass.participant";

// The content filter class of Participant::sensor_topic ("sensor_id = %0").
inline constexpr const char* kSensorFilterClass = "ECOMPASS_SENSOR_ID";

}  // namespace ecompass::dds
