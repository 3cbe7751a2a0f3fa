#include "dds/bridge.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "sim/physics/world.h"

#include "dds/messages.h"

namespace tra::station::dds {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// sensor_msgs/JointState names the arm's joints as the MJCF does (ROBOT.md), fingers last
constexpr std::array<const char*, 8> kJointNames = {"waist",       "shoulder",     "elbow",
                                                    "forearm_roll", "wrist_angle", "wrist_rotate",
                                                    "left_finger",  "right_finger"};


std_msgs_msg_dds__Header_ header(const char* frame_id) {
  return {stamp_now(), const_cast<char*>(frame_id)};
}

// DDS's C structs hold plain pointers; these point into strings the caller keeps alive
char* c_text(const std::string& s) { return const_cast<char*>(s.c_str()); }

std::string text_or_empty(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

Clock::duration period_of(double hz) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
}

}  // namespace

struct Bridge::Impl {
  BridgeOptions options;
  BridgeLinks links;
  Participant participant;
  Writer<JointState> joint_states;
  Writer<PoseStamped> ee_pose;
  std::array<Writer<Image>, 2> cameras;
  Writer<EpisodeEvent> events;
  // best effort: a reader of that kind matches reliable and best-effort publishers alike
  Reader<Twist> cmd_vel;
  Reader<Float64> gripper_command;

  mutable std::mutex mutex;
  std::condition_variable wake;
  std::optional<StateSnapshot> pending;
  std::deque<std::shared_ptr<const std::string>> inbox;
  BridgeCounters counts;
  bool stopping = false;

  // bridge-thread state
  std::shared_ptr<const mjModel> model;
  sim::DataPtr data;
  std::unique_ptr<sim::Renderer> renderer;
  bool renderer_failed = false;
  std::vector<std::string> joint_names;
  std::vector<int> joint_qpos;
  int ee_site = -1;
  double measured_gripper = 1.0;
  Clock::time_point next_state{}, next_image{}, next_command{}, last_command{}, last_refusal_log{};
  Clock::time_point next_reader_count{};
  bool holding = false;
  std::optional<double> gripper;
  std::optional<Twist> newest_twist;
  bool gripper_changed = false;
  std::array<sim::Image, 2> frames;  // the cameras' last renders
  bool frames_stale = true;

  std::thread thread;  // last: it starts once everything above exists

  Impl(BridgeOptions o, BridgeLinks l)
      : options(std::move(o)),
        links(std::move(l)),
        participant(options.domain),
        joint_states(participant, kJointStatesTopic),
        ee_pose(participant, kEePoseTopic),
        cameras{Writer<Image>(participant, kOverShoulderImageTopic, {Reliability::kReliable, 2}),
                Writer<Image>(participant, kWristImageTopic, {Reliability::kReliable, 2})},
        events(participant, kEpisodeEventsTopic),
        cmd_vel(participant, kCmdVelTopic, {Reliability::kBestEffort, 10}),
        gripper_command(participant, kGripperCommandTopic, {Reliability::kBestEffort, 10}),
        thread([this] { run(); }) {}

