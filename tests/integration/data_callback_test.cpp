// DataCallback with readers made by Participant::create_reader(topic, qos, callback): the handler
// is bound before any of its readers exists (creating one earlier is refused), so a durable
// sample written before the component was ready (the calibration is published once) reaches the
// handler; and unbind() stops delivery.
#include "ecompass/dds/data_callback.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ecompass.h"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"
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

TEST_F(DataCallbackTest, CreatingAReaderBeforeBindIsRefused) {
  dds::DataCallback on_data;
  dds::Participant p(named("data_callback_test_order"));
  try {
    p.create_reader(p.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag),
                    p.reader_qos("ecompass.calibration.reader"), on_data);
    FAIL() << "a reader was created for an unbound DataCallback";
  } catch (const dds::DdsError& e) {
    EXPECT_NE(
        std::string(e.what()).find("bind the DataCallback's handler before creating its readers"),
        std::string::npos)
        << e.what();
  }
}

TEST_F(DataCallbackTest, DurableSampleWrittenBeforeTheComponentStartedReachesTheHandler) {
  dds::Participant writer_side(named("data_callback_test_writer"));
  auto& writer = writer_side.create_writer(
      writer_side.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag),
      writer_side.writer_qos("ecompass.calibration.writer"));
  MagCalibration c;
  c.sensor_id("front");
  c.seq(7);
  ASSERT_TRUE(writer.write(&c));

  std::mutex got_mutex;
  std::vector<unsigned long long> got;
  dds::DataCallback on_data;
  dds::Participant reader_side(named("data_callback_test_reader"));
  auto& topic = reader_side.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag);
  auto binding = on_data.bind([&](eprosima::fastdds::dds::DataReader& r) {
    MagCalibration s;
    eprosima::fastdds::dds::SampleInfo info;
    while (r.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(got_mutex);
      got.push_back(s.seq());
    }
  });
  reader_side.create_reader(topic, reader_side.reader_qos("ecompass.calibration.reader"), on_data);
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
  ASSERT_TRUE(received(1))
      << "the calibration written before the reader existed never reached the handler";
  // And live data as usual.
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
  std::atomic<int> calls{0};
  auto binding = on_data.bind([&](eprosima::fastdds::dds::DataReader& r) {
    MagCalibration s;
    eprosima::fastdds::dds::SampleInfo info;
    while (r.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) ++calls;
  });
  p.create_reader(topic, p.reader_qos("ecompass.calibration.reader"), on_data);
  MagCalibration c;
  c.sensor_id("front");
  ASSERT_TRUE(writer.write(&c));
  // Delivery works while bound (so the silence below means something) ...
  for (int i = 0; i < 200 && calls.load() == 0; ++i) std::this_thread::sleep_for(50ms);
  ASSERT_GT(calls.load(), 0) << "no delivery while bound";
  const int bound_calls = calls.load();
  // ... and stops once unbound.
  binding.unbind();
  c.seq(1);
  ASSERT_TRUE(writer.write(&c));
  std::this_thread::sleep_for(1s);
  EXPECT_EQ(calls.load(), bound_calls) << "the handler ran after unbind()";
}

}  // namespace
