// Policies in the live station, as a client sees them: demos recorded and tiny checkpoints
// trained by the real `station` binary, a real `station serve --policy ...` on loopback, policy
// episodes started and watched through a real WebSocket, and their records in the index.

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"
#include "policy/policy.h"
#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"

namespace tra::station {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr const char* kHost = "127.0.0.1";


std::uint32_t crc32_of(const char* data, std::size_t size) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) {
    crc = table[(crc ^ static_cast<unsigned char>(data[i])) & 0xFF] ^ (crc >> 8);
  }
  return crc ^ 0xFFFFFFFFu;
}

std::uint32_t read_u32(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);  // zip is little endian, as is this machine
  return v;
}
std::uint16_t read_u16(const std::string& bytes, std::size_t at) {
  std::uint16_t v = 0;
  std::memcpy(&v, bytes.data() + at, 2);
  return v;
}
void write_u32(std::string& bytes, std::size_t at, std::uint32_t v) {
  std::memcpy(bytes.data() + at, &v, 4);
}

// A copy of a checkpoint whose every stored tensor is NaN, so that its policy loads but every
// action it chooses is not finite. A torch checkpoint is a zip of stored (uncompressed) records,
// the tensors its `<archive>/data/<n>` records; each is overwritten and its CRC mended in the
// central directory and in the data descriptor that follows the record.
void write_nan_checkpoint(const std::filesystem::path& from, const std::filesystem::path& to) {
  std::ifstream in(from, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t end_record = bytes.rfind(std::string("PK\x05\x06", 4));
  ASSERT_NE(end_record, std::string::npos) << from << " is not a zip archive";
  const std::uint16_t entries = read_u16(bytes, end_record + 10);
  std::size_t at = read_u32(bytes, end_record + 16);
  int poisoned = 0;
  for (int i = 0; i < entries && at + 46 <= bytes.size(); ++i) {
    ASSERT_EQ(read_u32(bytes, at), 0x02014b50u) << "central directory entry " << i;
    const std::uint16_t method = read_u16(bytes, at + 10);
    const std::uint32_t size = read_u32(bytes, at + 20);
    const std::uint16_t name_length = read_u16(bytes, at + 28);
    const std::size_t next =
        at + 46 + name_length + read_u16(bytes, at + 30) + read_u16(bytes, at + 32);
    const std::string name = bytes.substr(at + 46, name_length);
    const std::size_t local = read_u32(bytes, at + 42);
    if (method == 0 && name.find("/data/") != std::string::npos && size % 4 == 0) {
      const std::size_t data =
          local + 30 + read_u16(bytes, local + 26) + read_u16(bytes, local + 28);
      const std::uint32_t nan_bits = 0x7fc00000u;
      for (std::size_t k = 0; k < size; k += 4) std::memcpy(bytes.data() + data + k, &nan_bits, 4);
      const std::uint32_t crc = crc32_of(bytes.data() + data, size);
      write_u32(bytes, at + 16, crc);
      if (read_u16(bytes, local + 6) & 0x8) {  // a data descriptor follows, maybe signed
        const std::size_t descriptor = data + size;
        write_u32(bytes, descriptor + (read_u32(bytes, descriptor) == 0x08074b50u ? 4 : 0), crc);
      } else {
        write_u32(bytes, local + 14, crc);
      }
      ++poisoned;
    }
    at = next;
  }
  ASSERT_GT(poisoned, 0) << from << " has no stored tensor records";
  std::ofstream(to, std::ios::binary) << bytes;
}

// A two-step episode file of driver `policy:tiny-old` in `dir`, recorded with `conditioning`
// ("" as in a file from before episodes stored it) and a goal image or none.
void write_old_policy_episode(const std::filesystem::path& dir, const std::string& id,
                              const std::string& conditioning, bool goal_image) {
  sim::EpisodeRecord r;
  sim::EpisodeSummary& s = r.summary;
  s.id = id;
  s.scene = "drawer";
  s.task = "open_drawer";
  s.instruction = "open the drawer";
  s.driver = "policy:tiny-old";
  s.checkpoint = "tiny-old";
  s.conditioning = conditioning;
  s.kind = "eval";
  s.started_at = "2026-12-13T06:15:00.000Z";
  s.steps = 2;
  s.progress = {false, 0.0, {}};
  s.has_goal_image = goal_image;
  r.states.assign(3, sim::WorldState{{1.0, 2.0}});
  r.actions.assign(2, sim::Action{});
  r.proprio.assign(3, sim::Proprio{});
  r.step_wall_s.assign(2, 0.2);
  r.sub_goals_met.assign(3, {});
  if (goal_image) r.goal_image = sim::Image{4, 3, std::vector<std::uint8_t>(36, 128)};
  std::filesystem::create_directories(dir);
  sim::write_episode_file(r, dir / (id + ".h5"));
}

class ServePolicyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(fresh_dir("serve-policy"));
    const std::string station = STATION_BINARY;
    const std::string demos = (*dir_ / "demos").string();
    // kept tiny: two demos per training task, a couple of hundred small-batch steps
    const auto [demos_status, demos_output] = run_command(
        station +
        " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " + demos);
    ASSERT_EQ(demos_status, 0) << demos_output;
    const auto [tra_status, tra_output] =
        run_command(station + " train --method tra --data " + demos + " --steps 200 --batch 32 " +
            "--warmup 0 --log-every 20 --threads 1 --out " + (*dir_ / "tiny-tra.pt").string());
    ASSERT_EQ(tra_status, 0) << tra_output;
    const auto [lcbc_status, lcbc_output] =
        run_command(station + " train --method lcbc --data " + demos + " --steps 20 --batch 16 " +
            "--warmup 0 --log-every 10 --threads 1 --out " + (*dir_ / "tiny-lcbc.pt").string());
    ASSERT_EQ(lcbc_status, 0) << lcbc_output;
    write_nan_checkpoint(*dir_ / "tiny-lcbc.pt", *dir_ / "tiny-nan.pt");
    // a checkpoint of another scene, loaded beside the drawer's
    const std::string semantic_demos = (*dir_ / "semantic-demos").string();
    const auto [semantic_status, semantic_output] = run_command(
        station + " demos --scene semantic_generalization --tasks training --episodes-per-task 1 " +
        "--no-frames --out " + semantic_demos);
    ASSERT_EQ(semantic_status, 0) << semantic_output;
    const auto [semantic_tra_status, semantic_tra_output] = run_command(
        station + " train --method tra --data " + semantic_demos + " --steps 100 --batch 32 " +
        "--warmup 0 --log-every 20 --threads 1 --out " + (*dir_ / "tiny-semantic.pt").string());
    ASSERT_EQ(semantic_tra_status, 0) << semantic_tra_output;
    // recordings of a policy no longer loaded, indexed when the station opens its store
    write_old_policy_episode(*dir_ / "recordings", "old-goal-unrecorded", "", true);
    write_old_policy_episode(*dir_ / "recordings", "old-language-unrecorded", "", false);
    write_old_policy_episode(*dir_ / "recordings", "old-language-with-goal-image", "language",
                             true);
    // four times real time: a 60-step episode takes about 3 s
    station_ = new StationProcess(
        STATION_BINARY,
        {"--scene", "drawer", "--recordings", (*dir_ / "recordings").string(), "--stream-size",
         "160x120", "--speed", "4", "--clause-steps", "10", "--waypoints", "--policy", (*dir_ / "tiny-tra.pt").string(), "--policy",
         (*dir_ / "tiny-lcbc.pt").string(), "--policy", (*dir_ / "tiny-nan.pt").string(),
         "--policy", (*dir_ / "tiny-semantic.pt").string()});
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override {
    ASSERT_NE(station_, nullptr) << "the station did not start (see the suite's set-up)";
  }

  static json get_json(const std::string& target, int expected_status = 200) {
    const HttpResult r = http_request(kHost, station_->port(), target);
    EXPECT_EQ(r.status, expected_status) << target << ": " << r.body;
    return json::parse(r.body, nullptr, false);
  }
  static std::unique_ptr<WsClient> connect() {
    return std::make_unique<WsClient>(kHost, station_->port());
  }
  static json wait_status(WsClient& ws, const std::function<bool(const json&)>& until) {
    json last;
    if (auto s = ws.wait_event_until("status", until, seconds(15), &last)) return *s;
    ADD_FAILURE() << "no matching status; last: " << last.dump();
    return last;
  }

  // What one policy episode showed a viewer: its start, the statuses while the policy drove,
  // its end and its recording.
  struct Watched {
    json started, ended, recorded;
    std::vector<json> policy_statuses;
  };
  // With `stop_at_step`, it sends stop once a status shows the episode that far; `quiet` is how
  // long it waits for any event (a goal episode computes its goal states before it starts).
  static Watched watch_episode(WsClient& ws, std::optional<int> stop_at_step = std::nullopt,
                               milliseconds quiet = milliseconds(5000)) {
    Watched w;
    bool stopped = false;
    const auto deadline = std::chrono::steady_clock::now() + seconds(120);
    while (std::chrono::steady_clock::now() < deadline && w.recorded.is_null()) {
      const auto m = ws.read(quiet);
      if (!m) break;
      if (m->binary) continue;
      const json event = json::parse(m->data);
      const std::string type = event["type"];
      if (type == "episode_started") w.started = event;
      if (type == "episode_ended") w.ended = event;
      if (type == "recorded") w.recorded = event;
      if (type == "error") ADD_FAILURE() << "error event: " << event.dump();
      if (type == "status" && event["episode"].is_object() &&
          event["episode"]["policy"].is_object()) {
        w.policy_statuses.push_back(event);
        if (stop_at_step && !stopped && event["episode"]["step"].get<int>() >= *stop_at_step) {
          ws.send_json({{"type", "stop"}});
          stopped = true;
        }
      }
    }
    return w;
  }
  static json expect_error(WsClient& ws, const json& command, const std::string& wanted) {
    ws.send_json(command);
    const auto error = ws.wait_event("error", seconds(30));
    if (!error) {
      ADD_FAILURE() << "no error event for " << command.dump();
      return {};
    }
    EXPECT_NE((*error)["message"].get<std::string>().find(wanted), std::string::npos)
        << "wanted '" << wanted << "' in: " << error->dump();
    EXPECT_EQ((*error)["command"], "start");
    return *error;
  }

  static std::filesystem::path* dir_;
  static StationProcess* station_;
};
std::filesystem::path* ServePolicyTest::dir_ = nullptr;
StationProcess* ServePolicyTest::station_ = nullptr;

