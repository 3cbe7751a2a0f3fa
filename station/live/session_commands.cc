// Viewers' commands as the simulation thread reads and dispatches them: reset, teleop, start
// and stop an episode, and the demo commands.

#include "live/session_impl.h"

#include <algorithm>

#include "base/utf8.h"
#include "live/goal_gallery.h"
#include "live/ws_command.h"
#include "sim/base/error.h"
#include "sim/scene/scene.h"

namespace tra::station {

namespace {

using nlohmann::json;
using session_detail::error_event;

}  // namespace

void Session::Impl::handle(SessionCommand& command) {
  const json& m = command.message;
  const std::string type = m.value("type", "");
  try {
    if (type == "reset") {
      reset(m);
    } else if (type == "teleop") {
      teleop(m);
    } else if (type == "start") {
      start(m);
    } else if (type == "stop") {
      if (!episode) throw sim::InputError("no episode is running");
      end_episode("stopped");
    } else if (type == "save_demo" || type == "discard_demo" || type == "rerecord_demo") {
      demo_command(type);
    } else {
      throw sim::InputError("unknown command '" + type + "'");
    }
  } catch (const std::exception& e) {
    events(command.viewer, error_event(e.what(), type));
  }
}

void Session::Impl::reset(const json& m) {
  const std::string scene = string_or(m, "scene", world->scene().name);
  const std::string task_id = string_or(m, "task", scene == world->scene().name ? task().id : "");
  const std::uint64_t next_seed = whole_number_or(m, "seed", seed + 1);
  // validate everything before anything changes
  std::optional<std::size_t> next_task;
  if (scene == world->scene().name && !task_id.empty()) next_task = find_task_index(task_id);
  // a client names one of the station's scenes, never a manifest path of its choosing
  if (scene != world->scene().name) require_listed_scene(scene);
  if (episode) end_episode(episode->driver_kind == "teleop" ? "discarded" : "stopped");
  if (scene != world->scene().name) {
    load_scene(scene);
    if (!task_id.empty()) next_task = find_task_index(task_id);
  }
  if (next_task) task_index = *next_task;
  seed = next_seed;
  teleop_active = false;
  world->reset(seed, task().start);
  reset_live_monitor();
  publish_snapshot();
  send_status();
}

void Session::Impl::require_listed_scene(const std::string& name) {
  const std::vector<std::string> names = sim::list_scenes();
  if (std::find(names.begin(), names.end(), name) != names.end()) return;
  std::string known;
  for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
  throw sim::InputError("no scene " + quoted_text(name) + " (scenes: " + known + ")");
}

std::size_t Session::Impl::find_task_index(const std::string& id) const {
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    if (tasks[i].id == id) return i;
  }
  std::string known;
  for (const sim::Task& t : tasks) known += (known.empty() ? "" : ", ") + t.id;
  throw sim::InputError("scene '" + world->scene().name + "' has no task '" + id +
                        "' (tasks: " + known + ")");
}

void Session::Impl::teleop(const json& m) {
  if (episode && episode->driven()) {
    throw sim::InputError("the " + episode->driver_kind +
                          " is driving; stop its episode before teleoperating");
  }
  const sim::ActionLimits& limits = world->options().action_limits;
  const TeleopCommand command =
      parse_teleop(m, limits.max_translation_m, limits.max_rotation_rad, teleop_seq + 1);
  const sim::Action& a = command.action;
  teleop_seq = command.seq;
  const bool still = std::all_of(a.begin(), a.begin() + 6, [](double v) { return v == 0.0; });
  teleop_action = a;
  // a zero delta with the gripper where it is means "stop now", not "hold for a while"
  teleop_active = !(still && a[6] == gripper_command);
  teleop_time = Clock::now();
  if (!teleop_active) applied_seq = teleop_seq;
}

void Session::Impl::start(const json& m) {
  const std::string driver = string_or(m, "driver", "");
  if (driver.empty()) throw sim::InputError("'driver' is required (teleop, expert or policy)");
  const std::string instruction = string_or(m, "instruction", "");
  if (instruction.size() > 1000) throw sim::InputError("'instruction' is longer than 1000 bytes");
  if (driver == "policy") return start_policy_episode(m, instruction);
  std::optional<sim::Image> goal;
  if (const auto g = m.find("goal"); g != m.end() && !g->is_null()) goal = goal_image(*g);
  start_episode(driver, instruction, std::move(goal));
}

sim::Image Session::Impl::goal_image(const json& goal) {
  if (!goal.is_object()) throw sim::InputError("'goal' must be an object with 'source'");
  const std::string source = string_or(goal, "source", "");
  const std::string id = string_or(goal, "id", "");
  if (source == "current") return render_observation("over_shoulder");
  if (source == "task") {
    const std::string task_id = id.rfind("task:", 0) == 0 ? id.substr(5) : id;
    find_task_index(task_id);
    return goals.goal_image(world->scene().name, task_id, options.record_width,
                            options.record_height);
  }
  if (source == "episode") {
    const std::string episode_id = id.rfind("episode:", 0) == 0 ? id.substr(8) : id;
    const auto row = index.find(episode_id);
    if (!row) throw sim::InputError("goal: no recorded episode '" + episode_id + "'");
    return sim::read_episode_frame(row->file, "over_shoulder", row->summary.steps);
  }
  throw sim::InputError("goal 'source' must be task, episode or current, not '" + source + "'");
}

}  // namespace tra::station
