#pragma once
// The processes a station runs for its evaluation jobs and arena comparisons: each the leader of
// a process group of its own, so that stopping it stops the workers it spawned, and each killed
// with the station however the station ends.

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace tra::station::eval {

/// Forks and execs `argv` (argv[0] a path) as the leader of a new process group, with SIGKILL as
/// its parent-death signal (tied to the calling thread, which must outlive it), its stdout and
/// stderr appended to `log`, and `environment` ("NAME=VALUE") before the station's own
/// variables, at `niceness` (0 to 19: how far below the station's own threads it is scheduled,
/// so that the live stream keeps its frame rate on a busy machine). Throws std::runtime_error
/// when the log cannot be opened or fork fails; an exec that fails exits 127.
pid_t spawn_group(const std::vector<std::string>& argv, const std::filesystem::path& log,
                  const std::vector<std::string>& environment = {}, int niceness = 0);

/// SIGTERM to the group, SIGKILL to what is left of it after 3 s; reaps the leader.
void stop_group(pid_t leader);

/// The last `lines` non-empty lines of a text file, joined by line breaks ("" when unreadable).
std::string tail_of_file(const std::filesystem::path& path, int lines);

}  // namespace tra::station::eval