TEST_F(ServePolicyTest, ListsTheLoadedPoliciesAndTheirTrainingCurves) {
  const json health = get_json("/api/health");
  EXPECT_EQ(health["policies"], json::array({"tiny-tra", "tiny-lcbc", "tiny-nan", "tiny-semantic"}))
      << health.dump();
  const json policies = get_json("/api/policies");
  ASSERT_EQ(policies.size(), 4u) << policies.dump();
  const json& tra = policies[0];
  EXPECT_EQ(tra["id"], "tiny-tra");
  EXPECT_EQ(tra["driver"], "policy:tiny-tra");
  EXPECT_EQ(tra["method"], "tra");
  EXPECT_EQ(tra["mode"], "state");
  EXPECT_EQ(tra["conditionings"], json::array({"language", "goal"}));
  EXPECT_TRUE(tra["alignment"].get<bool>());
  EXPECT_EQ(tra["checkpoint"]["step"], 200);
  const json& lcbc = policies[1];
  EXPECT_EQ(lcbc["conditionings"], json::array({"language"}));
  EXPECT_FALSE(lcbc["alignment"].get<bool>());
  ASSERT_TRUE(tra["metrics_url"].is_string()) << tra.dump();
  EXPECT_NE(tra["metrics"].get<std::string>().find("tiny-tra.metrics.jsonl"), std::string::npos);
  const json curve = get_json(tra["metrics_url"]);
  ASSERT_EQ(curve.size(), 10u) << "200 steps logged every 20: " << curve.dump();
  EXPECT_EQ(curve.back()["step"], 200);
  EXPECT_TRUE(curve.back()["loss"].is_number());
  EXPECT_TRUE(curve.back()["accuracy_temporal"].is_number());
  EXPECT_EQ(get_json("/api/policies/nope/metrics", 404)["error"], "no policy 'nope' is loaded");
}

