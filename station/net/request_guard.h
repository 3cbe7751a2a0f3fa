#pragma once
// What the station answers and from whom: the Host names it serves (against DNS rebinding) and
// the checks a state-changing request must pass (against cross-site writes from a browser).
// Pure functions of header values, so that the server, its tests and the fuzzer share them.

#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tra::station {

/// The Host names a station answers to:
///   - IP literals (a page cannot rebind a name it does not control to them),
///   - the loopback names `localhost` and `*.localhost`,
///   - the machine's own host name, and the address the station is bound to when it is a name,
///   - every name given with `--allow-host`.
/// Names compare case-insensitively; a port in the Host header is not checked (the connection
/// already reached this one).
class HostAllowList {
 public:
  /// `bound_host`: what `--host` said; `extra`: the `--allow-host` names; `machine_name`: the
  /// machine's host name (empty: none).
  HostAllowList(const std::string& bound_host, std::vector<std::string> extra,
                const std::string& machine_name);

  /// Whether a Host header value ("name", "name:port", "[v6]:port", "1.2.3.4:port") names this
  /// station. An empty or malformed value does not.
  bool allows(std::string_view host_header) const;

 private:
  std::vector<std::string> names_;  // lower case
};

/// The name part of a Host header value, lower case, without port or IPv6 brackets; nullopt when
/// it is malformed (empty, a bad port, characters no host name has).
std::optional<std::string> host_name_of(std::string_view host_header);

/// Whether `name` is an IPv4 or IPv6 literal.
bool is_ip_literal(const std::string& name);

/// The machine's host name (gethostname), lower case; empty when it has none.
std::string machine_host_name();

/// Why a request that changes something (any method but GET, HEAD and OPTIONS) must be refused,
/// or nullopt when it may go on: its body must be declared JSON (`application/json`, parameters
/// allowed), which a cross-site form or `text/plain` fetch cannot send without a CORS preflight;
/// and an Origin, when it has one, must be `scheme://host`, the station as this request
/// reached it.
std::optional<std::string> cross_site_refusal(std::string_view method, std::string_view content_type,
                                              std::string_view origin, std::string_view host_header,
                                              std::string_view scheme);

/// Why a WebSocket upgrade's Origin is not this station's (`scheme://host`, scheme "http" or
/// "https"), or nullopt; an upgrade without an Origin (not from a browser) may go on.
std::optional<std::string> websocket_origin_refusal(std::string_view origin,
                                                    std::string_view host_header,
                                                    std::string_view scheme);

/// The station's token, compared in constant time, with a back-off against guessing: after
/// `free_tries` wrong tokens from one remote address, each further check from it within the
/// back-off is refused unchecked, and each wrong one doubles the back-off (1 s, 2 s, ... up to
/// 60 s). A right token clears the address's count. Thread-safe.
class TokenGate {
 public:
  using Clock = std::chrono::steady_clock;
  /// An empty `token`: none is required, and every check is right.
  explicit TokenGate(std::string token, int free_tries = 5);

  bool required() const { return !token_.empty(); }

  struct Verdict {
    /// kMissing: no `Bearer` token at all (check_bearer), which is not counted as a guess
    enum class Kind { kRight, kMissing, kWrong, kBackedOff } kind = Kind::kRight;
    /// with kBackedOff: how long until this address may try again, seconds
    double retry_after_s = 0;
  };
  /// Whether `presented` (from `address`) is the token, at `now`.
  Verdict check(const std::string& address, std::string_view presented,
                Clock::time_point now = Clock::now());
  /// check() of the token an HTTP `Authorization: Bearer TOKEN` header carries; kMissing (and
  /// nothing counted) for a header that carries none.
  Verdict check_bearer(const std::string& address, std::string_view authorization_header,
                       Clock::time_point now = Clock::now());
  /// The message a refused client gets, naming the verdict.
  static std::string refusal_message(const Verdict& verdict, const std::string& address);

 private:
  struct Record {
    int wrong = 0;
    Clock::time_point blocked_until{};
  };
  std::string token_;
  int free_tries_;
  std::mutex mutex_;
  std::map<std::string, Record> records_;
};

/// Whether two strings are equal, in time that depends on their lengths only.
bool constant_time_equal(std::string_view a, std::string_view b);

}  // namespace tra::station
