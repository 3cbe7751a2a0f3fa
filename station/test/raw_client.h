#pragma once
// A raw TCP client of a station on loopback, for tests that send what no well-behaved client
// would (half requests, bad bytes, endless lines) and read what comes back.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace tra::station {

// a raw TCP connection to the station on loopback; closed when it goes
class RawClient {
 public:
  using Clock = std::chrono::steady_clock;

  // `source`: the loopback address to connect from (127.0.0.1 when empty; any of 127/8 is local)
  explicit RawClient(std::uint16_t port, const std::string& source = "")
      : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    if (!source.empty() && fd_ >= 0) {
      sockaddr_in local{};
      local.sin_family = AF_INET;
      ::inet_pton(AF_INET, source.c_str(), &local.sin_addr);
      if (::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) {
        throw std::runtime_error("cannot bind to " + source);
      }
    }
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(port);
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd_ < 0 || ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
      throw std::runtime_error("cannot connect to port " + std::to_string(port));
    }
  }
  ~RawClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  RawClient(RawClient&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

  void send(const std::string& bytes) const {
    ASSERT_EQ(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(bytes.size()));
  }
  // sends as much of `bytes` as the station takes; false once it has closed the connection
  bool try_send(const std::string& bytes) const {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return false;
      sent += static_cast<std::size_t>(n);
    }
    return true;
  }
  // what the station sent until it closed the connection, or nullopt when it was still open at
  // `limit`; `closed_after` receives the seconds it took
  std::optional<std::string> read_until_closed(double limit_s,
                                               double* closed_after = nullptr) const {
    const auto start = Clock::now();
    std::string received;
    char buffer[4096];
    while (true) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
      if (elapsed > limit_s) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
      if (n <= 0) {
        if (closed_after)
          *closed_after = std::chrono::duration<double>(Clock::now() - start).count();
        return received;
      }
      received.append(buffer, static_cast<std::size_t>(n));
    }
  }

 private:
  int fd_;
};

}  // namespace tra::station
