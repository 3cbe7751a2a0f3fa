// A full disk under a real `station serve`: its recordings on a small tmpfs of the test's own
// (a private mount namespace), filled while the expert records episode after episode. Nothing
// recorded before is lost, no partial or empty file stays, no episode starts into nothing, the
// Live page says so, and recording goes on by itself once there is room.

#include <fcntl.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"
#include "sim/episodes/episode_file.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

bool write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  return static_cast<bool>(out.flush());
}

// A tmpfs of `megabytes` at `dir` in a mount namespace of this process's own, which the
// stations it starts share and nothing outside sees; as root, or else as root of a user
// namespace. Empty on success, else why not.
std::string mount_private_tmpfs(const fs::path& dir, int megabytes) {
  if (::unshare(CLONE_NEWNS) != 0) {
    const uid_t uid = ::getuid();
    const gid_t gid = ::getgid();
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0) return std::string("unshare: ") + std::strerror(errno);
    write_text("/proc/self/setgroups", "deny");
    if (!write_text("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
        !write_text("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1")) {
      return "cannot map this user into a user namespace";
    }
  }
  if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    return std::string("making mounts private: ") + std::strerror(errno);
  }
  const std::string options = "size=" + std::to_string(megabytes) + "m";
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) != 0) {
    return std::string("mount tmpfs: ") + std::strerror(errno);
  }
  return "";
}

std::uintmax_t free_bytes(const fs::path& dir) {
  struct statvfs s {};
  ::statvfs(dir.c_str(), &s);
  return static_cast<std::uintmax_t>(s.f_bavail) * s.f_frsize;
}

// writes zeros to `path` until the filesystem is full or `leave` bytes are left
void fill(const fs::path& path, std::uintmax_t leave) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  ASSERT_GE(fd, 0);
  static const std::vector<char> block(64 * 1024, 0);
  while (free_bytes(path.parent_path()) > leave + block.size()) {
    if (::write(fd, block.data(), block.size()) <= 0) break;
  }
  while (::write(fd, block.data(), leave == 0 ? block.size() : 0) > 0) {
  }
  ::fsync(fd);
  ::close(fd);
}

std::vector<std::string> problems_in(const fs::path& recordings) {
  std::vector<std::string> problems;
  for (const auto& entry : fs::directory_iterator(recordings)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name.starts_with("index.sqlite")) continue;
    if (name.find(".tmp") != std::string::npos) problems.push_back(name + " (a temporary)");
    if (entry.file_size() == 0) problems.push_back(name + " (empty)");
  }
  return problems;
}

