// The policy thread of `station serve`: calls run one at a time, in order, on one thread that
// is not the caller's; results and exceptions come back through futures.

#include "live/policy_thread.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace tra::station {
namespace {

TEST(PolicyThreadTest, RunsEveryCallInOrderOnOneThreadOfItsOwn) {
  PolicyThread policy_thread;
  std::vector<int> order;  // touched by the policy thread only until the last future is ready
  std::vector<std::thread::id> threads;
  std::vector<std::future<int>> results;
  for (int i = 0; i < 50; ++i) {
    results.push_back(policy_thread.submit([i, &order, &threads] {
      order.push_back(i);
      threads.push_back(std::this_thread::get_id());
      return i * i;
    }));
  }
  for (int i = 0; i < 50; ++i) EXPECT_EQ(results[i].get(), i * i);
  ASSERT_EQ(order.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[i], i);
  for (const std::thread::id id : threads) {
    EXPECT_EQ(id, threads.front());
    EXPECT_NE(id, std::this_thread::get_id());
  }
}

TEST(PolicyThreadTest, RunWaitsForTheResultAndRethrowsTheCallsException) {
  PolicyThread policy_thread;
  EXPECT_EQ(policy_thread.run([] { return std::string("phi"); }), "phi");
  EXPECT_THROW(policy_thread.run([]() -> int { throw std::runtime_error("action[2] is NaN"); }),
               std::runtime_error);
  // and the thread goes on after a call that threw
  EXPECT_EQ(policy_thread.run([] { return 7; }), 7);
}

TEST(PolicyThreadTest, TheCallerIsFreeWhileACallRuns) {
  PolicyThread policy_thread;
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::future<int> slow = policy_thread.submit([released] {
    released.wait();
    return 1;
  });
  EXPECT_EQ(slow.wait_for(std::chrono::milliseconds(50)), std::future_status::timeout);
  release.set_value();
  EXPECT_EQ(slow.get(), 1);
}

TEST(PolicyThreadTest, StoppingDropsQueuedCallsAndBreaksTheirFutures) {
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<int> ran{0};
  std::future<void> running, queued;
  std::thread releaser;
  {
    PolicyThread policy_thread;
    std::promise<void> started;
    std::future<void> has_started = started.get_future();
    running = policy_thread.submit([&started, released, &ran] {
      started.set_value();
      released.wait();
      ++ran;
    });
    queued = policy_thread.submit([&ran] { ++ran; });
    has_started.wait();
    // the destructor begins (within microseconds) while the first call still runs
    releaser = std::thread([&release] {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      release.set_value();
    });
  }
  releaser.join();
  EXPECT_NO_THROW(running.get());
  EXPECT_EQ(ran.load(), 1) << "the queued call ran after the thread was told to stop";
  try {
    queued.get();
    ADD_FAILURE() << "the dropped call's future held a value";
  } catch (const std::future_error& e) {
    EXPECT_EQ(e.code(), std::future_errc::broken_promise);
  }
}

}  // namespace
}  // namespace tra::station
