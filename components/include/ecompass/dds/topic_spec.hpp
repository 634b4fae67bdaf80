// A topic's name, its type and the QoS profiles of its endpoints, carried together, so a reader
// or writer cannot be made on "ecompass/raw/mag" with the wrong type or a stray profile.
#pragma once

#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"

namespace ecompass::dds {

template <typename PubSubT>
struct TopicSpec {
  using PubSub = PubSubT;
  using Sample = typename PubSubT::type;
  const char* name;
  const char* reader_profile;  // XML QoS profile of its readers (deploy/profiles/)
  const char* writer_profile;  // ... and of its writers
};

namespace specs {
inline constexpr TopicSpec<MagSamplePubSubType> kRawMag{topics::kRawMag, "ecompass.sample.reader",
                                                        "ecompass.sample.writer"};
inline constexpr TopicSpec<AccelSamplePubSubType> kRawAccel{
    topics::kRawAccel, "ecompass.sample.reader", "ecompass.sample.writer"};
inline constexpr TopicSpec<GyroSamplePubSubType> kRawGyro{
    topics::kRawGyro, "ecompass.sample.reader", "ecompass.sample.writer"};
inline constexpr TopicSpec<ImuSamplePubSubType> kRawImu{topics::kRawImu, "ecompass.sample.reader",
                                                        "ecompass.sample.writer"};
inline constexpr TopicSpec<CalibratedMagSamplePubSubType> kCalibratedMag{
    topics::kCalibratedMag, "ecompass.sample.reader", "ecompass.sample.writer"};
inline constexpr TopicSpec<MagCalibrationPubSubType> kCalibrationMag{
    topics::kCalibrationMag, "ecompass.calibration.reader", "ecompass.calibration.writer"};
inline constexpr TopicSpec<CalibrationCommandPubSubType> kCalibrationCommand{
    topics::kCalibrationCommand, "ecompass.command.reader", "ecompass.command.writer"};
inline constexpr TopicSpec<HeadingPubSubType> kHeading{topics::kHeading, "ecompass.heading.reader",
                                                       "ecompass.heading.writer"};
inline constexpr TopicSpec<ComponentStatusPubSubType> kStatus{
    topics::kStatus, "ecompass.status.reader", "ecompass.status.writer"};
}  // namespace specs

}  // namespace ecompass::dds
