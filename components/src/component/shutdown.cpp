#include "ecompass/component/shutdown.hpp"

#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <csignal>
#include <mutex>
#include <thread>

namespace ecompass::component {

namespace {
std::atomic<int> g_signals{0};
std::mutex g_mutex;
std::condition_variable g_cv;

void on_signal(int) {
  if (g_signals.fetch_add(1) >= 1) _exit(130);  // second Ctrl-C: the user means it
}
}  // namespace

void install_shutdown_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool shutdown_requested() {
  return g_signals.load() > 0;
}

void request_shutdown() {
  g_signals.fetch_add(1);
  g_cv.notify_all();
}

bool wait_for_shutdown(std::chrono::nanoseconds d) {
  // Signal handlers cannot notify a condition variable safely: poll in short steps.
  const auto deadline = std::chrono::steady_clock::now() + d;
  while (!shutdown_requested()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return false;
    std::unique_lock<std::mutex> lock(g_mutex);
    g_cv.wait_for(
        lock, std::min<std::chrono::nanoseconds>(deadline - now, std::chrono::milliseconds(20)));
  }
  return true;
}

}  // namespace ecompass::component
