#include "ros2_publisher.hpp"

#include <spdlog/spdlog.h>

#include "geometry_msgs/msg/Vector3StampedPubSubTypes.h"
#include "ros_names.hpp"
#include "sensor_msgs/msg/ImuPubSubTypes.h"
#include "sensor_msgs/msg/MagneticFieldPubSubTypes.h"

namespace ecompass::ros2 {

using eprosima::fastdds::dds::DataWriter;

void add_ros2_options(CLI::App& app, Ros2Options& options) {
  app.add_flag("--ros2", options.enabled,
               "Also publish ROS 2 messages (sensor_msgs/Imu, MagneticField, heading) on "
               "rt/ecompass/...");
  app.add_option("--frame-id", options.frame_id,
                 "header.frame_id of the ROS 2 messages (other sensor modules: <sensor>/<frame>)")
      ->check(CLI::Validator(
          [](std::string& text) {
            const std::string problem = frame_id_problem(text);
            return problem.empty() ? problem : "'" + text + "' " + problem;
          },
          "FRAME"))
      ->capture_default_str();
}

struct Ros2Publisher::Sensor {
  std::string frame_id;
  DataWriter* imu = nullptr;
  DataWriter* mag = nullptr;
  DataWriter* heading = nullptr;
  std::int64_t last_imu_ns = INT64_MIN, last_heading_ns = INT64_MIN;
};

namespace {

template <typename PubSub>
DataWriter* make_writer(dds::Participant& p, const std::string& prefix, const std::string& name) {
  if (name.empty()) return nullptr;
  return &p.create_writer(p.topic<PubSub>(prefix + "/" + name), p.writer_qos(kRos2WriterProfile));
}

// Header from a stamp, or false when ROS's Time cannot hold it.
bool fill_header(std_msgs::msg::Header& h, std::int64_t stamp_ns, const std::string& frame_id) {
  const auto t = ros_time_from_ns(stamp_ns);
  if (!t) return false;
  h.stamp().sec(t->sec);
  h.stamp().nanosec(t->nanosec);
  h.frame_id(frame_id);
  return true;
}

geometry_msgs::msg::Vector3 to_msg(const Eigen::Vector3d& v) {
  geometry_msgs::msg::Vector3 o;
  o.x(v.x());
  o.y(v.y());
  o.z(v.z());
  return o;
}

}  // namespace

Ros2Publisher::Ros2Publisher(dds::Participant& participant, const Ros2Topics& topics,
                             const std::string& primary_sensor, const std::string& frame_id)
    : participant_(participant), topics_(topics), primary_(primary_sensor), frame_id_(frame_id) {
  sensors_[primary_] = make_writers(primary_);
}

Ros2Publisher::~Ros2Publisher() = default;

void Ros2Publisher::drop(const std::string& reason) {
  ++dropped_;
  if (warned_.insert(reason).second) spdlog::warn("ROS 2: not sent: {}", reason);
}

Ros2Publisher::Sensor* Ros2Publisher::sensor(const std::string& id) {
  if (auto it = sensors_.find(id); it != sensors_.end()) {
    if (!it->second) drop("sensor '" + id + "' has no ROS name of its own");
    return it->second.get();
  }
  pending_.insert(id);
  drop("the first messages of sensor '" + id + "' (before its ROS 2 writers were made)");
  return nullptr;
}

std::unique_ptr<Ros2Publisher::Sensor> Ros2Publisher::make_writers(const std::string& id) {
  const auto names = sensor_ros_names(id, primary_, frame_id_);
  std::string owner;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (names) owner = prefix_owner_.emplace(names->topic_prefix, id).first->second;
  }
  if (!names || owner != id) {
    spdlog::warn("ROS 2: sensor '{}' not published: {}", id,
                 names ? "its ROS name " + names->topic_prefix + " is sensor '" + owner + "''s"
                       : std::string("it has no letter or digit for a ROS name"));
    return nullptr;
  }
  auto s = std::make_unique<Sensor>();
  s->frame_id = names->frame_id;
  s->imu =
      make_writer<sensor_msgs::msg::ImuPubSubType>(participant_, names->topic_prefix, topics_.imu);
  s->mag = make_writer<sensor_msgs::msg::MagneticFieldPubSubType>(participant_, names->topic_prefix,
                                                                  topics_.mag);
  s->heading = make_writer<geometry_msgs::msg::Vector3StampedPubSubType>(
      participant_, names->topic_prefix, topics_.heading);
  spdlog::info("ROS 2: sensor '{}' on {}/{{{}, {}{}}}, frame_id '{}'", id, names->topic_prefix,
               topics_.imu, topics_.mag, topics_.heading.empty() ? "" : ", " + topics_.heading,
               s->frame_id);
  return s;
}

