#include "net/request_guard.h"

#include <arpa/inet.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdio>

#include "base/utf8.h"

namespace tra::station {
namespace {

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

bool all_digits(std::string_view text) {
  return !text.empty() && text.size() <= 5 &&
         std::all_of(text.begin(), text.end(), [](unsigned char c) { return std::isdigit(c); });
}

bool host_name_character(unsigned char c) { return std::isalnum(c) || c == '-' || c == '.' || c == '_'; }

std::string_view trimmed(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

}  // namespace

std::optional<std::string> host_name_of(std::string_view host_header) {
  host_header = trimmed(host_header);
  if (host_header.empty()) return std::nullopt;
  std::string_view name = host_header, port;
  if (host_header.front() == '[') {  // [v6] or [v6]:port
    const auto close = host_header.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    name = host_header.substr(1, close - 1);
    const std::string_view rest = host_header.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return std::nullopt;
      port = rest.substr(1);
      if (!all_digits(port)) return std::nullopt;
    }
    const std::string text = lower(name);
    if (!is_ip_literal(text) || text.find(':') == std::string::npos) return std::nullopt;
    return text;
  }
  if (const auto colon = host_header.rfind(':'); colon != std::string_view::npos) {
    name = host_header.substr(0, colon);
    port = host_header.substr(colon + 1);
    if (!all_digits(port)) return std::nullopt;
  }
  if (name.empty() || name.size() > 253) return std::nullopt;
  if (!std::all_of(name.begin(), name.end(), host_name_character)) return std::nullopt;
  return lower(name);
}

bool is_ip_literal(const std::string& name) {
  std::array<unsigned char, 16> address{};
  return inet_pton(AF_INET, name.c_str(), address.data()) == 1 ||
         inet_pton(AF_INET6, name.c_str(), address.data()) == 1;
}

std::string machine_host_name() {
  std::array<char, 256> name{};
  if (gethostname(name.data(), name.size() - 1) != 0) return "";
  return lower(name.data());
}

HostAllowList::HostAllowList(const std::string& bound_host, std::vector<std::string> extra,
                             const std::string& machine_name) {
  names_.push_back("localhost");
  if (!machine_name.empty()) names_.push_back(lower(machine_name));
  if (!bound_host.empty() && !is_ip_literal(bound_host)) names_.push_back(lower(bound_host));
  for (const std::string& name : extra) names_.push_back(lower(name));
}

bool HostAllowList::allows(std::string_view host_header) const {
  const auto name = host_name_of(host_header);
  if (!name) return false;
  if (is_ip_literal(*name)) return true;
  if (name->size() > 10 && name->ends_with(".localhost")) return true;
  return std::find(names_.begin(), names_.end(), *name) != names_.end();
}

namespace {

std::optional<std::string> foreign_origin(std::string_view origin, std::string_view host_header,
                                          std::string_view scheme, const char* what) {
  if (origin.empty()) return std::nullopt;
  const std::string own = lower(scheme) + "://" + lower(trimmed(host_header));
  if (lower(trimmed(origin)) == own) return std::nullopt;
  return std::string(what) + " from origin " + quoted_text(origin, 200) +
         ", which is not this station's (" + quoted_text(own, 200) + ")";
}

}  // namespace

std::optional<std::string> cross_site_refusal(std::string_view method, std::string_view content_type,
                                              std::string_view origin, std::string_view host_header,
                                              std::string_view scheme) {
  if (method == "GET" || method == "HEAD" || method == "OPTIONS") return std::nullopt;
  const std::string media = lower(trimmed(content_type.substr(0, content_type.find(';'))));
  if (media != "application/json") {
    return std::string(method) + " needs Content-Type: application/json, not " +
           quoted_text(content_type);
  }
  return foreign_origin(origin, host_header, scheme, (std::string(method) + " request").c_str());
}

std::optional<std::string> websocket_origin_refusal(std::string_view origin,
                                                    std::string_view host_header,
                                                    std::string_view scheme) {
  return foreign_origin(origin, host_header, scheme, "WebSocket");
}

bool constant_time_equal(std::string_view a, std::string_view b) {
  unsigned char difference = a.size() == b.size() ? 0 : 1;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    difference |= static_cast<unsigned char>(x ^ y);
  }
  return difference == 0;
}

TokenGate::TokenGate(std::string token, int free_tries)
    : token_(std::move(token)), free_tries_(free_tries) {}

TokenGate::Verdict TokenGate::check(const std::string& address, std::string_view presented,
                                    Clock::time_point now) {
  if (token_.empty()) return {};
  std::lock_guard lock(mutex_);
  Record& record = records_[address];
  if (now < record.blocked_until) {
    return {Verdict::Kind::kBackedOff,
            std::chrono::duration<double>(record.blocked_until - now).count()};
  }
  if (constant_time_equal(presented, token_)) {
    records_.erase(address);
    return {};
  }
  ++record.wrong;
  if (record.wrong >= free_tries_) {
    const int doublings = std::min(record.wrong - free_tries_, 6);
    record.blocked_until =
        now + std::min(std::chrono::seconds(1 << doublings), std::chrono::seconds(60));
  }
  // an attacker cycling addresses cannot grow the map without end
  if (records_.size() > 4096) records_.erase(records_.begin());
  return {Verdict::Kind::kWrong, 0};
}

TokenGate::Verdict TokenGate::check_bearer(const std::string& address,
                                           std::string_view authorization_header,
                                           Clock::time_point now) {
  if (!required()) return {};
  if (!authorization_header.starts_with("Bearer ")) return {Verdict::Kind::kMissing, 0};
  authorization_header.remove_prefix(7);
  return check(address, authorization_header, now);
}

std::string TokenGate::refusal_message(const Verdict& verdict, const std::string& address) {
  if (verdict.kind == Verdict::Kind::kBackedOff) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%.1f", verdict.retry_after_s);
    return "too many wrong tokens from " + address + ": try again in " + seconds + " s";
  }
  return "wrong token";
}

}  // namespace tra::station
