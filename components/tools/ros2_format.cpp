#include "ros2_format.hpp"

#include <fmt/format.h>

namespace ecompass::tools {

namespace {
std::string stamp(const std_msgs::msg::Header& h) {
  return fmt::format("{}.{:09d}", h.stamp().sec(), h.stamp().nanosec());
}
std::string vec_csv(const geometry_msgs::msg::Vector3& v) {
  return fmt::format("{:.9g},{:.9g},{:.9g}", v.x(), v.y(), v.z());
}
std::string vec_text(const geometry_msgs::msg::Vector3& v) {
  return fmt::format("({:.6g}, {:.6g}, {:.6g})", v.x(), v.y(), v.z());
}
// The diagonal of a row-major 3x3 covariance.
template <typename Cov>
std::string diagonal_csv(const Cov& c) {
  return fmt::format("{:.9g},{:.9g},{:.9g}", c[0], c[4], c[8]);
}
template <typename Cov>
std::string diagonal_text(const Cov& c) {
  return c[0] == -1.0 ? "none" : fmt::format("diag({:.3g}, {:.3g}, {:.3g})", c[0], c[4], c[8]);
}
}  // namespace

std::string TopicFormat<sensor_msgs::msg::Imu>::header() {
  return "frame_id,stamp_s,qx,qy,qz,qw,orientation_cov_xx,orientation_cov_yy,orientation_cov_zz,"
         "angular_velocity_x,angular_velocity_y,angular_velocity_z,angular_velocity_cov_xx,"
         "angular_velocity_cov_yy,angular_velocity_cov_zz,linear_acceleration_x,"
         "linear_acceleration_y,linear_acceleration_z,linear_acceleration_cov_xx,"
         "linear_acceleration_cov_yy,linear_acceleration_cov_zz";
}
std::string TopicFormat<sensor_msgs::msg::Imu>::csv(const sensor_msgs::msg::Imu& m) {
  const auto& q = m.orientation();
  return fmt::format(
      "{},{},{:.9g},{:.9g},{:.9g},{:.9g},{},{},{},{},{}", m.header().frame_id(), stamp(m.header()),
      q.x(), q.y(), q.z(), q.w(), diagonal_csv(m.orientation_covariance()),
      vec_csv(m.angular_velocity()), diagonal_csv(m.angular_velocity_covariance()),
      vec_csv(m.linear_acceleration()), diagonal_csv(m.linear_acceleration_covariance()));
}
std::string TopicFormat<sensor_msgs::msg::Imu>::text(const sensor_msgs::msg::Imu& m) {
  const auto& q = m.orientation();
  return fmt::format(
      "[{}] {} orientation (x,y,z,w)=({:.5f}, {:.5f}, {:.5f}, {:.5f}) cov {}  angular_velocity {} "
      "rad/s cov {}  linear_acceleration {} m/s^2 cov {}",
      m.header().frame_id(), stamp(m.header()), q.x(), q.y(), q.z(), q.w(),
      diagonal_text(m.orientation_covariance()), vec_text(m.angular_velocity()),
      diagonal_text(m.angular_velocity_covariance()), vec_text(m.linear_acceleration()),
      diagonal_text(m.linear_acceleration_covariance()));
}

std::string TopicFormat<sensor_msgs::msg::MagneticField>::header() {
  return "frame_id,stamp_s,magnetic_field_x_T,magnetic_field_y_T,magnetic_field_z_T,cov_xx,cov_yy,"
         "cov_zz";
}
std::string TopicFormat<sensor_msgs::msg::MagneticField>::csv(
    const sensor_msgs::msg::MagneticField& m) {
  return fmt::format("{},{},{},{}", m.header().frame_id(), stamp(m.header()),
                     vec_csv(m.magnetic_field()), diagonal_csv(m.magnetic_field_covariance()));
}
std::string TopicFormat<sensor_msgs::msg::MagneticField>::text(
    const sensor_msgs::msg::MagneticField& m) {
  return fmt::format("[{}] {} magnetic_field {} T", m.header().frame_id(), stamp(m.header()),
                     vec_text(m.magnetic_field()));
}

std::string TopicFormat<geometry_msgs::msg::Vector3Stamped>::header() {
  return "frame_id,stamp_s,roll_deg,pitch_deg,heading_deg";
}
std::string TopicFormat<geometry_msgs::msg::Vector3Stamped>::csv(
    const geometry_msgs::msg::Vector3Stamped& m) {
  return fmt::format("{},{},{}", m.header().frame_id(), stamp(m.header()), vec_csv(m.vector()));
}
std::string TopicFormat<geometry_msgs::msg::Vector3Stamped>::text(
    const geometry_msgs::msg::Vector3Stamped& m) {
  return fmt::format("[{}] {} heading={:7.2f} deg  pitch={:6.2f}  roll={:7.2f}",
                     m.header().frame_id(), stamp(m.header()), m.vector().z(), m.vector().y(),
                     m.vector().x());
}

std::optional<Ros2Kind> ros2_kind(const std::string& dds_topic) {
  if (dds_topic.rfind("rt/", 0) != 0) return std::nullopt;
  const std::string last = dds_topic.substr(dds_topic.find_last_of('/') + 1);
  if (last == "imu" || last == "imu_raw") return Ros2Kind::kImu;
  if (last == "mag" || last == "mag_raw") return Ros2Kind::kMagneticField;
  if (last == "heading") return Ros2Kind::kHeading;
  return std::nullopt;
}

const char* ros2_type_name(Ros2Kind kind) {
  switch (kind) {
    case Ros2Kind::kImu:
      return "sensor_msgs/msg/Imu";
    case Ros2Kind::kMagneticField:
      return "sensor_msgs/msg/MagneticField";
    case Ros2Kind::kHeading:
      return "geometry_msgs/msg/Vector3Stamped";
  }
  return "?";
}

}  // namespace ecompass::tools