  void run() {
    for (;;) {
      std::optional<StateSnapshot> snapshot;
      std::deque<std::shared_ptr<const std::string>> texts;
      {
        std::unique_lock lock(mutex);
        wake.wait_for(lock, std::chrono::milliseconds(10),
                      [&] { return stopping || pending.has_value() || !inbox.empty(); });
        if (stopping) return;
        snapshot.swap(pending);
        texts.swap(inbox);
      }
      try {
        if (snapshot) take_snapshot(*snapshot);
        for (const auto& text : texts) handle_text(*text);
        forward_commands();
        publish_due();
        count_readers();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "station: dds: %s\n", e.what());
      }
    }
  }

  void count(long long BridgeCounters::*counter) {
    std::lock_guard lock(mutex);
    ++(counts.*counter);
  }

  // --- the station to DDS -----------------------------------------------------------------

  void adopt(const std::shared_ptr<const mjModel>& next) {
    renderer.reset();
    data.reset(mj_makeData(next.get()));
    model = next;
    joint_names.clear();
    joint_qpos.clear();
    for (const char* name : kJointNames) {
      const int id = mj_name2id(next.get(), mjOBJ_JOINT, name);
      if (id < 0) continue;
      joint_names.emplace_back(name);
      joint_qpos.push_back(next->jnt_qposadr[id]);
    }
    ee_site = mj_name2id(next.get(), mjOBJ_SITE, "ee");
    if (!renderer_failed) {
      try {
        sim::RendererOptions sized = options.renderer;
        sized.fit_image(options.image_width, options.image_height);
        renderer = std::make_unique<sim::Renderer>(next.get(), sized);
      } catch (const std::exception& e) {
        renderer_failed = true;  // said once; joint states and events go on without images
        std::fprintf(stderr, "station: dds: no camera images: %s\n", e.what());
      }
    }
  }

  void take_snapshot(const StateSnapshot& snapshot) {
    if (snapshot.model != model) adopt(snapshot.model);
    load_snapshot(snapshot, data.get());
    measured_gripper = snapshot.gripper;
    frames_stale = true;
  }

  // at fixed rates from the newest state, whether the world moves or waits for a command, as a
  // ROS joint_state_publisher does; a camera is rendered again only when the world has moved
  void publish_due() {
    if (!model) return;
    const auto now = Clock::now();
    if (now >= next_state) {
      next_state = std::max(next_state + period_of(options.state_hz), now);
      publish_joints_and_pose();
    }
    if (!renderer || now < next_image) return;
    next_image = std::max(next_image + period_of(options.image_hz), now);
    for (std::size_t slot = 0; slot < kLiveCameras.size(); ++slot) {
      sim::Image& frame = frames[slot];
      if (frames_stale) {
        renderer->render_into(data.get(), kLiveCameras[slot], options.image_width, options.image_height, frame);
      }
      Image message{};
      message.header = header(kLiveCameras[slot]);
      message.height = static_cast<std::uint32_t>(frame.height);
      message.width = static_cast<std::uint32_t>(frame.width);
      message.encoding = const_cast<char*>("rgb8");
      message.step = static_cast<std::uint32_t>(3 * frame.width);
      message.data._buffer = frame.rgb.data();
      message.data._length = message.data._maximum = static_cast<std::uint32_t>(frame.rgb.size());
      cameras[slot].write(message);
      count(&BridgeCounters::images);
    }
    frames_stale = false;
  }

  void publish_joints_and_pose() {
    std::vector<char*> names;
    std::vector<double> positions;
    for (std::size_t i = 0; i < joint_names.size(); ++i) {
      names.push_back(c_text(joint_names[i]));
      positions.push_back(data->qpos[joint_qpos[i]]);
    }
    JointState joints{};
    joints.header = header("");
    joints.name._buffer = names.data();
    joints.name._length = joints.name._maximum = static_cast<std::uint32_t>(names.size());
    joints.position._buffer = positions.data();
    joints.position._length = joints.position._maximum = static_cast<std::uint32_t>(positions.size());
    joint_states.write(joints);
    count(&BridgeCounters::joint_states);

    if (ee_site < 0) return;
    PoseStamped pose{};
    pose.header = header("world");
    const mjtNum* p = data->site_xpos + 3 * ee_site;
    mjtNum q[4];  // MuJoCo's order: w, x, y, z
    mju_mat2Quat(q, data->site_xmat + 9 * ee_site);
    pose.pose.position = {p[0], p[1], p[2]};
    pose.pose.orientation = {q[1], q[2], q[3], q[0]};
    ee_pose.write(pose);
  }

  void handle_text(const std::string& text) {
    const json event = json::parse(text, nullptr, false);
    if (!event.is_object()) return;
    const std::string type = text_or_empty(event, "type");
    if (type == "control") {
      holding = event.value("you", false);
    } else if (type == "error") {
      count(&BridgeCounters::refused);
      log_refusal(text_or_empty(event, "message"));
    } else if (type == "episode_started" || type == "episode_ended" || type == "recorded") {
      publish_event(type, event, text);
    }
  }

  void publish_event(const std::string& type, const json& event, const std::string& text) {
    const std::string id = text_or_empty(event, "id"), task = text_or_empty(event, "task"),
                      driver = text_or_empty(event, "driver"), reason = text_or_empty(event, "reason");
    EpisodeEvent message{};
    message.header = header("");
    message.type = c_text(type);
    message.episode_id = c_text(id);
    message.task = c_text(task);
    message.driver = c_text(driver);
    message.reason = c_text(reason);
    const auto success = event.find("success");
    message.success = success != event.end() && success->is_boolean() && success->get<bool>();
    const auto partial = event.find("partial");
    message.partial = partial != event.end() && partial->is_number() ? partial->get<double>() : 0.0;
    message.json = c_text(text);
    events.write(message);
    count(&BridgeCounters::events);
  }

  void count_readers() {
    const auto now = Clock::now();
    if (now < next_reader_count) return;
    next_reader_count = now + std::chrono::milliseconds(100);
    const int joints = joint_states.matched();
    const int images = cameras[0].matched() + cameras[1].matched();
    const int listeners = events.matched();
    std::lock_guard lock(mutex);
    counts.joint_state_readers = joints;
    counts.image_readers = images;
    counts.event_readers = listeners;
  }

  // --- DDS to the station -----------------------------------------------------------------

  void log_refusal(const std::string& why) {
    const auto now = Clock::now();
    if (now - last_refusal_log < std::chrono::seconds(2)) return;  // a 50 Hz publisher would flood the log
    last_refusal_log = now;
    std::fprintf(stderr, "station: dds: a command was refused: %s\n", why.c_str());
  }

  void forward_commands() {
    gripper_command.take([&](const Float64& g) {
      if (std::isfinite(g.data) && g.data >= 0.0 && g.data <= 1.0) {
        gripper = g.data;
        gripper_changed = true;
      } else {
        count(&BridgeCounters::refused);
        log_refusal(std::string(kGripperCommandTopic) + ": data must be in [0, 1] (0 closed, 1 open)");
      }
    });
    cmd_vel.take([&](const Twist& t) {
      const std::array<double, 6> v = {t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z};
      if (std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) {
        newest_twist = t;
      } else {
        count(&BridgeCounters::refused);
        log_refusal(std::string(kCmdVelTopic) + ": every component must be a finite number");
      }
    });
    const auto now = Clock::now();
    // the session steps at the control rate; commands faster than 20 Hz would only queue
    if ((newest_twist || gripper_changed) && now >= next_command) {
      next_command = now + std::chrono::milliseconds(50);
      send_teleop(newest_twist.value_or(Twist{}));
      newest_twist.reset();
      gripper_changed = false;
      last_command = now;
    }
    const bool publishers = cmd_vel.matched() + gripper_command.matched() > 0;
    if (holding && (now - last_command > options.command_hold || !publishers)) {
      links.command(json{{"type", "release_control"}}.dump());
      holding = false;
    }
  }

  void send_teleop(const Twist& t) {
    const double dt = 1.0 / options.control_hz;
    const auto clamp = [](double v, double limit) { return std::clamp(v, -limit, limit); };
    const double translation = options.max_translation_m, rotation = options.max_rotation_rad;
    // without a gripper command yet, the gripper stays as it is
    const double grip = gripper.value_or(measured_gripper > 0.5 ? 1.0 : 0.0);
    const json action = {clamp(t.linear.x * dt, translation),  clamp(t.linear.y * dt, translation),
                         clamp(t.linear.z * dt, translation),  clamp(t.angular.x * dt, rotation),
                         clamp(t.angular.y * dt, rotation),    clamp(t.angular.z * dt, rotation),
                         grip};
    links.command(json{{"type", "teleop"}, {"action", action}}.dump());
    count(&BridgeCounters::commands);
  }
};

Bridge::Bridge(BridgeOptions options, BridgeLinks links)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(links))) {}

Bridge::~Bridge() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

void Bridge::observe(const StateSnapshot& snapshot) {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->pending = snapshot;
  }
  impl_->wake.notify_one();
}

void Bridge::receive(std::shared_ptr<const std::string> text) {
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->inbox.size() >= 256) impl_->inbox.pop_front();  // status at 5 Hz piles up while stalled
    impl_->inbox.push_back(std::move(text));
  }
  impl_->wake.notify_one();
}

BridgeCounters Bridge::counters() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->counts;
}

}  // namespace tra::station::dds
