#pragma once
// How many connections a server holds open, in all and per remote address, so that one client
// (or one address) cannot take every slot; shared by `station serve` and `station policy-serve`.

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace tra::station {

/// Open connections counted against a limit in all and a limit per remote address.
/// Thread-safe; a Slot may be released on any thread.
class ConnectionCounts {
 public:
  ConnectionCounts(int max_total, int max_per_address);

  /// One open connection, counted from its acceptance to the Slot's destruction; moves from an
  /// HTTP connection to the WebSocket it upgrades to.
  class Slot {
   public:
    Slot() = default;
    Slot(Slot&& other) noexcept;
    Slot& operator=(Slot&&) = delete;
    ~Slot();

   private:
    friend class ConnectionCounts;
    Slot(ConnectionCounts* counts, std::string address);
    ConnectionCounts* counts_ = nullptr;
    std::string address_;
  };

  /// A slot for a connection from `address`, or why there is none (the message a 503 carries).
  struct Admission {
    std::optional<Slot> slot;
    std::string refusal;
  };
  Admission admit(const std::string& address);

  int open() const;
  int max_total() const { return max_total_; }
  int max_per_address() const { return max_per_address_; }

 private:
  void release(const std::string& address);

  int max_total_, max_per_address_;
  mutable std::mutex mutex_;
  int open_ = 0;
  std::map<std::string, int> per_address_;
};

/// A complete HTTP/1.1 503 answer with `{"error": message}`, Retry-After and Connection: close.
std::string busy_answer(const std::string& message);

}  // namespace tra::station
