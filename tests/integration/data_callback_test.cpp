// DataCallback with readers made by Participant::create_reader(topic, qos, callback): the readers
// stay disabled until bind() has installed the handler, so a durable sample written before the
// component was ready (the calibration is published once) still reaches the handler. Were the
// reader enabled at creation, that sample's one notification would find no handler and the test
// would time out waiting for it.
#include <gtest/gtest.h>

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "ecompass.h"
#include "ecompassPubSubTypes.h"
#include "ecompass/dds/data_callback.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/topics.hpp"
#include "process.hpp"

namespace {
using namespace std::chrono_literals;
using ecompass::MagCalibration;
using ecompass::MagCalibrationPubSubType;
namespace dds = ecompass::dds;
using eprosima::fastrtps::types::ReturnCode_t;

dds::ParticipantConfig named(const char* name) {
  dds::ParticipantConfig c;
  c.name = name;
  return dds::with_environment(c);
}

class DataCallbackTest : public ecompass::test::DdsTest {};

TEST_F(DataCallbackTest, DurableSampleWrittenBeforeBindReachesTheHandler) {
  dds::Participant writer_side(named("data_callback_test_writer"));
  auto& writer = writer_side.create_writer(writer_side.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag),
                                           writer_side.writer_qos("ecompass.calibration.writer"));
  MagCalibration c;
  c.sensor_id("front");
  c.seq(7);
  ASSERT_TRUE(writer.write(&c));

  std::mutex got_mutex;
  std::vector<unsigned long long> got;
  dds::DataCallback on_data;
  dds::Participant reader_side(named("data_callback_test_reader"));
  auto& reader = reader_side.create_reader(reader_side.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag),
                                           reader_side.reader_qos("ecompass.calibration.reader"), on_data);
  EXPECT_FALSE(reader.is_enabled()) << "a callback reader must wait for bind()";
  // Long enough for discovery and the durable sample to arrive, had the reader been enabled.
  std::this_thread::sleep_for(2s);

  auto binding = on_data.bind([&](eprosima::fastdds::dds::DataReader& r) {
    MagCalibration s;
    eprosima::fastdds::dds::SampleInfo info;
    while (r.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(got_mutex);
      got.push_back(s.seq());
    }
  });
  EXPECT_TRUE(reader.is_enabled());
  auto received = [&](std::size_t n) {
    for (int i = 0; i < 200; ++i) {
      {
        std::lock_guard<std::mutex> lock(got_mutex);
        if (got.size() >= n) return true;
      }
      std::this_thread::sleep_for(50ms);
    }
    return false;
  };
  ASSERT_TRUE(received(1)) << "the calibration written before bind() never reached the handler";
  // And live data after bind() as usual.
  c.seq(8);
  ASSERT_TRUE(writer.write(&c));
  ASSERT_TRUE(received(2));
  binding.unbind();
  std::lock_guard<std::mutex> lock(got_mutex);
  EXPECT_EQ(got, (std::vector<unsigned long long>{7, 8}));
}

TEST_F(DataCallbackTest, UnbindStopsDelivery) {
  dds::DataCallback on_data;
  dds::Participant p(named("data_callback_test_unbind"));
  auto& topic = p.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag);
  auto& writer = p.create_writer(topic, p.writer_qos("ecompass.calibration.writer"));
  p.create_reader(topic, p.reader_qos("ecompass.calibration.reader"), on_data);
  std::atomic<int> calls{0};
  auto binding = on_data.bind([&](eprosima::fastdds::dds::DataReader&) { ++calls; });
  binding.unbind();
  MagCalibration c;
  c.sensor_id("front");
  ASSERT_TRUE(writer.write(&c));
  std::this_thread::sleep_for(1s);
  EXPECT_EQ(calls.load(), 0) << "the handler ran after unbind()";
}

}  // namespace
