#include "topic_format.hpp"

#include <fmt/format.h>

#include "ecompass/dds/time.hpp"

namespace ecompass::tools {

namespace {
std::string stamp(const Stamp& s) {
  return fmt::format("{}.{:09d}", s.sec(), s.nanosec());
}
// A text field of a CSV row (RFC 4180): quoted, with its quotes doubled; csv_field only when it
// holds a comma, a quote or a line break (an id like "a,b" shifted every later column).
std::string csv_quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}
std::string csv_field(const std::string& text) {
  return text.find_first_of(",\"\r\n") == std::string::npos ? text : csv_quoted(text);
}
std::string vec_csv(const Vector3& v) {
  return fmt::format("{:.6g},{:.6g},{:.6g}", v.x(), v.y(), v.z());
}
std::string vec_text(const Vector3& v) {
  return fmt::format("({:9.3f}, {:9.3f}, {:9.3f})", v.x(), v.y(), v.z());
}
template <typename S>
std::string sample_header(const char* what) {
  return fmt::format("sensor_id,stamp_s,seq,{0}_x,{0}_y,{0}_z,flags", what);
}
template <typename S>
std::string sample_csv(const S& s, const Vector3& v) {
  return fmt::format("{},{},{},{},{}", csv_field(s.sensor_id().to_string()), stamp(s.stamp()),
                     s.seq(), vec_csv(v), s.flags());
}
template <typename S>
std::string sample_text(const S& s, const Vector3& v, const char* unit) {
  return fmt::format("[{}] {} seq={} {} {} flags=0x{:x}", s.sensor_id().to_string(),
                     stamp(s.stamp()), s.seq(), vec_text(v), unit, s.flags());
}
}  // namespace

const char* health_name(Health h) {
  switch (h) {
    case HEALTH_OK:
      return "OK";
    case HEALTH_WARNING:
      return "WARNING";
    case HEALTH_ERROR:
      return "ERROR";
    case HEALTH_STOPPED:
      return "STOPPED";
  }
  return "?";
}

const char* filter_name(FilterKind f) {
  switch (f) {
    case FILTER_KF:
      return "kf";
    case FILTER_EKF:
      return "ekf";
    case FILTER_UKF:
      return "ukf";
  }
  return "?";
}

const char* model_name(CalibrationModel m) {
  switch (m) {
    case CALIBRATION_NONE:
      return "none";
    case CALIBRATION_SPHERE:
      return "sphere";
    case CALIBRATION_DIAGONAL:
      return "diag";
    case CALIBRATION_FULL:
      return "full";
  }
  return "?";
}

std::string heading_flags_text(unsigned long flags) {
  static const std::pair<unsigned long, const char*> kNames[] = {
      {HEADING_FLAG_INITIALIZING, "INITIALIZING"},
      {HEADING_FLAG_MAG_DISTURBED, "MAG_DISTURBED"},
      {HEADING_FLAG_ACCEL_DISTURBED, "ACCEL_DISTURBED"},
      {HEADING_FLAG_AT_REST, "AT_REST"},
      {HEADING_FLAG_UNCALIBRATED, "UNCALIBRATED"},
      {HEADING_FLAG_STALE_INPUT, "STALE_INPUT"},
      {HEADING_FLAG_GIMBAL, "GIMBAL"},
      {HEADING_FLAG_SAMPLE_SKIPPED, "SAMPLE_SKIPPED"},
      {HEADING_FLAG_NO_GYRO, "NO_GYRO"},
      {HEADING_FLAG_TRUE_HEADING_INVALID, "TRUE_HEADING_INVALID"}};
  std::string out;
  for (const auto& [bit, name] : kNames) {
    if (flags & bit) out += (out.empty() ? "" : "|") + std::string(name);
  }
  return out.empty() ? "-" : out;
}

std::string TopicFormat<MagSample>::header() {
  return sample_header<MagSample>("field_uT");
}
std::string TopicFormat<MagSample>::csv(const MagSample& s) {
  return sample_csv(s, s.field_uT());
}
std::string TopicFormat<MagSample>::text(const MagSample& s) {
  return sample_text(s, s.field_uT(), "uT");
}

