#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>

namespace tra::station {

/// The one thread every policy call of `station serve` runs on: inference, conditioning and
/// representations. Calls run one at a time in the order submitted, so a policy (not
/// thread-safe; a pixels policy renders with an EGL context of its own) only ever runs on this
/// thread, and the simulation thread keeps serving commands and the live view while a network
/// thinks. Not copyable; the destructor finishes the call that is running, drops those still
/// queued (their futures report std::future_errc::broken_promise) and joins.
class PolicyThread final {
 public:
  PolicyThread();
  ~PolicyThread();
  PolicyThread(const PolicyThread&) = delete;
  PolicyThread& operator=(const PolicyThread&) = delete;

  /// Queues `call`; returns at once. The future carries its result or its exception.
  template <class Call>
  std::future<std::invoke_result_t<Call>> submit(Call call) {
    auto task = std::make_shared<std::packaged_task<std::invoke_result_t<Call>()>>(std::move(call));
    std::future<std::invoke_result_t<Call>> result = task->get_future();
    enqueue([task] { (*task)(); });
    return result;
  }

  /// Runs `call` on the policy thread and waits for it: its result, or its exception rethrown.
  template <class Call>
  std::invoke_result_t<Call> run(Call call) {
    return submit(std::move(call)).get();
  }

 private:
  void enqueue(std::function<void()> call);
  void loop();

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> calls_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace tra::station
