// The accelerometer and gyroscope samples of one decoded frame, paired by module and stamp, as
// the reader publishes them on ecompass/raw/imu (`--imu-topic combined`): the CAN FD frame
// carries both at one instant, so its pair travels as one DDS sample instead of two. A frame with
// only one of them (a classic frame) gives a group with one part; magnetometer samples are not
// grouped. Pure: no DDS, unit-tested in transport_decoder_test.
//
//   decoder.decode(frame, samples);
//   group_imu_samples(samples, groups);   // groups point into `samples`
#pragma once

#include <cstdint>
#include <vector>

#include "ecompass/transport/sample_decoder.hpp"

namespace ecompass::transport {

struct ImuGroup {
  std::uint32_t sensor_id = 0;
  std::int64_t stamp_ns = 0;
  const SensorSample* accel = nullptr;  // null: this group has no accelerometer sample
  const SensorSample* gyro = nullptr;   // null: ... no gyroscope sample
};

// Replaces `out` with the groups of `samples` (in the order their first part appears). An
// accelerometer joins the first group of its module and stamp that has no accelerometer yet
// (likewise a gyroscope), else starts one; so nothing is dropped or merged twice. The pointers
// stay valid while `samples` is not changed.
void group_imu_samples(const std::vector<SensorSample>& samples, std::vector<ImuGroup>& out);

}  // namespace ecompass::transport
