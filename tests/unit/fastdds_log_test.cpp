// Fast DDS's log entries reach the component's spdlog logger as plain lines at the matching
// level, filtered by it, with no terminal escape codes (the demo's piped output once got Fast
// DDS's coloured "Error when restarting liveliness timer").
#include "ecompass/dds/fastdds_log.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <fastdds/dds/log/Log.hpp>
#include <memory>
#include <sstream>
#include <string>

namespace {

using eprosima::fastdds::dds::Log;

class FastDdsLog : public ::testing::Test {
 protected:
  void SetUp() override {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(out_);
    auto logger = std::make_shared<spdlog::logger>("test", sink);
    logger->set_pattern("[%l] %v");
    previous_ = spdlog::default_logger();
    spdlog::set_default_logger(logger);
  }
  void TearDown() override {
    Log::Flush();
    spdlog::set_default_logger(previous_);
    Log::Reset();
  }
  // What the logger printed after Fast DDS's logging thread consumed everything queued.
  std::string printed() {
    Log::Flush();
    spdlog::default_logger()->flush();
    return out_.str();
  }
  static void queue(Log::Kind kind, const std::string& message) {
    Log::QueueLog(message, Log::Context{"file.cpp", 1, "function", "RTPS_WRITER"}, kind);
  }

  std::ostringstream out_;
  std::shared_ptr<spdlog::logger> previous_;
};

TEST_F(FastDdsLog, AnErrorIsOneOfTheLoggersLinesWithoutColour) {
  spdlog::set_level(spdlog::level::info);
  ecompass::dds::route_fastdds_log_to_spdlog(spdlog::level::info);
  queue(Log::Kind::Error, "Error when restarting liveliness timer");
  const std::string out = printed();
  EXPECT_EQ(out, "[error] Fast DDS RTPS_WRITER: Error when restarting liveliness timer\n");
  EXPECT_EQ(out.find('\033'), std::string::npos);
}

TEST_F(FastDdsLog, TheLevelFiltersFastDdsToo) {
  spdlog::set_level(spdlog::level::off);
  ecompass::dds::route_fastdds_log_to_spdlog(spdlog::level::off);
  queue(Log::Kind::Error, "an error nobody asked to see");
  EXPECT_EQ(printed(), "");
}

TEST_F(FastDdsLog, WarningsAndInfoOnlyAtDebug) {
  spdlog::set_level(spdlog::level::info);
  ecompass::dds::route_fastdds_log_to_spdlog(spdlog::level::info);
  EXPECT_EQ(Log::GetVerbosity(), Log::Kind::Error);
  spdlog::set_level(spdlog::level::debug);
  ecompass::dds::route_fastdds_log_to_spdlog(spdlog::level::debug);
  EXPECT_EQ(Log::GetVerbosity(), Log::Kind::Info);
  queue(Log::Kind::Warning, "a warning");
  EXPECT_EQ(printed(), "[warning] Fast DDS RTPS_WRITER: a warning\n");
}

}  // namespace
