#include "base/args.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tra::station {
namespace {

std::string list(const std::set<std::string>& a, const std::set<std::string>& b) {
  std::string out;
  for (const auto* s : {&a, &b}) {
    for (const auto& f : *s) out += (out.empty() ? "--" : ", --") + f;
  }
  return out.empty() ? "none" : out;
}

}  // namespace

Args::Args(int argc, char** argv, int first, const std::set<std::string>& flags,
           const std::set<std::string>& switches) {
  for (int i = first; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0) {
      throw std::invalid_argument("unexpected argument '" + arg + "' (flags: " +
                                  list(flags, switches) + ")");
    }
    std::string name = arg.substr(2);
    std::optional<std::string> inline_value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (switches.count(name)) {
      if (inline_value) throw std::invalid_argument("--" + name + " takes no value");
      switches_.insert(name);
    } else if (flags.count(name)) {
      if (!inline_value && i + 1 >= argc) {
        throw std::invalid_argument("--" + name + " needs a value");
      }
      values_[name] = inline_value ? *inline_value : argv[++i];
      all_values_[name].push_back(values_[name]);
    } else {
      throw std::invalid_argument("unknown flag --" + name + " (flags: " +
                                  list(flags, switches) + ")");
    }
  }
}

std::string Args::text(const std::string& flag, const std::optional<std::string>& fallback) const {
  if (auto it = values_.find(flag); it != values_.end()) return it->second;
  if (fallback) return *fallback;
  throw std::invalid_argument("--" + flag + " is required");
}

std::vector<std::string> Args::texts(const std::string& flag) const {
  const auto it = all_values_.find(flag);
  return it == all_values_.end() ? std::vector<std::string>{} : it->second;
}

std::vector<std::string> split_list(const std::string& text, char separator) {
  std::vector<std::string> items;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, separator);) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

bool is_safe_name(const std::string& text) {
  return !text.empty() && text.size() <= 64 && text.front() != '.' &&
         std::all_of(text.begin(), text.end(), [](char c) {
           return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
         });
}

double parse_real_flag(const std::string& flag, const std::string& text, double lo, double hi,
                       const std::string& expected) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value) ||
      value < lo || value > hi) {
    throw std::invalid_argument("--" + flag + ": expected " + expected + ", got '" + text + "'");
  }
  return value;
}

long long Args::integer(const std::string& flag, std::optional<long long> fallback, long long lo,
                        long long hi) const {
  auto it = values_.find(flag);
  if (it == values_.end()) {
    if (fallback) return *fallback;
    throw std::invalid_argument("--" + flag + " is required");
  }
  const std::string& s = it->second;
  long long value = 0;
  const auto [end, error] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (error != std::errc() || end != s.data() + s.size()) {
    throw std::invalid_argument("--" + flag + ": expected a whole number, got '" + s + "'");
  }
  if (value < lo || value > hi) {
    throw std::invalid_argument("--" + flag + ": " + s + " is outside [" + std::to_string(lo) +
                                ", " + std::to_string(hi) + "]");
  }
  return value;
}

std::pair<int, int> Args::size(const std::string& flag, std::pair<int, int> fallback) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return fallback;
  const std::string& s = it->second;
  const auto x = s.find('x');
  int w = 0, h = 0;
  bool ok = x != std::string::npos;
  if (ok) {
    const auto [e1, r1] = std::from_chars(s.data(), s.data() + x, w);
    const auto [e2, r2] = std::from_chars(s.data() + x + 1, s.data() + s.size(), h);
    ok = r1 == std::errc() && r2 == std::errc() && e1 == s.data() + x &&
         e2 == s.data() + s.size() && w >= 1 && h >= 1 && w <= 8192 && h <= 8192;
  }
  if (!ok) throw std::invalid_argument("--" + flag + ": expected WxH like 256x256, got '" + s + "'");
  return {w, h};
}

std::string token_of(const Args& args, const std::string& program) {
  if (args.has("token") && args.has("token-file")) {
    throw std::invalid_argument("--token and --token-file: give one of them");
  }
  const auto checked = [](std::string token, const std::string& from) {
    while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())))
      token.pop_back();
    while (!token.empty() && std::isspace(static_cast<unsigned char>(token.front())))
      token.erase(0, 1);
    if (token.empty()) throw std::invalid_argument(from + ": the token is empty");
    return token;
  };
  if (args.has("token")) {
    std::fprintf(stderr,
                 "%s: warning: --token is readable by every local user in the process list; "
                 "prefer --token-file PATH or TRA_STATION_TOKEN\n",
                 program.c_str());
    return checked(args.text("token"), "--token");
  }
  if (args.has("token-file")) {
    const std::string path = args.text("token-file");
    std::ifstream in(path);
    std::string line;
    if (!in || !std::getline(in, line)) {
      throw std::invalid_argument("--token-file '" + path + "': cannot read a line from it (" +
                                  std::strerror(errno) + ")");
    }
    struct stat info {};
    if (::stat(path.c_str(), &info) == 0 && (info.st_mode & (S_IRGRP | S_IROTH)) != 0) {
      std::fprintf(stderr,
                   "%s: warning: --token-file '%s' is readable by other users: chmod 600 it\n",
                   program.c_str(), path.c_str());
    }
    return checked(line, "--token-file '" + path + "'");
  }
  if (const char* env = std::getenv("TRA_STATION_TOKEN"); env != nullptr && *env != 0) {
    return checked(env, "TRA_STATION_TOKEN");
  }
  return "";
}

}  // namespace tra::station
