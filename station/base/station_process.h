#pragma once

// Starts the real `station serve` as a child process on a free loopback port, for tests and
// benchmarks that talk to it as a client would.

#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace tra::station {

/// SIGKILL to a child process and waits for it; `pid` becomes -1 (nothing happens when it is
/// not positive).
inline void kill_and_reap(pid_t& pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  pid = -1;
}

/// A `station serve` child process. Not copyable; the destructor stops it (SIGTERM, then
/// SIGKILL after 20 s).
class StationProcess final {
 public:
  /// Runs `<binary> <command...> --port 0 <flags>` (`station serve` by default, or e.g.
  /// {"policy-serve", CKPT}) and waits (up to 60 s) for its "listening" line; throws
  /// std::runtime_error with what it printed if it does not come.
  StationProcess(const std::string& binary, std::vector<std::string> flags,
                 const std::vector<std::string>& command = {"serve"}) {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      std::vector<std::string> words = {binary};
      words.insert(words.end(), command.begin(), command.end());
      words.insert(words.end(), {"--port", "0"});
      words.insert(words.end(), flags.begin(), flags.end());
      std::vector<char*> argv;
      for (std::string& w : words) argv.push_back(w.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      std::_Exit(127);
    }
    close(out[1]);
    stdout_ = fdopen(out[0], "r");
    const std::regex listening(R"(listening on https?://([0-9.]+):([0-9]+))");
    char line[4096];
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < deadline && std::fgets(line, sizeof line, stdout_)) {
      output_ += line;
      std::cmatch match;
      if (std::regex_search(line, match, listening)) {
        port_ = static_cast<std::uint16_t>(std::stoi(match[2].str()));
        return;
      }
    }
    kill_hard();
    throw std::runtime_error("station did not start; it printed:\n" + output_);
  }
  ~StationProcess() {
    if (pid_ > 0) stop();
    if (stdout_) std::fclose(stdout_);
  }
  StationProcess(const StationProcess&) = delete;
  StationProcess& operator=(const StationProcess&) = delete;

  std::uint16_t port() const { return port_; }
  /// What it printed on stdout so far (up to the listening line, and what wait_for_line read).
  const std::string& output() const { return output_; }
  /// Reads its stdout past the listening line until a line matches `pattern` and returns the
  /// match's groups (0: the whole match); nullopt when it stops printing first. Blocks while it
  /// prints nothing, so it is for lines a station prints as it starts.
  std::optional<std::vector<std::string>> wait_for_line(const std::regex& pattern) {
    char line[4096];
    while (std::fgets(line, sizeof line, stdout_)) {
      output_ += line;
      const std::string text = line;
      std::smatch match;
      if (std::regex_search(text, match, pattern)) {
        return std::vector<std::string>(match.begin(), match.end());
      }
    }
    return std::nullopt;
  }
  pid_t pid() const { return pid_; }
  bool alive() const { return pid_ > 0 && ::kill(pid_, 0) == 0 && !reaped(); }

  /// SIGTERM, then waits for a clean exit (SIGKILL after 20 s); returns the exit status.
  int stop() {
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 200; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return status;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    kill_hard();
    return -1;
  }
  /// SIGKILL: the process gets no chance to clean up.
  void kill_hard() { kill_and_reap(pid_); }

 private:
  bool reaped() const {
    int status = 0;
    return waitpid(pid_, &status, WNOHANG) == pid_;
  }
  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
  std::string output_;
  std::uint16_t port_ = 0;
};

/// Runs a shell command to its end; returns its exit status (-1 if it did not exit) and what it
/// printed on stdout and stderr.
inline std::pair<int, std::string> run_command(const std::string& command) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return {-1, "popen failed: " + command};
  std::string output;
  char buffer[4096];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) output.append(buffer, n);
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

/// CPU seconds a process has used, user and system (/proc/PID/stat); -1 when it is gone.
inline double cpu_seconds(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  const std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto name_end = text.rfind(')');
  if (name_end == std::string::npos) return -1;
  std::istringstream fields(text.substr(name_end + 2));  // from field 3, the state
  std::string field;
  long long ticks = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14 || i == 15) ticks += std::stoll(field);  // utime, stime
  }
  return static_cast<double>(ticks) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// A process's resident memory in bytes (VmRSS of /proc/PID/status); -1 when it is gone.
inline long long resident_bytes(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoll(line.substr(6)) * 1024;
  }
  return -1;
}

/// A fresh empty folder under the system's temporary directory.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("tra-" + name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace tra::station
