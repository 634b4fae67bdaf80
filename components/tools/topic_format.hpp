// Text and CSV renderings of every ecompass topic type, for `ecompass echo` and the demo.
#pragma once

#include <string>

#include "ecompass.h"

namespace ecompass::tools {

template <typename T>
struct TopicFormat;  // header(), csv(const T&), text(const T&)

// Declares TopicFormat<T> (also for the ROS 2 messages: ros2_format.hpp).
#define ECOMPASS_DECLARE_TOPIC_FORMAT(T) \
  template <>                            \
  struct TopicFormat<T> {                \
    static std::string header();         \
    static std::string csv(const T& s);  \
    static std::string text(const T& s); \
  };

ECOMPASS_DECLARE_TOPIC_FORMAT(MagSample)
ECOMPASS_DECLARE_TOPIC_FORMAT(AccelSample)
ECOMPASS_DECLARE_TOPIC_FORMAT(GyroSample)
ECOMPASS_DECLARE_TOPIC_FORMAT(ImuSample)
ECOMPASS_DECLARE_TOPIC_FORMAT(CalibratedMagSample)
ECOMPASS_DECLARE_TOPIC_FORMAT(MagCalibration)
ECOMPASS_DECLARE_TOPIC_FORMAT(Heading)
ECOMPASS_DECLARE_TOPIC_FORMAT(ComponentStatus)
ECOMPASS_DECLARE_TOPIC_FORMAT(CalibrationCommand)

const char* health_name(Health h);
const char* filter_name(FilterKind f);
const char* model_name(CalibrationModel m);
// "MAG_DISTURBED|AT_REST" for a HEADING_FLAG_* mask ("-" when zero).
std::string heading_flags_text(unsigned long flags);

}  // namespace ecompass::tools
