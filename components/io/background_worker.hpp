// BackgroundWorker: one thread that runs tasks in the order they were submitted, for work that
// must not hold up a DDS receive path (the calibrator's refits and state saves). Tasks own what
// they use (copies): the worker never touches its submitters' state.
// The destructor lets the running task finish, drops the queued ones (a packaged_task dropped
// unrun reports broken_promise to its future) and joins.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace ecompass::cli {

class BackgroundWorker {
 public:
  BackgroundWorker();
  ~BackgroundWorker();
  BackgroundWorker(const BackgroundWorker&) = delete;
  BackgroundWorker& operator=(const BackgroundWorker&) = delete;

  void submit(std::function<void()> task);
  // Tasks waiting, not counting the one running.
  std::size_t queued() const;

 private:
  void loop();

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  bool stopping_ = false;
  std::thread thread_;  // last: starts after the members it uses exist
};

}  // namespace ecompass::cli