// `station policy-eval` headless on the same checkpoint: every seed accounted for, failures of
// a pick and place sorted into never lifted and lifted, and --trace one line per step.
TEST_F(ServePolicyTest, PolicyEvalSortsItsFailuresAndTracesEveryStep) {
  const std::string station = STATION_BINARY;
  const std::string table = (*dir_ / "eval.json").string(), trace = (*dir_ / "trace.jsonl").string();
  const auto [status, output] =
      run_command(station + " policy-eval --policy " + (*dir_ / "tiny-tra.pt").string() +
          " --tasks open_drawer,put_mushroom_in_drawer --seeds 2 --conditioning language" +
          " --staged-starts --threads 1 --json " + table + " --trace " + trace);
  ASSERT_EQ(status, 0) << output;
  EXPECT_NE(output.find("never lifted / lifted"), std::string::npos) << output;
  std::ifstream table_file(table);
  const json results = json::parse(table_file)["results"];
  ASSERT_EQ(results.size(), 2u) << results.dump();
  std::map<std::string, int> trace_steps_expected;
  for (const json& r : results) {
    const auto failed = static_cast<int>(r["failed_seeds"].size());
    EXPECT_LE(r["failed_stalled"].get<int>(), failed) << r.dump();
    int explained = 0;
    for (const auto& [reason, count] : r["failure_reasons"].items()) {
      EXPECT_FALSE(reason.empty()) << r.dump();
      EXPECT_EQ(reason.find(" ("), std::string::npos) << "counted without measurements: " << reason;
      explained += count.get<int>();
    }
    EXPECT_EQ(explained, failed) << "every failure has its reason: " << r.dump();
    ASSERT_EQ(r["episodes"].size(), 2u) << r.dump();
    int episodes_failed = 0;
    for (const json& e : r["episodes"]) {
      episodes_failed += e["success"].get<bool>() ? 0 : 1;
      EXPECT_TRUE(e["staged_tasks"].is_array()) << e.dump();
    }
    EXPECT_EQ(episodes_failed, failed) << r.dump();
    if (r["task"] == "put_mushroom_in_drawer") {
      EXPECT_EQ(r["failed_never_lifted"].get<int>() + r["failed_lifted"].get<int>(), failed)
          << r.dump();
    } else {
      EXPECT_FALSE(r.contains("failed_never_lifted")) << "a drawer lifts nothing: " << r.dump();
    }
    trace_steps_expected[r["task"]] =
        static_cast<int>(std::lround(r["mean_steps"].get<double>() * r["seeds"].get<double>()));
  }
  std::ifstream trace_file(trace);
  std::map<std::string, int> trace_steps;
  std::map<std::pair<std::string, std::uint64_t>, int> last_step;
  for (std::string line; std::getline(trace_file, line);) {
    const json step = json::parse(line);
    const std::string task = step["task"];
    ++trace_steps[task];
    int& last = last_step[{task, step["seed"].get<std::uint64_t>()}];
    EXPECT_EQ(step["step"].get<int>(), last + 1) << "steps in order, none missing: " << line;
    last = step["step"].get<int>();
    EXPECT_EQ(step["action"].size(), 7u) << line;
    EXPECT_EQ(step["proprio"].size(), 7u) << line;
    EXPECT_EQ(step.contains("grasp_site"), task == "put_mushroom_in_drawer") << line;
  }
  EXPECT_EQ(trace_steps, trace_steps_expected);

  const auto [bad_status, bad_output] =
      run_command(station + " policy-eval --policy " + (*dir_ / "tiny-tra.pt").string() +
          " --seeds 1 --trace /nonexistent/dir/trace.jsonl");
  EXPECT_NE(bad_status, 0);
  EXPECT_NE(bad_output.find("--trace '/nonexistent/dir/trace.jsonl': cannot write it"),
            std::string::npos)
      << bad_output;
  const auto [one_stage_status, one_stage_output] =
      run_command(station + " policy-eval --policy " + (*dir_ / "tiny-tra.pt").string() +
          " --tasks open_drawer --seeds 1 --expert-stages 1");
  EXPECT_NE(one_stage_status, 0);
  EXPECT_NE(one_stage_output.find("task 'open_drawer' has 1, so none would be left to"),
            std::string::npos)
      << one_stage_output;
  EXPECT_EQ(one_stage_output.find("failures (pick and place"), std::string::npos)
      << "refused before any episode ran: " << one_stage_output;
}