std::string TopicFormat<AccelSample>::header() {
  return sample_header<AccelSample>("accel_mps2");
}
std::string TopicFormat<AccelSample>::csv(const AccelSample& s) {
  return sample_csv(s, s.specific_force_mps2());
}
std::string TopicFormat<AccelSample>::text(const AccelSample& s) {
  return sample_text(s, s.specific_force_mps2(), "m/s^2");
}

std::string TopicFormat<GyroSample>::header() {
  return sample_header<GyroSample>("rate_radps");
}
std::string TopicFormat<GyroSample>::csv(const GyroSample& s) {
  return sample_csv(s, s.angular_rate_radps());
}
std::string TopicFormat<GyroSample>::text(const GyroSample& s) {
  return sample_text(s, s.angular_rate_radps(), "rad/s");
}

std::string TopicFormat<ImuSample>::header() {
  return "sensor_id,stamp_s,seq,accel_mps2_x,accel_mps2_y,accel_mps2_z,accel_flags,rate_radps_x,"
         "rate_radps_y,rate_radps_z,gyro_flags";
}
std::string TopicFormat<ImuSample>::csv(const ImuSample& s) {
  return fmt::format("{},{},{},{},{},{},{}", csv_field(s.sensor_id().to_string()), stamp(s.stamp()),
                     s.seq(), vec_csv(s.specific_force_mps2()), s.accel_flags(),
                     vec_csv(s.angular_rate_radps()), s.gyro_flags());
}
std::string TopicFormat<ImuSample>::text(const ImuSample& s) {
  return fmt::format("[{}] {} seq={} {} m/s^2 flags=0x{:x} {} rad/s flags=0x{:x}",
                     s.sensor_id().to_string(), stamp(s.stamp()), s.seq(),
                     vec_text(s.specific_force_mps2()), s.accel_flags(),
                     vec_text(s.angular_rate_radps()), s.gyro_flags());
}

std::string TopicFormat<CalibratedMagSample>::header() {
  return "sensor_id,stamp_s,seq,field_uT_x,field_uT_y,field_uT_z,flags,calibration_seq";
}
std::string TopicFormat<CalibratedMagSample>::csv(const CalibratedMagSample& s) {
  return sample_csv(s, s.field_uT()) + fmt::format(",{}", s.calibration_sequence());
}
std::string TopicFormat<CalibratedMagSample>::text(const CalibratedMagSample& s) {
  return sample_text(s, s.field_uT(), "uT") +
         fmt::format(" calibration={}", s.calibration_sequence());
}

std::string TopicFormat<MagCalibration>::header() {
  return "sensor_id,stamp_s,seq,model,quality,hard_x,hard_y,hard_z,s00,s01,s02,s10,s11,s12,s20,s21,"
         "s22,field_uT,dip_deg,fit_error_pct,coverage_pct,heading_uncertainty_deg,samples";
}
std::string TopicFormat<MagCalibration>::csv(const MagCalibration& c) {
  const auto& m = c.soft_iron().m();
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                     csv_field(c.sensor_id().to_string()), stamp(c.stamp()), c.seq(),
                     model_name(c.model()), static_cast<int>(c.quality()),
                     vec_csv(c.hard_iron_uT()), m[0][0], m[0][1], m[0][2], m[1][0], m[1][1],
                     m[1][2], m[2][0], m[2][1], m[2][2], c.field_uT(), c.dip_deg(),
                     c.fit_error_pct(), c.coverage_pct(), c.heading_uncertainty_deg(), c.samples());
}
std::string TopicFormat<MagCalibration>::text(const MagCalibration& c) {
  return fmt::format(
      "[{}] calibration #{} model={} quality={} hard_iron={} uT field={:.2f} uT dip={:.1f} deg "
      "fit_error={:.2f}% coverage={:.0f}% heading_sigma={:.2f} deg samples={}{}",
      c.sensor_id().to_string(), c.seq(), model_name(c.model()),
      c.quality() == QUALITY_GOOD ? "good" : (c.quality() == QUALITY_POOR ? "poor" : "none"),
      vec_text(c.hard_iron_uT()), c.field_uT(), c.dip_deg(), c.fit_error_pct(), c.coverage_pct(),
      c.heading_uncertainty_deg(), c.samples(),
      c.hint().size() ? " hint: " + c.hint().to_string() : "");
}