TEST(StoreFullTest, AFullDiskLosesNothingStartsNothingSaysSoAndRecordingResumesWithRoom) {
  const fs::path root = fresh_dir("store-full");
  const std::string mounted = mount_private_tmpfs(root, 40);
  ASSERT_EQ(mounted, "") << "the test needs a tmpfs of its own (root or user namespaces)";
  const fs::path recordings = root / "recordings", filler = root / "filler";
  fs::create_directories(recordings);
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(),
                                          "--stream-size", "160x120", "--fps", "5", "--autorun",
                                          "expert", "--speed", "4", "--video", "policy", "--min-free-mb", "6"});
  WsClient ws("127.0.0.1", station.port());
  std::set<std::string> recorded;
  std::vector<std::string> failures;
  std::map<std::string, int> seen;  // events by type, for a failure's message
  json last_status;
  // events until `until` holds or `timeout` passes, keeping the recorded ids and the failures
  auto watch = [&](const std::function<bool(const json&)>& until, seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      const auto m = ws.read(milliseconds(500));
      if (!m || m->binary) continue;
      const json event = json::parse(m->data);
      ++seen[event.value("type", "?")];
      if (event["type"] == "status") last_status = event;
      if (event["type"] == "recorded") recorded.insert(event["id"].get<std::string>());
      if (event["type"] == "error") failures.push_back(event["message"]);
      if (until(event)) return event;
    }
    return json();
  };
  // what the viewer got, for a failure's message
  const auto got = [&] {
    std::string all;
    for (const std::string& f : failures) all += "\n  " + f;
    all += "\n  events:";
    for (const auto& [type, count] : seen) all += " " + type + " x" + std::to_string(count);
    return all + "\n  last status: " + last_status.dump();
  };
  ASSERT_FALSE(watch([&](const json&) { return recorded.size() >= 2; }, seconds(120)).is_null())
      << "the expert did not record two episodes in 2 minutes:" << got();

  // the disk fills while an episode runs: its write fails, and no other starts
  ASSERT_FALSE(watch([](const json& e) { return e["type"] == "status" && e["mode"] == "expert"; },
                     seconds(30))
                   .is_null());
  const std::set<std::string> before_full = recorded;
  fill(filler, 0);
  const json refused_status = watch(
      [](const json& e) { return e["type"] == "status" && e["mode"] == "idle" && !e["recording_problem"].is_null(); },
      seconds(60));
  ASSERT_FALSE(refused_status.is_null()) << "no status said recording had stopped";
  const std::string problem = refused_status["recording_problem"];
  // the recorder reports the episode that ended as the disk filled once it has tried to write it
  const auto lost_or_kept = [&] {
    const bool lost = std::any_of(failures.begin(), failures.end(), [](const std::string& f) {
      return f.find("was not recorded") != std::string::npos;
    });
    return lost || recorded.size() > before_full.size();
  };
  watch([&](const json&) { return lost_or_kept(); }, seconds(30));
  EXPECT_TRUE(lost_or_kept()) << "the episode that ran as the disk filled was neither recorded nor reported lost";
  for (const std::string& f : failures) {
    std::printf("reported: %s\n", f.c_str());
    // one line that says why, not the HDF5 driver's dump of buffers and byte counts
    EXPECT_EQ(f.find('\n'), std::string::npos) << f;
    EXPECT_EQ(f.find("buf = 0x"), std::string::npos) << f;
  }

  const json health = json::parse(http_request("127.0.0.1", station.port(), "/api/health").body);
  EXPECT_FALSE(health["storage"]["ok"].get<bool>()) << health.dump();
  EXPECT_EQ(health["storage"]["problem"], problem);
  ws.send_json({{"type", "start"}, {"driver", "teleop"}});
  const json refusal = watch([](const json& e) { return e["type"] == "error"; }, seconds(10));
  ASSERT_FALSE(refusal.is_null()) << "a teleop demo started on a full disk";
  EXPECT_NE(refusal["message"].get<std::string>().find("not started, since it could not be saved"),
            std::string::npos)
      << refusal.dump();

  // the Live page in a real browser shows the banner
  const auto [browser_status, dom] = run_command(
      "chromium --headless --no-sandbox --disable-gpu --disable-background-networking "
      "--disable-component-update --disable-sync --no-first-run --user-data-dir=" +
      (fs::temp_directory_path() / ("store-full-chromium-" + std::to_string(::getpid()))).string() +
      " --virtual-time-budget=8000 --dump-dom http://127.0.0.1:" + std::to_string(station.port()) + "/");
  EXPECT_EQ(browser_status, 0) << dom.substr(0, 2000);
  const auto banner = dom.find("id=\"storage-banner\"");
  ASSERT_NE(banner, std::string::npos) << dom.substr(0, 2000);
  const std::string banner_tag = dom.substr(banner, dom.find('>', banner) - banner);
  EXPECT_EQ(banner_tag.find("hidden"), std::string::npos) << "the banner is hidden: " << banner_tag;
  EXPECT_NE(dom.find("Episodes cannot be saved"), std::string::npos);

  // nothing partial or empty, and every episode recorded before is whole and indexed
  EXPECT_EQ(problems_in(recordings), std::vector<std::string>{});
  for (const std::string& id : recorded) {
    EXPECT_NO_THROW(sim::read_episode_file(recordings / (id + ".h5"))) << id;
    EXPECT_TRUE(fs::exists(recordings / (id + ".mp4")) || fs::exists(recordings / (id + ".webm"))) << id;
    EXPECT_EQ(http_request("127.0.0.1", station.port(), "/api/episodes/" + id).status, 200) << id;
  }

  // room again: recording goes on by itself
  fs::remove(filler);
  const std::size_t had = recorded.size();
  EXPECT_FALSE(watch([&](const json&) { return recorded.size() > had; }, seconds(90)).is_null())
      << "recording did not resume once space was freed";
  const json after = json::parse(http_request("127.0.0.1", station.port(), "/api/health").body);
  EXPECT_TRUE(after["storage"]["ok"].get<bool>()) << after.dump();
  EXPECT_EQ(problems_in(recordings), std::vector<std::string>{});
  station.stop();
  ::umount(root.c_str());
  fs::remove_all(root);
}

}  // namespace
}  // namespace tra::station