TEST_F(ServePolicyTest, LanguageAndGoalConditionedEpisodesAreRecorded) {
  auto ws = connect();
  // close_drawer is selected (the drawer starts open); the typed instruction names another task,
  // which the episode takes from that task's own start (the drawer closed)
  ws->send_json({{"type", "reset"}, {"task", "close_drawer"}, {"seed", 31}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 31 && s["task"] == "close_drawer"; });
  ws->send_json({{"type", "start"},
                 {"driver", "policy"},
                 {"policy", "tiny-tra"},
                 {"conditioning", "language"},
                 {"instruction", "  Open the drawer. "}});
  const Watched language = watch_episode(*ws);
  ASSERT_TRUE(language.recorded.is_object()) << "the language episode was not recorded";
  EXPECT_EQ(language.started["driver"], "policy:tiny-tra");
  EXPECT_EQ(language.started["checkpoint"], "tiny-tra");
  EXPECT_EQ(language.started["conditioning"], "language");
  EXPECT_EQ(language.started["task"], "open_drawer") << language.started.dump();
  EXPECT_EQ(language.started["seed"], 31);
  ASSERT_FALSE(language.policy_statuses.empty()) << "no status showed the policy driving";
  const json& telemetry = language.policy_statuses.back()["episode"]["policy"];
  EXPECT_EQ(telemetry["checkpoint"], "tiny-tra");
  EXPECT_EQ(telemetry["conditioning"], "language");
  EXPECT_GT(telemetry["inference_ms"].get<double>(), 0.0);
  ASSERT_FALSE(telemetry["alignment"].empty());
  for (const json& a : telemetry["alignment"]) {
    ASSERT_TRUE(a.is_number()) << "TRA has phi: every step has an alignment";
    EXPECT_GE(a.get<double>(), -1.0001);
    EXPECT_LE(a.get<double>(), 1.0001);
  }
  EXPECT_EQ(telemetry["gallery_goals"], 3);
  const std::string nearest = telemetry["nearest_goal"];
  EXPECT_TRUE(nearest == "open_drawer" || nearest == "close_drawer" ||
              nearest == "put_mushroom_in_drawer")
      << nearest;
  const json& ended = language.ended;
  EXPECT_TRUE(ended["reason"] == "success" || ended["reason"] == "step_limit") << ended.dump();
  EXPECT_GT(ended["steps"].get<int>(), 3) << "opened at once: the world kept close_drawer's start";
  EXPECT_EQ(ended["policy"]["inferences"], ended["steps"]);
  EXPECT_GT(ended["policy"]["mean_inference_ms"].get<double>(), 0.0);
  std::printf("inference per step (tiny tra, state mode): mean %.3f ms, max %.3f ms over %d\n",
              ended["policy"]["mean_inference_ms"].get<double>(),
              ended["policy"]["max_inference_ms"].get<double>(), ended["steps"].get<int>());
  // the policy thread acted on exactly the states the episode went through: the same
  // checkpoint, run here on each recorded state, chooses each recorded action bit for bit
  {
    const sim::EpisodeRecord record = sim::read_episode_file(
        *dir_ / "recordings" / (language.recorded["id"].get<std::string>() + ".h5"));
    ASSERT_EQ(record.states.size(), record.actions.size() + 1);
    policy::set_torch_threads(1);  // as the station runs its policies
    const auto in_process = policy::Policy::load(*dir_ / "tiny-tra.pt", "drawer");
    in_process->condition_on_instruction("  Open the drawer. ");
    sim::World replica(sim::load_scene("drawer"));
    for (std::size_t t = 0; t < record.actions.size(); ++t) {
      replica.restore_state(record.states[t]);
      const sim::Action chosen = in_process->act(replica);
      for (int i = 0; i < 7; ++i) {
        ASSERT_EQ(chosen[i], record.actions[t][i]) << "step " << t << ", action[" << i << "]";
      }
    }
  }

  // goal: close_drawer's goal state, where the expert leaves it from this same seed
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 32}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 32 && s["mode"] == "idle"; });
  ws->send_json({{"type", "start"},
                 {"driver", "policy"},
                 {"policy", "tiny-tra"},
                 {"conditioning", "goal"},
                 {"goal_task", "close_drawer"}});
  const Watched goal = watch_episode(*ws);
  ASSERT_TRUE(goal.recorded.is_object()) << "the goal episode was not recorded";
  EXPECT_EQ(goal.started["conditioning"], "goal");
  EXPECT_EQ(goal.started["goal_task"], "close_drawer");
  EXPECT_EQ(goal.started["task"], "close_drawer");
  EXPECT_EQ(goal.started["instruction"], "close the drawer");
  ws->send_json({{"type", "release_control"}});

  const json listed = get_json("/api/episodes?driver=policy:tiny-tra");
  std::map<std::string, json> by_id;
  for (const json& e : listed["episodes"]) by_id[e["id"]] = e;
  ASSERT_EQ(by_id.count(language.recorded["id"]), 1u) << listed.dump();
  ASSERT_EQ(by_id.count(goal.recorded["id"]), 1u) << listed.dump();
  const json& language_row = by_id[language.recorded["id"]];
  EXPECT_EQ(language_row["driver"], "policy:tiny-tra");
  EXPECT_EQ(language_row["checkpoint"], "tiny-tra");
  EXPECT_EQ(language_row["kind"], "eval");
  EXPECT_EQ(language_row["task"], "open_drawer");
  EXPECT_EQ(language_row["instruction"], "  Open the drawer. ");
  EXPECT_EQ(language_row["conditioning"], "language");
  EXPECT_FALSE(language_row["has_goal_image"].get<bool>());
  EXPECT_EQ(language_row["physics"], "mujoco") << "the engine the station runs";
  const json& goal_row = by_id[goal.recorded["id"]];
  EXPECT_EQ(goal_row["checkpoint"], "tiny-tra");
  EXPECT_EQ(goal_row["task"], "close_drawer");
  EXPECT_EQ(goal_row["conditioning"], "goal");
  EXPECT_TRUE(goal_row["has_goal_image"].get<bool>());
  // the files themselves record each episode's conditioning
  const std::filesystem::path recordings = *dir_ / "recordings";
  EXPECT_EQ(sim::read_episode_summary(recordings /
                                      (language.recorded["id"].get<std::string>() + ".h5"))
                .conditioning,
            "language");
  EXPECT_EQ(
      sim::read_episode_summary(recordings / (goal.recorded["id"].get<std::string>() + ".h5"))
          .conditioning,
      "goal");
  EXPECT_EQ(get_json("/api/episodes/" + language.recorded["id"].get<std::string>())["conditioning"],
            "language");
  EXPECT_EQ(get_json("/api/episodes/" + goal.recorded["id"].get<std::string>())["conditioning"],
            "goal");
  EXPECT_EQ(http_request(kHost, station_->port(),
                         "/api/episodes/" + goal.recorded["id"].get<std::string>() + "/goal.jpg")
                .status,
            200);
  // every policy episode is filed under `policy` too
  EXPECT_GE(get_json("/api/episodes?driver=policy")["count"].get<int>(), 2);
}

