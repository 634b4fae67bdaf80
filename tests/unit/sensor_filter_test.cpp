// SensorIdFilter (the content filter of Participant::sensor_topic): reads the leading sensor_id
// of a serialized sample, in either byte order, and passes exactly its sensor; a truncated or
// lying length passes nothing.
#include "ecompass/dds/sensor_filter.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "ecompassPubSubTypes.h"

using ecompass::dds::SensorIdFilter;
using eprosima::fastrtps::rtps::SerializedPayload_t;

namespace {

template <typename PubSub, typename Sample>
SerializedPayload_t serialize(Sample& s) {
  PubSub type;
  SerializedPayload_t payload(type.getSerializedSizeProvider(&s)());
  EXPECT_TRUE(type.serialize(&s, &payload));
  return payload;
}

}  // namespace

TEST(SensorIdFilter, PassesOnlyItsOwnSensorOfEverySampleType) {
  const SensorIdFilter front("front");
  ecompass::MagSample m;
  m.sensor_id("front");
  auto p = serialize<ecompass::MagSamplePubSubType>(m);
  EXPECT_TRUE(front.matches(p.data, p.length));
  EXPECT_FALSE(SensorIdFilter("rear").matches(p.data, p.length));
  EXPECT_FALSE(SensorIdFilter("fron").matches(p.data, p.length)) << "a prefix is not the id";
  EXPECT_FALSE(SensorIdFilter("front2").matches(p.data, p.length));
  ecompass::Heading h;
  h.sensor_id("front");
  auto ph = serialize<ecompass::HeadingPubSubType>(h);
  EXPECT_TRUE(front.matches(ph.data, ph.length));
  ecompass::CalibratedMagSample c;
  c.sensor_id("rear");
  auto pc = serialize<ecompass::CalibratedMagSamplePubSubType>(c);
  EXPECT_FALSE(front.matches(pc.data, pc.length));
}

TEST(SensorIdFilter, ReadsBigEndianAndRefusesTruncatedOrLyingLengths) {
  const SensorIdFilter front("front");
  // CDR big endian: encapsulation 0x0000, options, then length 6 ("front" + NUL).
  std::vector<unsigned char> be = {0, 0, 0, 0, 0, 0, 0, 6, 'f', 'r', 'o', 'n', 't', 0};
  EXPECT_TRUE(front.matches(be.data(), be.size()));
  EXPECT_FALSE(front.matches(be.data(), 12)) << "truncated";
  std::vector<unsigned char> lying = {0,    1,   0,   0,   0xff, 0xff, 0xff,
                                      0xff, 'f', 'r', 'o', 'n',  't',  0};
  EXPECT_FALSE(front.matches(lying.data(), lying.size()));
  EXPECT_FALSE(front.matches(nullptr, 0));
}
