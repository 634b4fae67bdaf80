// heading_probe: a separate process that publishes or subscribes ecompass/heading with the
// project's QoS profiles, for the two-process DDS tests.
//   heading_probe publish COUNT SENSOR_ID [WAIT_FOR_READER=0|1] [LINGER_MS]
//   heading_probe subscribe SENSOR_ID EXPECTED_LAST_SEQ TIMEOUT_MS
// The subscriber prints one line per sample, "seq=<n> heading=<deg>", and exits 0 once it has
// seen EXPECTED_LAST_SEQ, 1 on timeout.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <string>
#include <thread>

#include "ecompass.h"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

using Clock = std::chrono::steady_clock;
using namespace ecompass;

ecompass::dds::ParticipantConfig named(const char* name) {
  ecompass::dds::ParticipantConfig c;
  c.name = name;
  return ecompass::dds::with_environment(c);
}

int publish(int count, const std::string& sensor, bool wait_reader, int linger_ms) {
  ecompass::dds::Participant participant(named("heading_probe_pub"));
  auto& topic = participant.topic<HeadingPubSubType>(ecompass::dds::topics::kHeading);
  auto& writer =
      participant.create_writer(topic, participant.writer_qos("ecompass.heading.writer"));
  if (wait_reader) {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    while (!g_stop && Clock::now() < deadline) {
      writer.get_publication_matched_status(st);
      if (st.current_count > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (st.current_count == 0) {
      std::fprintf(stderr, "heading_probe: no reader matched within 20 s\n");
      return 1;
    }
    // The writer has matched the reader; give the reader's side of discovery time to match the
    // writer too, or the first samples arrive from a writer it does not know yet.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  for (int i = 0; i < count && !g_stop; ++i) {
    Heading h;
    h.sensor_id(sensor);
    h.seq(static_cast<unsigned long long>(i));
    h.magnetic_heading_deg(std::fmod(i * 7.5, 360.0));
    h.orientation().w(1.0);
    h.filter(FILTER_EKF);
    h.producer("heading_probe");
    if (!writer.write(&h)) {
      std::fprintf(stderr, "heading_probe: write %d failed\n", i);
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::printf("published %d\n", count);
  std::fflush(stdout);
  const auto until = Clock::now() + std::chrono::milliseconds(linger_ms);
  while (!g_stop && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  // Let reliable repairs finish before the writer goes away.
  writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  return 0;
}

int subscribe(const std::string& sensor, unsigned long long last_seq, int timeout_ms) {
  ecompass::dds::Participant participant(named("heading_probe_sub"));
  auto& topic = participant.topic<HeadingPubSubType>(ecompass::dds::topics::kHeading);
  auto& reader =
      participant.create_reader(topic, participant.reader_qos("ecompass.heading.reader"));
  std::printf("subscribed\n");
  std::fflush(stdout);
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!g_stop && Clock::now() < deadline) {
    reader.wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000));
    Heading h;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&h, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || h.sensor_id().to_string() != sensor) continue;
      std::printf("seq=%llu heading=%.3f\n", static_cast<unsigned long long>(h.seq()),
                  h.magnetic_heading_deg());
      std::fflush(stdout);
      if (h.seq() == last_seq) return 0;
    }
  }
  std::fprintf(stderr, "heading_probe: timeout before seq %llu\n", last_seq);
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "publish" && argc >= 4) {
      return publish(std::atoi(argv[2]), argv[3], argc > 4 && std::atoi(argv[4]) != 0,
                     argc > 5 ? std::atoi(argv[5]) : 0);
    }
    if (mode == "subscribe" && argc >= 5) {
      return subscribe(argv[2], std::strtoull(argv[3], nullptr, 10), std::atoi(argv[4]));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "heading_probe: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr,
               "usage: heading_probe publish COUNT SENSOR [WAIT] [LINGER_MS] | subscribe SENSOR "
               "LAST_SEQ TIMEOUT_MS\n");
  return 2;
}
