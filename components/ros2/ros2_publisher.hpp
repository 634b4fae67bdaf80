// ROS 2 output of a component (--ros2): standard ROS 2 messages on ROS 2's wire names, so a ROS 2
// node subscribes with nothing of ours (README "ROS 2"). Takes the contents the DDS-free core
// builds (ros_messages.hpp) and writes them with the types generated in idl/ros2. One set of
// writers per sensor module, names per ros_names.hpp: the primary module's made at once, any
// other's by make_pending_writers() after its first message, from the component's own thread.
// (publish() runs in Fast DDS's receive thread in the fusion, and a DataWriter created there
// deadlocked the process.)
//   fusion: rt/ecompass/imu (sensor_msgs/Imu), rt/ecompass/mag (sensor_msgs/MagneticField,
//           calibrated), rt/ecompass/heading (geometry_msgs/Vector3Stamped)
//   reader: rt/ecompass/imu_raw (sensor_msgs/Imu without orientation), rt/ecompass/mag_raw
// Counters: ros2_imu, ros2_mag, ros2_heading (written), ros2_not_newer (a republished estimate
// whose stamp did not advance: ROS consumers take a repeated stamp as a new measurement: not
// sent), ros2_dropped (not sent, with one warning per reason: a stamp ROS's int32 seconds cannot
// hold, a sensor whose ROS name another one has or that has none, or a message of a sensor whose
// writers are not made yet).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "ecompass/component/status_reporter.hpp"
#include "ecompass/dds/participant.hpp"
#include "ros_messages.hpp"

namespace ecompass::ros2 {

struct Ros2Options {
  bool enabled = false;               // --ros2
  std::string frame_id = "imu_link";  // --frame-id: header.frame_id of the primary sensor
};
// --ros2 and --frame-id (config keys ros2, frame-id).
void add_ros2_options(CLI::App& app, Ros2Options& options);

// The topic names under a sensor's prefix; an empty name is not published.
struct Ros2Topics {
  std::string imu, mag, heading;
};
inline const Ros2Topics kFusionTopics{"imu", "mag", "heading"};
inline const Ros2Topics kReaderTopics{"imu_raw", "mag_raw", ""};

inline constexpr const char* kRos2WriterProfile = "ecompass.ros2.writer";
inline constexpr const char* kRos2ReaderProfile = "ecompass.ros2.reader";

class Ros2Publisher {
 public:
  // `primary_sensor`: the sensor published on rt/ecompass/... directly (ros_names.hpp).
  Ros2Publisher(dds::Participant& participant, const Ros2Topics& topics,
                const std::string& primary_sensor, const std::string& frame_id);
  ~Ros2Publisher();
  Ros2Publisher(const Ros2Publisher&) = delete;
  Ros2Publisher& operator=(const Ros2Publisher&) = delete;

  void publish(const std::string& sensor, const ImuContent& imu);
  void publish(const std::string& sensor, const MagContent& mag);
  void publish(const std::string& sensor, const HeadingContent& heading);

  // Makes the writers of the sensors first seen since the last call. From the component's own
  // thread, holding no lock that publish()'s callers hold.
  void make_pending_writers();

  void add_counters(component::Counters& counters) const;
  // Waits (bounded) until what was written is acknowledged, before the process exits.
  void flush();

 private:
  struct Sensor;
  // The sensor's writers; null (the message dropped) until they are made. Under mutex_.
  Sensor* sensor(const std::string& id);
  std::unique_ptr<Sensor> make_writers(const std::string& id);
  void drop(const std::string& reason);

  dds::Participant& participant_;
  Ros2Topics topics_;
  std::string primary_, frame_id_;
  mutable std::mutex mutex_;                                // the members below
  std::map<std::string, std::unique_ptr<Sensor>> sensors_;  // null: not published
  std::set<std::string> pending_;                           // first seen, writers not made yet
  std::map<std::string, std::string> prefix_owner_;         // topic prefix -> sensor_id
  std::set<std::string> warned_;                            // drop reasons already logged
  std::uint64_t imu_ = 0, mag_ = 0, heading_ = 0, not_newer_ = 0, dropped_ = 0;
};

}  // namespace ecompass::ros2
