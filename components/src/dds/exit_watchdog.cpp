#include "ecompass/dds/exit_watchdog.hpp"

#include <spdlog/spdlog.h>

#include <cstdlib>

namespace ecompass::dds {

ExitWatchdog::ExitWatchdog(std::chrono::milliseconds grace, int exit_status, std::string what) {
  thread_ = std::thread([this, grace, exit_status, what = std::move(what)] {
    std::unique_lock<std::mutex> lock(mutex_);
    if (done_cv_.wait_for(lock, grace, [this] { return done_; })) return;
    spdlog::error("{} did not finish within {} ms; exiting with status {} without it", what,
                  grace.count(), exit_status);
    spdlog::default_logger()->flush();
    std::_Exit(exit_status);
  });
}

ExitWatchdog::~ExitWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  done_cv_.notify_one();
  thread_.join();
}

}  // namespace ecompass::dds