TEST_F(ServePolicyTest, ACompositeSentenceIsCarriedOutClauseByClauseAndThePlanIsRecorded) {
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 33}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 33 && s["mode"] == "idle"; });
  const std::string sentence = "open the drawer and then close the drawer";
  // no task says it: it runs as the task the operator names, here the last clause's
  ws->send_json({{"type", "start"},
                 {"driver", "policy"},
                 {"policy", "tiny-tra"},
                 {"conditioning", "language"},
                 {"instruction", sentence},
                 {"task", "close_drawer"}});
  const Watched w = watch_episode(*ws);
  EXPECT_EQ(w.started["task"], "close_drawer");
  ASSERT_TRUE(w.recorded.is_object()) << "the episode was not recorded";
  ASSERT_FALSE(w.policy_statuses.empty());
  // the plan as the viewers saw it: both clauses, the first begun at step 0, and (the station
  // runs with --clause-steps 10, and the tiny policy does little) a switch by step 10
  json last_plan;
  int first_switch_seen = -1;
  for (const json& status : w.policy_statuses) {
    if (status["episode"]["policy"]["inference_ms"].is_null()) continue;  // before the first step
    const json& plan = status["episode"]["policy"]["plan"];
    ASSERT_TRUE(plan.is_object()) << status.dump();
    if (first_switch_seen < 0 && plan["events"].size() >= 2) {
      first_switch_seen = status["episode"]["step"].get<int>();
    }
    last_plan = plan;
  }
  EXPECT_EQ(last_plan["instruction"], sentence);
  EXPECT_EQ(last_plan["stages"], json::parse(R"([["open the drawer"], ["close the drawer"]])"));
  const json& events = last_plan["events"];
  ASSERT_GE(events.size(), 2u) << last_plan.dump();
  EXPECT_EQ(events[0]["reason"], "start");
  EXPECT_EQ(events[0]["step"], 0);
  EXPECT_EQ(events[0]["text"], "open the drawer");
  EXPECT_EQ(events[1]["left"], "open the drawer");
  EXPECT_EQ(events[1]["text"], "close the drawer");
  EXPECT_LE(events[1]["step"].get<int>(), 10);
  EXPECT_TRUE(events[1]["reason"] == "done" || events[1]["reason"] == "step limit");
  EXPECT_GE(first_switch_seen, 0) << "no status carried the switch";
  // the episode's file and the API keep the plan as it ended
  const std::string id = w.recorded["id"];
  const sim::EpisodeSummary recorded =
      sim::read_episode_summary(*dir_ / "recordings" / (id + ".h5"));
  ASSERT_FALSE(recorded.plan.empty());
  EXPECT_EQ(json::parse(recorded.plan)["events"], w.ended["policy"]["plan"]["events"]);
  EXPECT_EQ(get_json("/api/episodes/" + id)["plan"]["stages"], last_plan["stages"]);
  // a single-step sentence carries no plan
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 34}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 34 && s["mode"] == "idle"; });
  ws->send_json({{"type", "start"},
                 {"driver", "policy"},
                 {"policy", "tiny-tra"},
                 {"conditioning", "language"},
                 {"instruction", "open the drawer"}});
  const Watched single = watch_episode(*ws);
  ASSERT_TRUE(single.recorded.is_object());
  EXPECT_TRUE(single.ended["policy"]["plan"].is_null()) << single.ended.dump();
  ws->send_json({{"type", "release_control"}});
}

