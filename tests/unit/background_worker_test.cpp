// BackgroundWorker: tasks run on its own thread, one at a time, in submission order; the
// destructor finishes the running task and drops the queued ones (their futures are broken).
#include "background_worker.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <memory>
#include <thread>
#include <vector>

using ecompass::cli::BackgroundWorker;

TEST(BackgroundWorker, RunsTasksInOrderOnItsOwnThread) {
  std::vector<int> order;  // written by the worker only, read after the last future
  std::vector<std::future<std::thread::id>> done;
  {
    BackgroundWorker worker;
    for (int i = 0; i < 50; ++i) {
      auto task = std::make_shared<std::packaged_task<std::thread::id()>>([&order, i] {
        order.push_back(i);
        return std::this_thread::get_id();
      });
      done.push_back(task->get_future());
      worker.submit([task] { (*task)(); });
    }
    for (auto& f : done) EXPECT_NE(f.get(), std::this_thread::get_id());
  }
  ASSERT_EQ(order.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[static_cast<std::size_t>(i)], i);
}

TEST(BackgroundWorker, DestructionFinishesTheRunningTaskAndDropsTheQueue) {
  std::promise<void> started, release;
  auto release_future = release.get_future().share();
  auto first = std::make_shared<std::packaged_task<int()>>([&started, release_future] {
    started.set_value();
    release_future.wait();
    return 1;
  });
  auto second = std::make_shared<std::packaged_task<int()>>([] { return 2; });
  auto first_result = first->get_future();
  auto second_result = second->get_future();
  std::thread releaser;
  {
    BackgroundWorker worker;
    worker.submit([first] { (*first)(); });
    worker.submit([second] { (*second)(); });
    started.get_future().wait();
    EXPECT_EQ(worker.queued(), 1u);
    first.reset();
    second.reset();
    releaser = std::thread([&release] {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      release.set_value();
    });
  }  // joins: waits for the running task
  releaser.join();
  EXPECT_EQ(first_result.get(), 1);
  EXPECT_THROW(second_result.get(), std::future_error) << "a dropped task's future is broken";
}
