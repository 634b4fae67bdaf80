#include "ecompass/dds/sensor_filter.hpp"

#include <cstring>
#include <set>

namespace ecompass::dds {

namespace {

using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;

// The types whose first member is `@key string<32> sensor_id` (idl/ecompass.idl).
bool keyed_by_sensor(const std::string& type_name) {
  static const std::set<std::string> types = {
      "ecompass::MagSample", "ecompass::AccelSample",       "ecompass::GyroSample",
      "ecompass::ImuSample", "ecompass::MagCalibration",    "ecompass::CalibratedMagSample",
      "ecompass::Heading",   "ecompass::CalibrationCommand"};
  return types.count(type_name) != 0;
}

std::string unquote(std::string s) {
  if (s.size() >= 2 && s.front() == '\'' && s.back() == '\'') s = s.substr(1, s.size() - 2);
  return s;
}

}  // namespace

bool SensorIdFilter::evaluate(const SerializedPayload& payload, const FilterSampleInfo&,
                              const GUID_t&) const {
  return matches(payload.data, payload.length);
}

bool SensorIdFilter::matches(const unsigned char* data, std::size_t length) const {
  // Encapsulation (2 bytes kind, 2 options); kind's low bit: little endian. Then the string:
  // uint32 length including the terminating NUL, the characters, NUL.
  if (data == nullptr || length < 8) return false;
  const bool little = (data[1] & 1) != 0;
  const unsigned char* n = data + 4;
  const std::uint32_t size =
      little ? (n[0] | n[1] << 8 | n[2] << 16 | static_cast<std::uint32_t>(n[3]) << 24)
             : (static_cast<std::uint32_t>(n[0]) << 24 | n[1] << 16 | n[2] << 8 | n[3]);
  if (size == 0 || size > length - 8 || size - 1 != sensor_id_.size()) return false;
  return std::memcmp(data + 8, sensor_id_.data(), sensor_id_.size()) == 0;
}

ReturnCode SensorIdFilterFactory::create_content_filter(
    const char*, const char* type_name, const eprosima::fastdds::dds::TopicDataType*,
    const char* filter_expression, const ParameterSeq& filter_parameters,
    eprosima::fastdds::dds::IContentFilter*& filter) {
  if (type_name == nullptr || !keyed_by_sensor(type_name)) return ReturnCode::RETCODE_BAD_PARAMETER;
  // The expression is null when only the parameters of an existing filter change.
  const bool expression_ok = filter_expression == nullptr
                                 ? filter != nullptr
                                 : std::string(filter_expression) == "sensor_id = %0";
  if (!expression_ok || filter_parameters.length() != 1) {
    return ReturnCode::RETCODE_BAD_PARAMETER;
  }
  std::string id = unquote(filter_parameters[0]);
  if (id.empty() || id.size() > 32) return ReturnCode::RETCODE_BAD_PARAMETER;
  // Fast DDS calls again with the previous instance when the parameters change: replace it.
  delete static_cast<SensorIdFilter*>(filter);
  filter = new SensorIdFilter(std::move(id));
  return ReturnCode::RETCODE_OK;
}

ReturnCode SensorIdFilterFactory::delete_content_filter(
    const char*, eprosima::fastdds::dds::IContentFilter* filter) {
  delete static_cast<SensorIdFilter*>(filter);
  return ReturnCode::RETCODE_OK;
}

SensorIdFilterFactory& SensorIdFilterFactory::instance() {
  static SensorIdFilterFactory factory;
  return factory;
}

}  // namespace ecompass::dds