TEST_F(ServePolicyTest, TheApiShowsTheRecordedConditioningOrForOlderFilesTheGoalImages) {
  const json listed = get_json("/api/episodes?driver=policy:tiny-old");
  std::map<std::string, json> by_id;
  for (const json& e : listed["episodes"]) by_id[e["id"]] = e;
  ASSERT_EQ(by_id.size(), 3u) << listed.dump();
  // recorded before files stored it: inferred from the goal image
  EXPECT_EQ(by_id["old-goal-unrecorded"]["conditioning"], "goal");
  EXPECT_EQ(by_id["old-language-unrecorded"]["conditioning"], "language");
  // recorded: the file's word stands, whatever else it holds
  EXPECT_EQ(by_id["old-language-with-goal-image"]["conditioning"], "language");
  EXPECT_EQ(get_json("/api/episodes/old-language-with-goal-image")["conditioning"], "language");
}

TEST_F(ServePolicyTest, BadPolicyRequestsGetErrorsAndTheStationKeepsServing) {
  auto ws = connect();
  expect_error(*ws, {{"type", "start"}, {"driver", "policy"}, {"policy", "nope"}},
               "no policy 'nope' is loaded (loaded: tiny-tra, tiny-lcbc, tiny-nan, tiny-semantic)");
  expect_error(*ws, {{"type", "start"}, {"driver", "policy"}},
               "'policy' is required: name a checkpoint");
  expect_error(*ws,
               {{"type", "start"},
                {"driver", "policy"},
                {"policy", "tiny-lcbc"},
                {"conditioning", "goal"},
                {"goal_task", "open_drawer"}},
               "policy 'tiny-lcbc' (lcbc) takes instructions, not goals");
  expect_error(
      *ws,
      {{"type", "start"}, {"driver", "policy"}, {"policy", "tiny-tra"}, {"conditioning", "smell"}},
      "'conditioning' must be language or goal, not 'smell'");
  expect_error(*ws,
               {{"type", "start"},
                {"driver", "policy"},
                {"policy", "tiny-tra"},
                {"conditioning", "goal"},
                {"goal_task", "juggle"}},
               "no task 'juggle'");
  expect_error(*ws,
               {{"type", "start"},
                {"driver", "policy"},
                {"policy", "tiny-tra"},
                {"goal", {{"source", "current"}}}},
               "a policy episode takes no goal image");
  ws->send_json({{"type", "ping"}, {"t", 7}});
  const auto pong = ws->wait_event("pong", seconds(5));
  ASSERT_TRUE(pong) << "the connection did not survive the bad commands";
  EXPECT_EQ((*pong)["t"], 7);

  // the station still runs policies: lcbc has no phi, so its alignment is null
  ws->send_json({{"type", "start"}, {"driver", "policy"}, {"policy", "tiny-lcbc"}});
  const auto started = ws->wait_event("episode_started", seconds(30));
  ASSERT_TRUE(started) << "no lcbc episode started";
  EXPECT_EQ((*started)["driver"], "policy:tiny-lcbc");
  EXPECT_EQ((*started)["conditioning"], "language");
  const json driving = wait_status(*ws, [](const json& s) {
    return s["episode"].is_object() && !s["episode"]["policy"]["alignment"].empty();
  });
  EXPECT_TRUE(driving["episode"]["policy"]["alignment"][0].is_null()) << driving.dump();
  EXPECT_TRUE(driving["episode"]["policy"]["nearest_goal"].is_null());
  ws->send_json({{"type", "stop"}});
  const auto ended = ws->wait_event("episode_ended", seconds(10));
  ASSERT_TRUE(ended);
  EXPECT_EQ((*ended)["reason"], "stopped");
  EXPECT_EQ((*ended)["policy"]["checkpoint"], "tiny-lcbc");
  ws->send_json({{"type", "release_control"}});
  EXPECT_TRUE(station_->alive());
}

