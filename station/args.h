#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace tra::station {

/// Command-line flags of one subcommand: `--name value` pairs and bare `--switch`es. Every
/// problem (an unknown flag, a missing value, a value that does not parse) is an
/// std::invalid_argument whose message names the flag and what was wrong.
class Args final {
 public:
  /// Parses argv[first..argc). `flags` take a value, `switches` do not.
  Args(int argc, char** argv, int first, const std::set<std::string>& flags,
       const std::set<std::string>& switches = {});

  bool has(const std::string& flag) const { return values_.count(flag) > 0; }
  bool on(const std::string& flag) const { return switches_.count(flag) > 0; }
  std::string text(const std::string& flag, const std::optional<std::string>& fallback = {}) const;
  long long integer(const std::string& flag, std::optional<long long> fallback = {},
                    long long lo = 0, long long hi = (1LL << 62)) const;
  /// A size "WxH", both in [1, 8192].
  std::pair<int, int> size(const std::string& flag, std::pair<int, int> fallback) const;

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> switches_;
};

}  // namespace tra::station