std::string TopicFormat<Heading>::header() {
  return "sensor_id,stamp_s,seq,magnetic_heading_deg,true_heading_deg,declination_deg,roll_deg,"
         "pitch_deg,qw,qx,qy,qz,heading_sigma_deg,roll_sigma_deg,pitch_sigma_deg,status_flags,"
         "filter,producer,receive_s";
}
std::string TopicFormat<Heading>::csv(const Heading& h) {
  const auto& q = h.orientation();
  return fmt::format(
      "{},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.9f},{:.9f},{:.9f},{:.9f},{:.6f},"
      "{:.6f},{:.6f},{},{},{},{:.9f}",
      csv_field(h.sensor_id().to_string()), stamp(h.stamp()), h.seq(), h.magnetic_heading_deg(),
      h.true_heading_deg(), h.declination_deg(), h.roll_deg(), h.pitch_deg(), q.w(), q.x(), q.y(),
      q.z(), h.heading_sigma_deg(), h.roll_sigma_deg(), h.pitch_sigma_deg(), h.status_flags(),
      filter_name(h.filter()), csv_field(h.producer().to_string()), dds::wall_clock_ns() * 1e-9);
}
std::string TopicFormat<Heading>::text(const Heading& h) {
  return fmt::format(
      "[{}] {} seq={} heading={:7.2f} deg (true {:7.2f}) +-{:.2f}  pitch={:6.2f}  "
      "roll={:7.2f}  {} {} by {}",
      h.sensor_id().to_string(), stamp(h.stamp()), h.seq(), h.magnetic_heading_deg(),
      h.true_heading_deg(), h.heading_sigma_deg(), h.pitch_deg(), h.roll_deg(),
      filter_name(h.filter()), heading_flags_text(h.status_flags()), h.producer().to_string());
}

std::string TopicFormat<ComponentStatus>::header() {
  return "component_id,kind,sensor_id,stamp_s,health,progress_pct,detail,counters";
}
std::string TopicFormat<ComponentStatus>::csv(const ComponentStatus& s) {
  std::string counters;
  for (const auto& c : s.counters()) {
    counters +=
        (counters.empty() ? "" : ";") + c.name().to_string() + "=" + std::to_string(c.value());
  }
  return fmt::format("{},{},{},{},{},{:.1f},{},{}", csv_field(s.component_id().to_string()),
                     static_cast<int>(s.kind()), csv_field(s.sensor_id().to_string()),
                     stamp(s.stamp()), health_name(s.health()), s.progress_pct(),
                     csv_quoted(s.detail().to_string()), csv_quoted(counters));
}
std::string TopicFormat<ComponentStatus>::text(const ComponentStatus& s) {
  std::string counters;
  for (const auto& c : s.counters()) {
    counters += " " + c.name().to_string() + "=" + std::to_string(c.value());
  }
  return fmt::format("{:<40} {:<8} {}{}", s.component_id().to_string(), health_name(s.health()),
                     s.detail().to_string(), counters);
}

std::string TopicFormat<CalibrationCommand>::header() {
  return "sensor_id,stamp_s,seq,command";
}
std::string TopicFormat<CalibrationCommand>::csv(const CalibrationCommand& c) {
  return fmt::format("{},{},{},{}", csv_field(c.sensor_id().to_string()), stamp(c.stamp()), c.seq(),
                     static_cast<int>(c.command()));
}
std::string TopicFormat<CalibrationCommand>::text(const CalibrationCommand& c) {
  static const char* kNames[] = {"start-new", "reset", "reload"};
  return fmt::format("[{}] command #{} {}", c.sensor_id().to_string(), c.seq(),
                     kNames[static_cast<int>(c.command()) % 3]);
}

}  // namespace ecompass::tools