TEST_F(ServePolicyTest, APolicyThatFailsEndsItsEpisodeWithTheErrorRecorded) {
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 41}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 41 && s["mode"] == "idle"; });
  ws->send_json({{"type", "start"}, {"driver", "policy"}, {"policy", "tiny-nan"}});
  const auto error = ws->wait_event("error", seconds(30));
  ASSERT_TRUE(error) << "no error event from a policy whose actions are NaN";
  const std::string message = (*error)["message"];
  EXPECT_NE(message.find("policy 'tiny-nan': action component 0 is not finite"), std::string::npos)
      << message;
  const auto ended = ws->wait_event("episode_ended", seconds(10));
  ASSERT_TRUE(ended);
  EXPECT_EQ((*ended)["reason"], "error");
  EXPECT_EQ((*ended)["error"], message);
  EXPECT_EQ((*ended)["driver"], "policy:tiny-nan");
  const auto recorded = ws->wait_event("recorded", seconds(30));
  ASSERT_TRUE(recorded) << "the failed episode was not recorded";
  const json row = get_json("/api/episodes/" + (*recorded)["id"].get<std::string>());
  EXPECT_EQ(row["error"], message);
  EXPECT_EQ(row["checkpoint"], "tiny-nan");
  EXPECT_EQ(row["steps"], 0);

  // the session carries on: the world takes commands and another policy drives
  ws->send_json({{"type", "start"}, {"driver", "policy"}, {"policy", "tiny-lcbc"}});
  const auto next = ws->wait_event("episode_started", seconds(30));
  ASSERT_TRUE(next) << "no episode after the failed one";
  EXPECT_EQ((*next)["driver"], "policy:tiny-lcbc");
  ws->send_json({{"type", "stop"}});
  ASSERT_TRUE(ws->wait_event("episode_ended", seconds(10)));
  ws->send_json({{"type", "release_control"}});
  EXPECT_TRUE(station_->alive());
}