void Ros2Publisher::make_pending_writers() {
  std::set<std::string> pending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending.swap(pending_);
  }
  for (const auto& id : pending) {
    auto writers = make_writers(id);  // no lock held: Fast DDS calls
    std::lock_guard<std::mutex> lock(mutex_);
    sensors_[id] = std::move(writers);
  }
}

void Ros2Publisher::publish(const std::string& sensor_id, const ImuContent& c) {
  std::lock_guard<std::mutex> lock(mutex_);
  Sensor* s = sensor(sensor_id);
  if (s == nullptr || s->imu == nullptr) return;
  if (c.stamp_ns <= s->last_imu_ns) {
    ++not_newer_;
    return;
  }
  sensor_msgs::msg::Imu m;
  if (!fill_header(m.header(), c.stamp_ns, s->frame_id)) {
    drop("a stamp ROS 2's Time cannot hold (before 1970 or after 2038-01-19)");
    return;
  }
  m.orientation().x(c.orientation.x());
  m.orientation().y(c.orientation.y());
  m.orientation().z(c.orientation.z());
  m.orientation().w(c.orientation.w());
  m.orientation_covariance(c.orientation_covariance);
  m.angular_velocity(to_msg(c.angular_velocity));
  m.angular_velocity_covariance(c.angular_velocity_covariance);
  m.linear_acceleration(to_msg(c.linear_acceleration));
  m.linear_acceleration_covariance(c.linear_acceleration_covariance);
  s->imu->write(&m);
  s->last_imu_ns = c.stamp_ns;
  ++imu_;
}

void Ros2Publisher::publish(const std::string& sensor_id, const MagContent& c) {
  std::lock_guard<std::mutex> lock(mutex_);
  Sensor* s = sensor(sensor_id);
  if (s == nullptr || s->mag == nullptr) return;
  sensor_msgs::msg::MagneticField m;
  if (!fill_header(m.header(), c.stamp_ns, s->frame_id)) {
    drop("a stamp ROS 2's Time cannot hold (before 1970 or after 2038-01-19)");
    return;
  }
  m.magnetic_field(to_msg(c.field_T));
  m.magnetic_field_covariance(c.covariance);
  s->mag->write(&m);
  ++mag_;
}

void Ros2Publisher::publish(const std::string& sensor_id, const HeadingContent& c) {
  std::lock_guard<std::mutex> lock(mutex_);
  Sensor* s = sensor(sensor_id);
  if (s == nullptr || s->heading == nullptr) return;
  if (c.stamp_ns <= s->last_heading_ns) {
    ++not_newer_;
    return;
  }
  geometry_msgs::msg::Vector3Stamped m;
  if (!fill_header(m.header(), c.stamp_ns, s->frame_id)) {
    drop("a stamp ROS 2's Time cannot hold (before 1970 or after 2038-01-19)");
    return;
  }
  m.vector(to_msg(c.roll_pitch_heading_deg));
  s->heading->write(&m);
  s->last_heading_ns = c.stamp_ns;
  ++heading_;
}

void Ros2Publisher::add_counters(component::Counters& c) const {
  std::lock_guard<std::mutex> lock(mutex_);
  c.emplace_back("ros2_imu", imu_);
  c.emplace_back("ros2_mag", mag_);
  if (!topics_.heading.empty()) c.emplace_back("ros2_heading", heading_);
  c.emplace_back("ros2_not_newer", not_newer_);
  c.emplace_back("ros2_dropped", dropped_);
}

void Ros2Publisher::flush() {
  std::lock_guard<std::mutex> lock(mutex_);
  const eprosima::fastrtps::Duration_t wait(2, 0);
  for (auto& [id, s] : sensors_) {
    if (!s) continue;
    for (DataWriter* w : {s->imu, s->mag, s->heading})
      if (w != nullptr) w->wait_for_acknowledgments(wait);
  }
}

}  // namespace ecompass::ros2
