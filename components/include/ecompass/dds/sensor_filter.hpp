// The content filter behind Participant::sensor_topic: passes the samples whose sensor_id (the
// key, the first member of every eCompass sample type) equals the filter's parameter. It reads
// only the key from the serialized sample (CDR, either byte order), so a writer can filter
// before sending at the cost of a string compare. Registered on every Participant under
// kSensorFilterClass; expression "sensor_id = %0", one parameter: the id, optionally in quotes.
#pragma once

#include <fastdds/dds/topic/IContentFilter.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>
#include <string>

namespace ecompass::dds {

// Fast DDS's filter interfaces have no virtual destructor; these objects are only ever deleted
// as their own type (SensorIdFilterFactory::delete_content_filter, a static factory).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"

class SensorIdFilter final : public eprosima::fastdds::dds::IContentFilter {
 public:
  explicit SensorIdFilter(std::string sensor_id) : sensor_id_(std::move(sensor_id)) {}
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo& info,
                const GUID_t& reader_guid) const override;
  // The same test on raw bytes: encapsulation header, then the CDR string.
  bool matches(const unsigned char* data, std::size_t length) const;
  const std::string& sensor_id() const { return sensor_id_; }

 private:
  std::string sensor_id_;
};

class SensorIdFilterFactory : public eprosima::fastdds::dds::IContentFilterFactory {
 public:
  // Accepts the eCompass sample types only (those keyed by a leading sensor_id).
  ReturnCode_t create_content_filter(const char* filter_class_name, const char* type_name,
                                     const eprosima::fastdds::dds::TopicDataType* data_type,
                                     const char* filter_expression,
                                     const ParameterSeq& filter_parameters,
                                     eprosima::fastdds::dds::IContentFilter*& filter) override;
  ReturnCode_t delete_content_filter(const char* filter_class_name,
                                     eprosima::fastdds::dds::IContentFilter* filter) override;
  static SensorIdFilterFactory& instance();
};

#pragma GCC diagnostic pop

}  // namespace ecompass::dds