// Last in the suite: it moves the station to another scene, and back.
TEST_F(ServePolicyTest, ACompositeGoalIsReachedByWayOfWaypointsAndThePlanIsRecorded) {
  // each checkpoint is loaded for the scene it was trained on, and drives only there
  const json policies = get_json("/api/policies");
  json semantic;
  for (const json& p : policies) {
    if (p["id"] == "tiny-semantic") semantic = p;
  }
  ASSERT_TRUE(semantic.is_object()) << policies.dump();
  EXPECT_EQ(semantic["scene"], "semantic_generalization");
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"scene", "drawer"}, {"task", "open_drawer"}, {"seed", 39}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 39 && s["mode"] == "idle"; });
  expect_error(*ws,
               {{"type", "start"}, {"driver", "policy"}, {"policy", "tiny-semantic"},
                {"conditioning", "goal"}},
               "policy 'tiny-semantic' was trained on scene 'semantic_generalization', and the "
               "station is on scene 'drawer': reset to scene 'semantic_generalization' first");

  // two foods on the plate, from a start where neither is: a goal no demonstration ends in
  ws->send_json({{"type", "reset"},
                 {"scene", "semantic_generalization"},
                 {"task", "food_on_plate"},
                 {"seed", 40}});
  wait_status(*ws, [](const json& s) {
    return s["scene"] == "semantic_generalization" && s["seed"] == 40 && s["mode"] == "idle";
  });
  ws->send_json({{"type", "start"},
                 {"driver", "policy"},
                 {"policy", "tiny-semantic"},
                 {"conditioning", "goal"},
                 {"goal_task", "food_on_plate"}});
  // a few replannings (every 5 steps) are enough to see; the goal states are computed first
  const Watched w = watch_episode(*ws, 12, seconds(30));
  json last_plan;
  for (const json& status : w.policy_statuses) {
    if (status["episode"]["policy"]["inference_ms"].is_null()) continue;  // before the first step
    last_plan = status["episode"]["policy"]["plan"];
    ASSERT_TRUE(last_plan.is_object()) << status.dump();
  }
  const json& ended = w.ended;
  const json& recorded = w.recorded;
  ASSERT_TRUE(recorded.is_object()) << "the goal episode was not recorded; ended: " << ended.dump()
                                     << "; last plan: " << last_plan.dump();
  EXPECT_EQ(last_plan["kind"], "waypoints");
  EXPECT_EQ(last_plan["instruction"], "");
  ASSERT_FALSE(last_plan["stages"].empty());
  EXPECT_EQ(last_plan["stages"].back(), json::array({"the goal"}));
  const json& events = last_plan["events"];
  ASSERT_GE(events.size(), 1u) << last_plan.dump();
  EXPECT_EQ(events[0]["reason"], "start");
  EXPECT_EQ(events[0]["step"], 0);
  EXPECT_EQ(events[0]["left"], "");
  for (const json& e : events) {
    const std::string text = e["text"];
    EXPECT_TRUE(text == "the goal" || text.find(" where the goal has it") != std::string::npos ||
                text.rfind("the end of: ", 0) == 0)
        << text;
  }
  // the file and the API keep the plan as it ended
  const std::string id = recorded["id"];
  const sim::EpisodeSummary summary = sim::read_episode_summary(*dir_ / "recordings" / (id + ".h5"));
  ASSERT_FALSE(summary.plan.empty());
  EXPECT_EQ(json::parse(summary.plan)["events"], ended["policy"]["plan"]["events"]);
  EXPECT_EQ(get_json("/api/episodes/" + id)["plan"]["kind"], "waypoints");
  ws->send_json({{"type", "reset"}, {"scene", "drawer"}, {"task", "open_drawer"}, {"seed", 42}});
  wait_status(*ws, [](const json& s) { return s["scene"] == "drawer" && s["mode"] == "idle"; });
  ws->send_json({{"type", "release_control"}});
}

}  // namespace
}  // namespace tra::station
