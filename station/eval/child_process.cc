#include "eval/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace tra::station::eval {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// its processes get this long to end after SIGTERM before SIGKILL
constexpr auto kStopGrace = std::chrono::seconds(3);

// the last lines of a log, for a failed job's error
std::string tail_of_file(const fs::path& path, int lines) {
  std::ifstream in(path);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) all.push_back(line);
  }
  std::string out;
  for (std::size_t i = all.size() > static_cast<std::size_t>(lines) ? all.size() - lines : 0; i < all.size(); ++i) {
    out += (out.empty() ? "" : "\n") + all[i];
  }
  return out;
}

// forks `argv` as the leader of a process group of its own (so that a cancel reaches its
// workers too), dying with this thread's process, its output appended to `log`
pid_t spawn_group(const std::vector<std::string>& argv, const fs::path& log,
                  const std::vector<std::string>& environment, int niceness) {
  // everything the child needs is made before fork: only async-signal-safe calls after it
  std::vector<std::string> words = argv, variables = environment;
  for (char** e = environ; *e; ++e) variables.emplace_back(*e);
  std::vector<char*> arguments, environment_pointers;
  for (std::string& w : words) arguments.push_back(w.data());
  arguments.push_back(nullptr);
  for (std::string& v : variables) environment_pointers.push_back(v.data());
  environment_pointers.push_back(nullptr);
  const pid_t parent = ::getpid();
  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw std::runtime_error(log.string() + ": cannot write");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) std::_Exit(1);  // the station died before prctl took effect
    if (niceness > 0) ::setpriority(PRIO_PROCESS, 0, niceness);
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    ::execve(arguments[0], arguments.data(), environment_pointers.data());
    // the log says why (only async-signal-safe calls here): e.g. a binary being rebuilt
    const char cannot[] = "cannot execute ";
    ::write(STDERR_FILENO, cannot, sizeof cannot - 1);
    ::write(STDERR_FILENO, arguments[0], std::strlen(arguments[0]));
    ::write(STDERR_FILENO, "\n", 1);
    std::_Exit(127);
  }
  ::close(log_fd);
  if (pid < 0) throw std::runtime_error("cannot start " + argv[0]);
  ::setpgid(pid, pid);  // also here, so that a signal sent right away reaches the group
  return pid;
}

// SIGTERM to the group, SIGKILL after the grace; reaps the leader
void stop_group(pid_t pid) {
  ::kill(-pid, SIGTERM);
  const auto deadline = Clock::now() + kStopGrace;
  int status = 0;
  while (Clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      ::kill(-pid, SIGKILL);  // workers that outlived their parent
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(-pid, SIGKILL);
  ::waitpid(pid, &status, 0);
}

}  // namespace tra::station::eval
