// ExitWatchdog: bounds how long a blocking step at the end of a process may take.
//
// Why: Fast DDS 2.9 sometimes never returns from deleting a participant. Seen in `ecompass
// reader` after its end of input, its samples already acknowledged (many_modules_test under ASan
// beside a compiler; 3 of 3 runs with a 20 ms heartbeat): the process then never exits, and a
// supervisor (systemd, a test, a failover script) waits for it forever. Participant's destructor
// runs under one; when the grace period passes, the process says so and ends with the status the
// component set (Participant::set_exit_status), since everything it had to deliver was delivered
// before the deletion started.
#pragma once
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace ecompass::dds {

class ExitWatchdog {
 public:
  // Starts watching: unless destroyed within `grace`, logs `what` and ends the process with
  // `exit_status` (std::_Exit: no further destructors, which is the point).
  ExitWatchdog(std::chrono::milliseconds grace, int exit_status, std::string what);
  ~ExitWatchdog();  // the step finished: stops watching
  ExitWatchdog(const ExitWatchdog&) = delete;
  ExitWatchdog& operator=(const ExitWatchdog&) = delete;

 private:
  std::mutex mutex_;
  std::condition_variable done_cv_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace ecompass::dds
