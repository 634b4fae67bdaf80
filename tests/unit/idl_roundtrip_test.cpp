// Every IDL type survives CDR serialisation with boundary values: the wire contract.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "ecompass.h"
#include "ecompass/dds/bounded.hpp"
#include "ecompassPubSubTypes.h"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr auto kMaxU64 = std::numeric_limits<unsigned long long>::max();

template <typename PubSub, typename T>
T roundtrip(const T& in) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(
      type.getSerializedSizeProvider(const_cast<T*>(&in))());
  EXPECT_TRUE(type.serialize(const_cast<T*>(&in), &payload));
  T out;
  EXPECT_TRUE(type.deserialize(&payload, &out));
  return out;
}

// Bitwise equality, so that NaN == NaN (the policy: NaN passes through unchanged).
bool same(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

std::string max_sensor_id() {
  return std::string(ecompass::SENSOR_ID_MAX_LENGTH, 'S');
}

ecompass::Stamp max_stamp() {
  ecompass::Stamp s;
  s.sec(std::numeric_limits<int32_t>::max());
  s.nanosec(999999999u);
  return s;
}

TEST(IdlRoundTrip, MagSampleWithMaxLengthIdNaNAndMaxSequence) {
  ecompass::MagSample in;
  in.sensor_id(max_sensor_id());
  in.stamp(max_stamp());
  in.seq(kMaxU64);
  in.field_uT().x(-1300.0);
  in.field_uT().y(kNaN);
  in.field_uT().z(std::numeric_limits<double>::denorm_min());
  in.flags(ecompass::SAMPLE_FLAG_OUT_OF_RANGE | ecompass::SAMPLE_FLAG_SIMULATED);
  auto out = roundtrip<ecompass::MagSamplePubSubType>(in);
  EXPECT_EQ(out.sensor_id().to_string(), max_sensor_id());
  EXPECT_EQ(out.stamp().sec(), in.stamp().sec());
  EXPECT_EQ(out.stamp().nanosec(), 999999999u);
  EXPECT_EQ(out.seq(), kMaxU64);
  EXPECT_TRUE(same(out.field_uT().x(), -1300.0));
  EXPECT_TRUE(std::isnan(out.field_uT().y()));
  EXPECT_TRUE(same(out.field_uT().z(), in.field_uT().z()));
  EXPECT_EQ(out.flags(), in.flags());
}

TEST(IdlRoundTrip, SequenceWrapsToZero) {
  ecompass::AccelSample in;
  in.sensor_id("a");
  in.seq(kMaxU64);
  in.seq(in.seq() + 1);  // unsigned wrap, as DESIGN.md states for seq
  auto out = roundtrip<ecompass::AccelSamplePubSubType>(in);
  EXPECT_EQ(out.seq(), 0u);
}

TEST(IdlRoundTrip, AccelAndGyroSamples) {
  ecompass::AccelSample a;
  a.sensor_id("imu-front");
  a.seq(7);
  a.specific_force_mps2().z(-9.80665);
  a.specific_force_mps2().x(-std::numeric_limits<double>::infinity());
  auto ao = roundtrip<ecompass::AccelSamplePubSubType>(a);
  EXPECT_EQ(ao.sensor_id().to_string(), "imu-front");
  EXPECT_EQ(ao.seq(), 7u);
  EXPECT_DOUBLE_EQ(ao.specific_force_mps2().z(), -9.80665);
  EXPECT_TRUE(std::isinf(ao.specific_force_mps2().x()));

  ecompass::GyroSample g;
  g.sensor_id("");  // empty key is legal on the wire; components refuse it at configuration
  g.angular_rate_radps().y(34.9);
  g.flags(0xFFFFFFFFu);
  auto go = roundtrip<ecompass::GyroSamplePubSubType>(g);
  EXPECT_EQ(go.sensor_id().size(), 0u);
  EXPECT_DOUBLE_EQ(go.angular_rate_radps().y(), 34.9);
  EXPECT_EQ(go.flags(), 0xFFFFFFFFu);
}

TEST(IdlRoundTrip, MagCalibrationMatrixEnumsAndMaxHint) {
  ecompass::MagCalibration in;
  in.sensor_id(max_sensor_id());
  in.seq(kMaxU64 - 1);
  in.model(ecompass::CALIBRATION_FULL);
  in.quality(ecompass::QUALITY_POOR);
  in.hard_iron_uT().x(150.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) in.soft_iron().m()[r][c] = r * 3 + c + 0.5;
  in.field_uT(48.2);
  in.dip_deg(kNaN);
  in.heading_uncertainty_deg(1.7);
  in.samples(4294967295u);
  in.hint(std::string(ecompass::TEXT_MAX_LENGTH, 'h'));
  auto out = roundtrip<ecompass::MagCalibrationPubSubType>(in);
  EXPECT_EQ(out.model(), ecompass::CALIBRATION_FULL);
  EXPECT_EQ(out.quality(), ecompass::QUALITY_POOR);
  EXPECT_EQ(out.seq(), kMaxU64 - 1);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(out.soft_iron().m()[r][c], r * 3 + c + 0.5);
  EXPECT_TRUE(std::isnan(out.dip_deg()));
  EXPECT_EQ(out.samples(), 4294967295u);
  EXPECT_EQ(out.hint().size(), ecompass::TEXT_MAX_LENGTH);
}

TEST(IdlRoundTrip, CalibratedMagSample) {
  ecompass::CalibratedMagSample in;
  in.sensor_id("m");
  in.seq(1);
  in.calibration_sequence(kMaxU64);
  in.field_uT().x(kNaN);
  in.flags(ecompass::SAMPLE_FLAG_UNCALIBRATED);
  auto out = roundtrip<ecompass::CalibratedMagSamplePubSubType>(in);
  EXPECT_EQ(out.calibration_sequence(), kMaxU64);
  EXPECT_TRUE(std::isnan(out.field_uT().x()));
  EXPECT_EQ(out.flags(), ecompass::SAMPLE_FLAG_UNCALIBRATED);
}

TEST(IdlRoundTrip, HeadingAllFields) {
  ecompass::Heading in;
  in.sensor_id(max_sensor_id());
  in.stamp(max_stamp());
  in.seq(kMaxU64);
  in.magnetic_heading_deg(359.999999);
  in.true_heading_deg(kNaN);
  in.declination_deg(kNaN);
  in.roll_deg(-180.0);
  in.pitch_deg(90.0);
  in.orientation().w(std::sqrt(0.5));
  in.orientation().z(-std::sqrt(0.5));
  in.heading_sigma_deg(0.25);
  in.status_flags(ecompass::HEADING_FLAG_MAG_DISTURBED |
                  ecompass::HEADING_FLAG_TRUE_HEADING_INVALID);
  in.filter(ecompass::FILTER_UKF);
  in.producer(std::string(ecompass::COMPONENT_ID_MAX_LENGTH, 'p'));
  auto out = roundtrip<ecompass::HeadingPubSubType>(in);
  EXPECT_EQ(out.sensor_id().to_string(), max_sensor_id());
  EXPECT_EQ(out.seq(), kMaxU64);
  EXPECT_DOUBLE_EQ(out.magnetic_heading_deg(), 359.999999);
  EXPECT_TRUE(std::isnan(out.true_heading_deg()));
  EXPECT_DOUBLE_EQ(out.roll_deg(), -180.0);
  EXPECT_DOUBLE_EQ(out.pitch_deg(), 90.0);
  EXPECT_DOUBLE_EQ(out.orientation().z(), -std::sqrt(0.5));
  EXPECT_EQ(out.status_flags(), in.status_flags());
  EXPECT_EQ(out.filter(), ecompass::FILTER_UKF);
  EXPECT_EQ(out.producer().size(), ecompass::COMPONENT_ID_MAX_LENGTH);
}

TEST(IdlRoundTrip, ComponentStatusWithFullCounterSequence) {
  ecompass::ComponentStatus in;
  in.component_id(std::string(ecompass::COMPONENT_ID_MAX_LENGTH, 'c'));
  in.kind(ecompass::COMPONENT_CALIBRATOR);
  in.health(ecompass::HEALTH_WARNING);
  in.detail("calibrating 63%");
  in.progress_pct(kNaN);
  for (unsigned i = 0; i < ecompass::MAX_COUNTERS; ++i) {
    ecompass::Counter c;
    c.name(std::string(32, static_cast<char>('a' + i % 26)));
    c.value(kMaxU64 - i);
    in.counters().push_back(c);
  }
  auto out = roundtrip<ecompass::ComponentStatusPubSubType>(in);
  ASSERT_EQ(out.counters().size(), ecompass::MAX_COUNTERS);
  EXPECT_EQ(out.counters()[31].value(), kMaxU64 - 31);
  EXPECT_EQ(out.counters()[0].name().size(), 32u);
  EXPECT_EQ(out.health(), ecompass::HEALTH_WARNING);
  EXPECT_EQ(out.detail().to_string(), "calibrating 63%");
  EXPECT_TRUE(std::isnan(out.progress_pct()));
}

TEST(IdlRoundTrip, CalibrationCommand) {
  ecompass::CalibrationCommand in;
  in.sensor_id("");
  in.command(ecompass::CALIBRATION_COMMAND_RELOAD);
  in.seq(3);
  auto out = roundtrip<ecompass::CalibrationCommandPubSubType>(in);
  EXPECT_EQ(out.command(), ecompass::CALIBRATION_COMMAND_RELOAD);
  EXPECT_EQ(out.seq(), 3u);
}

TEST(IdlKeys, SensorIdIsTheInstanceKey) {
  ecompass::HeadingPubSubType type;
  ASSERT_TRUE(type.m_isGetKeyDefined);
  ecompass::Heading a, b, c;
  a.sensor_id("front");
  a.magnetic_heading_deg(10);
  b.sensor_id("front");
  b.magnetic_heading_deg(200);
  c.sensor_id("rear");
  eprosima::fastrtps::rtps::InstanceHandle_t ha, hb, hc;
  ASSERT_TRUE(type.getKey(&a, &ha));
  ASSERT_TRUE(type.getKey(&b, &hb));
  ASSERT_TRUE(type.getKey(&c, &hc));
  EXPECT_EQ(ha, hb);  // same sensor, different values: one instance
  EXPECT_NE(ha, hc);
}

TEST(BoundedFields, OverLongValuesAreRefusedWithTheFieldNamed) {
  ecompass::MagSample s;
  EXPECT_TRUE(ecompass::dds::assign_bounded(s.sensor_id(), max_sensor_id(), "sensor_id"));
  const auto too_long =
      ecompass::dds::assign_bounded(s.sensor_id(), max_sensor_id() + "X", "sensor_id");
  EXPECT_FALSE(too_long);
  EXPECT_EQ(too_long.error(), "sensor_id: 33 bytes, at most 32");
  EXPECT_EQ(s.sensor_id().to_string(), max_sensor_id());  // unchanged
  EXPECT_THROW(ecompass::dds::assign_prechecked(s.sensor_id(), max_sensor_id() + "X", "sensor_id"),
               std::logic_error);
  EXPECT_EQ(s.sensor_id().to_string(), max_sensor_id());  // unchanged

  std::vector<ecompass::Counter> counters(ecompass::MAX_COUNTERS + 1);
  const auto too_many = ecompass::dds::check_bounded(counters, ecompass::MAX_COUNTERS, "counters");
  EXPECT_FALSE(too_many);
  EXPECT_EQ(too_many.error(), "counters: 33 elements, at most 32");
}

}  // namespace
