#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace tra::station {

/// Command-line flags of one subcommand: `--name value` pairs and bare `--switch`es. A flag
/// given twice keeps every value for texts(); the other accessors read the last one. Every
/// problem (an unknown flag, a missing value, a value that does not parse) is an
/// std::invalid_argument whose message names the flag and what was wrong.
/// `text` as a finite number in [lo, hi]; otherwise std::invalid_argument
/// "--<flag>: expected <expected>, got '<text>'".
double parse_real_flag(const std::string& flag, const std::string& text, double lo, double hi,
                       const std::string& expected);

/// The non-empty items of a `separator`-separated flag value ("a,,b" gives {"a", "b"}).
std::vector<std::string> split_list(const std::string& text, char separator = ',');

/// Whether `text` is 1 to 64 letters, digits, '-', '_' or '.', not beginning with '.': a name
/// that is safe in file names, episode ids and URLs (--run-id, a remote policy's name).
bool is_safe_name(const std::string& text);

class Args final {
 public:
  /// Parses argv[first..argc). `flags` take a value, `switches` do not.
  Args(int argc, char** argv, int first, const std::set<std::string>& flags,
       const std::set<std::string>& switches = {});

  bool has(const std::string& flag) const { return values_.count(flag) > 0; }
  bool on(const std::string& flag) const { return switches_.count(flag) > 0; }
  std::string text(const std::string& flag, const std::optional<std::string>& fallback = {}) const;
  /// Every value of a flag that may be repeated (`--policy a.pt --policy b.pt`), in the order
  /// given; empty when the flag is absent.
  std::vector<std::string> texts(const std::string& flag) const;
  long long integer(const std::string& flag, std::optional<long long> fallback = {},
                    long long lo = 0, long long hi = (1LL << 62)) const;
  /// A size "WxH", both in [1, 8192].
  std::pair<int, int> size(const std::string& flag, std::pair<int, int> fallback) const;

 private:
  std::map<std::string, std::string> values_;  // the last value of each flag
  std::map<std::string, std::vector<std::string>> all_values_;
  std::set<std::string> switches_;
};

/// The token a server's control needs, from `--token T` (which every local user can read in the
/// process list, so a warning says so on stderr), `--token-file PATH` (its first line, trimmed)
/// or the environment variable TRA_STATION_TOKEN, in that order; empty when none is given.
/// Throws std::invalid_argument naming the flag for both flags at once, a file that cannot be
/// read, or an empty token.
std::string token_of(const Args& args, const std::string& program);

}  // namespace tra::station
