#include "net/connection_limits.h"

#include <utility>

#include <nlohmann/json.hpp>

#include "base/utf8.h"

namespace tra::station {

ConnectionCounts::ConnectionCounts(int max_total, int max_per_address)
    : max_total_(max_total), max_per_address_(max_per_address) {}

ConnectionCounts::Slot::Slot(ConnectionCounts* counts, std::string address)
    : counts_(counts), address_(std::move(address)) {}

ConnectionCounts::Slot::Slot(Slot&& other) noexcept
    : counts_(std::exchange(other.counts_, nullptr)), address_(std::move(other.address_)) {}

ConnectionCounts::Slot::~Slot() {
  if (counts_) counts_->release(address_);
}

ConnectionCounts::Admission ConnectionCounts::admit(const std::string& address) {
  std::lock_guard lock(mutex_);
  if (open_ >= max_total_) {
    return {std::nullopt,
            "at its limit of " + std::to_string(max_total_) + " open connections; try again later"};
  }
  int& mine = per_address_[address];
  if (mine >= max_per_address_) {
    return {std::nullopt, "at its limit of " + std::to_string(max_per_address_) +
                              " open connections from " + address + "; try again later"};
  }
  ++mine;
  ++open_;
  return {Slot(this, address), ""};
}

int ConnectionCounts::open() const {
  std::lock_guard lock(mutex_);
  return open_;
}

void ConnectionCounts::release(const std::string& address) {
  std::lock_guard lock(mutex_);
  --open_;
  if (const auto it = per_address_.find(address); it != per_address_.end() && --it->second <= 0) {
    per_address_.erase(it);
  }
}

std::string busy_answer(const std::string& message) {
  const std::string body = json_text({{"error", message}});
  return "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\n"
         "Cache-Control: no-store\r\nRetry-After: 5\r\nConnection: close\r\n"
         "Content-Length: " +
         std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace tra::station
