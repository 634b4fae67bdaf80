// Text and CSV renderings of the ROS 2 messages eCompass publishes (--ros2), for `ecompass echo`
// and `ecompass status`; the same TopicFormat shape as topic_format.hpp.
#pragma once

#include <optional>
#include <string>

#include "geometry_msgs/msg/Vector3Stamped.h"
#include "sensor_msgs/msg/Imu.h"
#include "sensor_msgs/msg/MagneticField.h"
#include "topic_format.hpp"

namespace ecompass::tools {

ECOMPASS_DECLARE_TOPIC_FORMAT(sensor_msgs::msg::Imu)
ECOMPASS_DECLARE_TOPIC_FORMAT(sensor_msgs::msg::MagneticField)
ECOMPASS_DECLARE_TOPIC_FORMAT(geometry_msgs::msg::Vector3Stamped)

// The ROS 2 message kinds on our topics, told by the topic's last name (components/ros2).
enum class Ros2Kind { kImu, kMagneticField, kHeading };
// For a DDS topic name "rt/..." ending in imu or imu_raw, mag or mag_raw, or heading; nullopt
// for any other name.
std::optional<Ros2Kind> ros2_kind(const std::string& dds_topic);
// "sensor_msgs/msg/Imu" etc.
const char* ros2_type_name(Ros2Kind kind);

}  // namespace ecompass::tools
