// `station serve`: the live station (simulation, rendering, recording, HTTP/WebSocket server).

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <random>
#include <set>
#include <stdexcept>

#include <boost/asio/ip/address.hpp>
#include <nlohmann/json.hpp>

#include "base/args.h"
#include "base/inference_flags.h"
#include "base/utf8.h"
#include "cli/commands.h"
#include "dds/bridge.h"
#include "dds/flags.h"
#include "live/goal_gallery.h"
#include "live/live_view.h"
#include "live/session.h"
#include "net/request_guard.h"
#include "policies/remote_policy.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "server/server.h"
#include "sim/render/video.h"
#include "store/index.h"
#include "store/recorder.h"
#include "store/store_health.h"

namespace tra::station {

namespace {

namespace fs = std::filesystem;

#ifndef TRA_WEB_DIR
#define TRA_WEB_DIR "web"
#endif

double parse_speed(const std::string& text) {
  return parse_real_flag("speed", text, 0.0, 1000.0,
                         "a real-time factor in [0, 1000] (0 = as fast as possible)");
}

std::filesystem::path web_dir() {
  if (const char* env = std::getenv("TRA_WEB"); env && *env) return env;
  return TRA_WEB_DIR;
}

// Every --policy checkpoint, each for the scene it was trained on (the Live page offers those
// of the scene on screen); one that does not load is an std::invalid_argument naming the file
// (exit 2), before anything listens.
PolicyList load_policies(const std::vector<std::string>& paths,
                         const policy::InferenceOptions& reading) {
  PolicyList policies;
  std::set<std::string> ids;
  for (const std::string& path : paths) {
    std::unique_ptr<DrivingPolicy> loaded;
    try {
      loaded = local_policy(policy::Policy::load(path, "", reading));
    } catch (const std::exception& e) {
      const std::string what = e.what();
      // the policy library names the file; say it where it does not
      throw std::invalid_argument("--policy: " + (what.find(path) == std::string::npos
                                                      ? "checkpoint '" + path + "': " + what
                                                      : what));
    }
    if (!ids.insert(loaded->description().id).second) {
      throw std::invalid_argument("--policy: two checkpoints named '" + loaded->description().id +
                                  "' (a policy is known by its file's stem): rename one of them");
    }
    policies.push_back(std::move(loaded));
  }
  // one small network infers fastest on one thread, and leaves the other cores to the station
  if (!policies.empty()) policy::set_torch_threads(1);
  return policies;
}

// --stall-after teleop=S,expert=S,policy=S,physics=S: the watchdog's limits, each optional
SessionOptions::Watchdog parse_stall_flag(const std::string& text) {
  SessionOptions::Watchdog w;
  for (const std::string& item : split_list(text)) {
    const auto eq = item.find('=');
    const std::string key = item.substr(0, eq);
    double* limit = key == "teleop"    ? &w.teleop_s
                    : key == "expert"  ? &w.expert_s
                    : key == "policy"  ? &w.policy_s
                    : key == "physics" ? &w.physics_step_s
                                       : nullptr;
    if (!limit || eq == std::string::npos) {
      throw std::invalid_argument(
          "--stall-after: expected DRIVER=SECONDS items (teleop, expert, "
          "policy, physics), got '" +
          item + "'");
    }
    *limit = parse_real_flag("stall-after " + key, item.substr(eq + 1), 0.0, 86400.0,
                             "seconds in [0, 86400] (0: never)");
  }
  return w;
}

bool is_loopback(const std::string& host) {
  boost::system::error_code error;
  const auto address = boost::asio::ip::make_address(host, error);
  return !error && address.is_loopback();
}

// 128 random bits as hex: a token for a station that listens off loopback without one
std::string random_token() {
  std::random_device device;
  std::string token;
  for (int i = 0; i < 4; ++i) {
    char word[9];
    std::snprintf(word, sizeof word, "%08x", static_cast<unsigned>(device()));
    token += word;
  }
  return token;
}

// What /api/policies says of a policy.
PolicyListing listing_of(const DrivingPolicy& loaded) {
  PolicyListing listing;
  listing.id = loaded.description().id;
  listing.description = loaded.listing();
  if (listing.description.contains("path")) {
    listing.metrics = std::filesystem::path(listing.description["path"].get<std::string>())
                          .replace_extension(".metrics.jsonl");
  }
  return listing;
}

// What a job or an arena comparison may run: each checkpoint by its file, each remote policy by
// its spec (in the order they were loaded, checkpoints first)
std::vector<eval::StationPolicy> station_policies_of(const std::vector<PolicyListing>& listings,
                                                     const std::vector<std::string>& remote_specs) {
  std::vector<eval::StationPolicy> out;
  std::size_t remote = 0;
  for (const PolicyListing& listing : listings) {
    eval::StationPolicy p;
    p.id = listing.id;
    for (const auto& c : listing.description.value("conditionings", nlohmann::json::array())) {
      p.conditionings.push_back(c.get<std::string>());
    }
    if (listing.description.contains("path")) {
      p.checkpoint = listing.description["path"].get<std::string>();
      p.scene = listing.description.value("scene", "");
    } else if (remote < remote_specs.size()) {
      p.remote = remote_specs[remote++];
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

int run_serve(int argc, char** argv) {
  Args args(argc, argv, 2,
            with_inference({"scene",
                            "host",
                            "port",
                            "token",
                            "token-file",
                            "recordings",
                            "policy",
                            "remote-policy",
                            "stream-size",
                            "fps",
                            "speed",
                            "physics",
                            "autorun",
                            "egl",
                            "seed",
                            "video",
                            "allow-host",
                            "header-timeout",
                            "body-timeout",
                            "idle-timeout",
                            "ws-timeout",
                            "max-connections",
                            "max-connections-per-address",
                            "min-free-mb",
                            "tls-cert",
                            "tls-key",
                            "dds-domain",
                            "dds-interface",
                            "dds-image-hz",
                            "stall-after",
                            "eval-workers",
                            "eval-slurm",
                            "eval-shards"},
                           kInferenceFlags),
            with_inference({"stream-shadows", "no-token", "dds"}, kInferenceSwitches));
  for (const char* flag : {"dds-domain", "dds-interface", "dds-image-hz"}) {
    if (args.has(flag) && !args.on("dds")) {
      throw std::invalid_argument(std::string("--") + flag + ": only with --dds");
    }
  }
  const std::string autorun = args.text("autorun", "");
  if (!autorun.empty() && autorun != "expert") {
    throw std::invalid_argument("--autorun: expected 'expert', got '" + autorun + "'");
  }
  const SessionOptions::Watchdog watchdog = args.has("stall-after")
                                                ? parse_stall_flag(args.text("stall-after"))
                                                : SessionOptions::Watchdog{};
  const std::string video = args.text("video", "hq");
  if (video != "hq" && video != "policy") {
    throw std::invalid_argument("--video: expected hq or policy, got '" + video + "'");
  }
  // checkpoints first: a bad one stops the station before it touches the recordings
  PolicyList policies = load_policies(args.texts("policy"), inference_options(args));
  sim::RendererOptions renderer;
  if (args.has("egl")) renderer.egl_platform = sim::parse_egl_platform(args.text("egl"));
  for (const std::string& spec : args.texts("remote-policy")) {
    const RemotePolicyOptions remote = parse_remote_policy(spec);
    for (const auto& p : policies) {
      if (p->description().id == remote.name) {
        throw std::invalid_argument("--remote-policy '" + spec + "': a policy named '" + remote.name +
                                    "' is loaded already: give it another with ,name=N");
      }
    }
    policies.push_back(remote_policy(remote, renderer));
  }
  std::vector<PolicyListing> policy_listings;
  nlohmann::json policy_ids = nlohmann::json::array();
  for (const auto& p : policies) {
    policy_listings.push_back(listing_of(*p));
    policy_ids.push_back(p->description().id);
  }
  const std::vector<eval::StationPolicy> station_policies =
      station_policies_of(policy_listings, args.texts("remote-policy"));

  EpisodeIndex index(args.text("recordings", "recordings"));
  const double min_free_mb = args.has("min-free-mb")
                                 ? parse_real_flag("min-free-mb", args.text("min-free-mb"), 0.0, 1e7,
                                                   "megabytes in [0, 10000000]")
                                 : 64.0;
  StoreHealth store(index.dir(), static_cast<std::uintmax_t>(min_free_mb * 1e6));
  // probed once, before any episode: an OpenCV without a working codec records without videos
  const std::string& video_codec = sim::working_video_codec();
  GoalGallery goals(index.dir() / "goals", renderer);

  LiveViewOptions view_options;
  std::tie(view_options.width, view_options.height) = args.size("stream-size", {640, 480});
  // refused here, before the port opens: a larger frame is never rendered, so never streamed
  if (view_options.width > kMaxStreamWidth || view_options.height > kMaxStreamHeight) {
    throw std::invalid_argument("--stream-size " + args.text("stream-size") + ": at most " +
                                std::to_string(kMaxStreamWidth) + "x" +
                                std::to_string(kMaxStreamHeight));
  }
  view_options.max_fps = static_cast<double>(args.integer("fps", 40, 1, 120));
  view_options.renderer = renderer;
  // shadows nearly double a software-rendered frame's cost; recorded frames always keep them
  view_options.renderer.shadows = args.on("stream-shadows");

  SessionOptions session_options;
  session_options.scene = args.text("scene", "drawer");
  session_options.speed = parse_speed(args.text("speed", "1"));
  session_options.physics = sim::parse_physics(args.text("physics", "mujoco"));
  session_options.autorun = autorun;
  session_options.first_seed = static_cast<std::uint64_t>(args.integer("seed", 0));
  session_options.renderer = renderer;
  session_options.video = video;
  session_options.watchdog = watchdog;

  ServerOptions server_options;
  server_options.host = args.text("host", "127.0.0.1");
  server_options.port = static_cast<std::uint16_t>(args.integer("port", 8080, 0, 65535));
  server_options.token = token_of(args, "station");
  server_options.allowed_hosts = args.texts("allow-host");
  server_options.tls_cert = args.text("tls-cert", "");
  server_options.tls_key = args.text("tls-key", "");
  for (const std::string& name : server_options.allowed_hosts) {
    if (!host_name_of(name) || name.find(':') != std::string::npos) {
      throw std::invalid_argument("--allow-host: '" + name + "' is not a host name");
    }
  }
  const auto seconds_flag = [&](const std::string& flag, std::chrono::milliseconds fallback) {
    if (!args.has(flag)) return fallback;
    const double s = parse_real_flag(flag, args.text(flag), 0.05, 86400.0, "seconds in [0.05, 86400]");
    return std::chrono::milliseconds(static_cast<long long>(s * 1000.0));
  };
  server_options.header_timeout = seconds_flag("header-timeout", server_options.header_timeout);
  server_options.body_timeout = seconds_flag("body-timeout", server_options.body_timeout);
  server_options.idle_timeout = seconds_flag("idle-timeout", server_options.idle_timeout);
  server_options.websocket_timeout = seconds_flag("ws-timeout", server_options.websocket_timeout);
  server_options.max_connections = static_cast<int>(
      args.integer("max-connections", server_options.max_connections, 1, 1 << 20));
  server_options.max_connections_per_address = static_cast<int>(args.integer(
      "max-connections-per-address",
      std::min(server_options.max_connections, server_options.max_connections_per_address), 1,
      1 << 20));
  if (args.on("no-token") && !server_options.token.empty()) {
    throw std::invalid_argument(
        "--no-token and --token (or --token-file, TRA_STATION_TOKEN): give one of them");
  }
  const bool off_loopback = !is_loopback(server_options.host);
  // off loopback, control needs a token unless the operator opts out in so many words
  const bool generated_token = off_loopback && server_options.token.empty() && !args.on("no-token");
  if (generated_token) server_options.token = random_token();
  server_options.open_off_loopback = off_loopback && server_options.token.empty();
  server_options.web_dir = web_dir();

  Session* session = nullptr;
  std::unique_ptr<dds::Bridge> bridge;  // with --dds; made once the server and the view exist
  nlohmann::json dds_description = nullptr;
  LiveView* live_view = nullptr;
  const auto started = std::chrono::steady_clock::now();
  const auto dds_description_now = [&] {
    if (!bridge) return nlohmann::json(nullptr);
    const dds::BridgeCounters c = bridge->counters();
    nlohmann::json d = dds_description;
    d["published"] = {{"joint_states", c.joint_states}, {"images", c.images}, {"events", c.events}};
    d["commands"] = {{"forwarded", c.commands}, {"refused", c.refused}};
    d["readers"] = {{"joint_states", c.joint_state_readers}, {"images", c.image_readers},
                    {"events", c.event_readers}};
    return d;
  };
  // what opening the store found, said in the log, in /api/health and on the page's banner
  const ReconcileReport& opened = index.opened_report();
  nlohmann::json store_opened = {
      {"indexed", opened.indexed},
      {"removed", opened.removed},
      {"temporaries_deleted", opened.temporaries_deleted},
      {"unreadable", opened.unreadable},
      {"database_recovered", opened.database_recovered.empty()
                                 ? nlohmann::json(nullptr)
                                 : nlohmann::json(opened.database_recovered)}};
  const auto describe = [&] {
    return nlohmann::json{
        {"uptime_s",
         std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()},
        {"scene", session ? session->scene() : session_options.scene},
        {"stream",
         {{"width", view_options.width},
          {"height", view_options.height},
          {"fps", view_options.max_fps}}},
        {"limits", {{"max_translation_m", 0.05}, {"max_rotation_rad", 0.25}}},
        {"egl", live_view ? live_view->egl_description() : ""},
        {"policy", policy_ids.empty() ? nlohmann::json(nullptr) : policy_ids.front()},
        {"policies", policy_ids},
        {"storage", store.check()},
        {"store_opened", store_opened},
        {"video_codec",
         video_codec.empty() ? nlohmann::json(nullptr) : nlohmann::json(video_codec)},
        {"dds", dds_description_now()}};
  };
  // the evaluation queue and the arena, whose events go to every viewer once the server is up
  std::mutex events_mutex;
  Server* events_to = nullptr;
  const auto send_to_all = [&](nlohmann::json event) {
    std::lock_guard lock(events_mutex);
    if (events_to) events_to->send_event(0, json_text(event));
  };
  eval::JobQueueOptions queue_options;
  queue_options.store = fs::absolute(index.dir());
  queue_options.workers = static_cast<int>(args.integer("eval-workers", 1, 1, 64));
  if (args.has("eval-shards") && !args.has("eval-slurm")) {
    throw std::invalid_argument("--eval-shards: only with --eval-slurm");
  }
  if (args.has("eval-slurm")) {
    queue_options.slurm = fs::absolute(args.text("eval-slurm"));
    if (!fs::exists(queue_options.slurm / "submit-eval.sh")) {
      throw std::invalid_argument("--eval-slurm: '" + args.text("eval-slurm") +
                                  "' has no submit-eval.sh (the station/slurm scripts)");
    }
    queue_options.shards = static_cast<int>(args.integer("eval-shards", 2, 1, 1000));
  }
  queue_options.on_change = [&](const nlohmann::json& job) { send_to_all({{"type", "job"}, {"job", job}}); };
  queue_options.on_recorded = [&index] { index.reconcile(); };
  eval::JobQueue jobs(queue_options);
  eval::ArenaOptions arena_options;
  arena_options.store = queue_options.store;
  arena_options.on_change = [&](const nlohmann::json& c) { send_to_all({{"type", "arena"}, {"comparison", c}}); };
  arena_options.on_recorded = [&index] { index.reconcile(); };
  eval::Arena arena(arena_options);

  ServerServices services{index, goals,
                          [&](SessionCommand c) { return session && session->submit(std::move(c)); },
                          describe, std::move(policy_listings)};
  services.jobs = &jobs;
  services.arena = &arena;
  services.station_policies = station_policies;
  Server server(server_options, std::move(services));
  {
    std::lock_guard lock(events_mutex);
    events_to = &server;
  }
  LiveView view(
      view_options,
      [&](std::size_t slot, std::shared_ptr<const std::string> frame) {
        server.broadcast_frame(slot, std::move(frame));
      },
      [&] { return server.viewer_count() > 0; });
  live_view = &view;
  // the DDS bridge joins the server as a viewer of its own and sees every snapshot the view gets
  if (args.on("dds")) {
    dds::BridgeOptions bridge_options;
    bridge_options.domain = parse_dds_domain_flags(args);
    if (args.has("dds-image-hz")) {
      bridge_options.image_hz = parse_real_flag("dds-image-hz", args.text("dds-image-hz"), 0.1, 60.0, "Hz in [0.1, 60]");
    }
    bridge_options.image_width = session_options.record_width;
    bridge_options.image_height = session_options.record_height;
    bridge_options.renderer = renderer;
    const int bridge_viewer = server.join_local_viewer("dds", [&bridge](std::shared_ptr<const std::string> text) {
      if (bridge) bridge->receive(std::move(text));
    });
    bridge = std::make_unique<dds::Bridge>(
        bridge_options, dds::BridgeLinks{[&server, bridge_viewer](std::string command) {
          server.local_command(bridge_viewer, std::move(command));
        }});
    view.set_snapshot_observer([&bridge](const StateSnapshot& s) { bridge->observe(s); });
    dds_description = {{"domain", bridge_options.domain.domain},
                       {"interface", bridge_options.domain.interface.empty() ? nlohmann::json(nullptr)
                                                                            : nlohmann::json(bridge_options.domain.interface)}};
    const std::string where = bridge_options.domain.interface.empty()
                                  ? std::string("any interface")
                                  : "interface " + bridge_options.domain.interface;
    std::printf("station: DDS on domain %d (%s): rt/joint_states, rt/ee_pose, rt/camera/*/image_raw, "
                "rt/station/episode_events; commands on rt/cmd_vel, rt/gripper_command\n",
                bridge_options.domain.domain, where.c_str());
  }
  Recorder recorder(
      index,
      [&](const sim::EpisodeSummary& s) {
        server.send_event(0, json_text(nlohmann::json{{"type", "recorded"},
                                                      {"id", s.id},
                                                      {"task", s.task},
                                                      {"driver", s.driver},
                                                      {"success", s.progress.success}}));
      },
      [&](const std::string& message) {
        server.send_event(0, json_text(nlohmann::json{
                                 {"type", "error"}, {"message", message}, {"command", nullptr}}));
      },
      &store);
  Session live_session(
      session_options, view, recorder, goals, index,
      SessionLinks{[&](int viewer, const std::string& event) { server.send_event(viewer, event); },
                   [&] { return server.viewer_count(); },
                   [&] {
                     const StoreHealth::Status status = store.check();
                     return status.ok ? std::string() : status.problem;
                   }},
      std::move(policies));
  session = &live_session;

  std::printf(
      "station: recordings in %s (%zu episodes; %d added, %d rows of missing files "
      "removed, %d temporaries removed)\n",
      index.dir().c_str(), index.list().size(), opened.indexed, opened.removed,
      opened.temporaries_deleted);
  if (!opened.database_recovered.empty()) {
    std::fprintf(stderr, "station: warning: the index was rebuilt from the episode files: %s\n",
                 opened.database_recovered.c_str());
  }
  for (const std::string& problem : opened.unreadable) {
    std::fprintf(stderr, "station: warning: not an episode, left out of the index: %s\n",
                 problem.c_str());
  }
  if (video_codec.empty()) {
    std::fprintf(stderr, "station: warning: OpenCV here writes neither H.264 nor VP8: episodes are "
                         "recorded without videos\n");
  } else {
    std::printf("station: episode videos in %s\n", video_codec.c_str());
  }
  std::printf("station: scene %s, stream %dx%d at up to %.0f fps\n", session_options.scene.c_str(),
              view_options.width, view_options.height, view_options.max_fps);
  for (const auto& id : policy_ids) {
    std::printf("station: policy %s loaded\n", id.get<std::string>().c_str());
  }
  std::printf("station: listening on %s://%s:%u\n", server.scheme().c_str(),
              server_options.host.c_str(), static_cast<unsigned>(server.port()));
  if (generated_token) {
    const std::string name = server_options.host == "0.0.0.0" || server_options.host == "::"
                                 ? machine_host_name()
                                 : server_options.host;
    std::printf("station: control needs a token; open this URL to have it:\n"
                "station:   %s://%s:%u/?token=%s\n",
                server.scheme().c_str(), name.c_str(), static_cast<unsigned>(server.port()), server_options.token.c_str());
  }
  if (server_options.open_off_loopback) {
    std::fprintf(stderr,
                 "station: warning: listening on %s without a token (--no-token): anyone who can "
                 "reach port %u may control the arm\n",
                 server_options.host.c_str(), static_cast<unsigned>(server.port()));
  }
  std::fflush(stdout);
  server.run();
  std::printf("station: stopping\n");
  session = nullptr;
  {
    std::lock_guard lock(events_mutex);
    events_to = nullptr;
  }
  return 0;
}

}  // namespace tra::station
