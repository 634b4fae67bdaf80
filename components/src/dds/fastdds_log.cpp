#include "ecompass/dds/fastdds_log.hpp"

#include <spdlog/spdlog.h>

#include <fastdds/dds/log/Log.hpp>
#include <memory>

namespace ecompass::dds {
namespace {

using eprosima::fastdds::dds::Log;

class SpdlogConsumer : public eprosima::fastdds::dds::LogConsumer {
 public:
  // Runs in Fast DDS's logging thread (the logger is thread-safe). The logger is held, not looked
  // up: that thread is joined only when Fast DDS's log resources (a function-local static) are
  // destroyed at exit, so it can still be consuming an entry after spdlog's registry is gone.
  void Consume(const Log::Entry& entry) override {
    const char* category = entry.context.category != nullptr ? entry.context.category : "?";
    logger_->log(level_of(entry.kind), "Fast DDS {}: {}", category, entry.message);
  }

 private:
  std::shared_ptr<spdlog::logger> logger_ = spdlog::default_logger();

  static spdlog::level::level_enum level_of(Log::Kind kind) {
    switch (kind) {
      case Log::Kind::Error:
        return spdlog::level::err;
      case Log::Kind::Warning:
        return spdlog::level::warn;
      case Log::Kind::Info:
        break;
    }
    return spdlog::level::info;
  }
};

}  // namespace

void route_fastdds_log_to_spdlog(spdlog::level::level_enum level) {
  Log::ClearConsumers();
  Log::RegisterConsumer(std::make_unique<SpdlogConsumer>());
  Log::SetVerbosity(level <= spdlog::level::debug ? Log::Kind::Info : Log::Kind::Error);
}

}  // namespace ecompass::dds
