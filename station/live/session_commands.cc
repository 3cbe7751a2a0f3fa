// Viewers' commands as the simulation thread reads and dispatches them: reset, teleop, start
// and stop an episode, and the demo commands.

#include "live/session_impl.h"

#include <algorithm>
#include <cctype>
#include <iterator>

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
      start(m, command.viewer);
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

void Session::Impl::start(const json& m, int viewer) {
  const std::string driver = string_or(m, "driver", "");
  if (driver.empty()) throw sim::InputError("'driver' is required (teleop, expert or policy)");
  if (driver != "teleop" && driver != "expert" && driver != "policy") {
    throw sim::InputError("unknown driver '" + driver + "' (expected teleop, expert or policy)");
  }
  const std::string instruction = string_or(m, "instruction", "");
  if (instruction.size() > 1000) throw sim::InputError("'instruction' is longer than 1000 bytes");
  if (episode) throw sim::InputError("an episode is already running; stop it first");
  if (driver == "policy") return start_policy_episode(m, instruction, viewer);
  const std::optional<StartChoice> choice = choose_start(m, instruction, std::nullopt, viewer);
  if (!choice) return;
  // the goal first: "current" is the view the operator saw, not the reset's
  std::optional<sim::Image> goal;
  if (const auto g = m.find("goal"); g != m.end() && !g->is_null()) goal = goal_image(*g);
  begin(*choice);
  start_episode(driver, instruction, std::move(goal), *choice);
}

// Settles what the episode of a start command is of. A sentence that is a task's instruction or
// paraphrase is that task; an empty one is the selected task's; any other names its task by
// "task", or runs unscored with "unscored": true, and without either the viewer is asked which
// task it is (a choose_task event) and nothing starts. A goal's task (`goal_task`) settles it
// whatever the sentence. The episode begins from a reset of its task's start at "seed" (the
// seed in use by default) unless "from" is "here".
std::optional<Session::Impl::StartChoice> Session::Impl::choose_start(
    const json& m, const std::string& instruction, std::optional<std::size_t> goal_task,
    int viewer) {
  StartChoice choice;
  const std::string from = string_or(m, "from", "reset");
  if (from != "reset" && from != "here") {
    throw sim::InputError("'from' must be reset or here, not '" + from + "'");
  }
  choice.from_here = from == "here";
  if (choice.from_here && m.contains("seed") && !m["seed"].is_null()) {
    throw sim::InputError("'seed' goes with a start from a reset, not 'from': 'here'");
  }
  choice.seed = whole_number_or(m, "seed", seed);
  const auto unscored = m.find("unscored");
  if (unscored != m.end() && !unscored->is_null() && !unscored->is_boolean()) {
    throw sim::InputError("'unscored' must be true or false");
  }
  choice.scored = !(unscored != m.end() && unscored->is_boolean() && unscored->get<bool>());
  const std::string named = string_or(m, "task", "");
  if (!named.empty() && !choice.scored) {
    throw sim::InputError("'task' and 'unscored' are two answers: give one");
  }
  if (goal_task) {
    if (!choice.scored) throw sim::InputError("a goal is its task's: it cannot run unscored");
    choice.task = *goal_task;
    return choice;
  }
  const std::optional<std::size_t> matched =
      instruction.empty() ? std::nullopt : task_of_instruction(instruction);
  if (matched && !choice.scored) {
    throw sim::InputError("\"" + instruction + "\" is the instruction of task '" +
                          tasks[*matched].id + "': it runs scored against that task");
  }
  if (!named.empty()) {
    choice.task = find_task_index(named);
  } else if (instruction.empty()) {
    choice.task = task_index;
  } else if (matched) {
    choice.task = *matched;
  } else if (!choice.scored) {
    choice.task = task_index;  // its world starts as the selected task's
  } else {
    events(viewer, json_text(json{{"type", "choose_task"},
                                  {"instruction", instruction},
                                  {"scene", world->scene().name},
                                  {"candidates", task_candidates(instruction)}}));
    return std::nullopt;
  }
  return choice;
}

// The episode's task becomes the selected one, and its world starts as the choice says.
void Session::Impl::begin(const StartChoice& choice) {
  task_index = choice.task;
  if (!choice.from_here) {
    seed = choice.seed;
    teleop_active = false;
    world->reset(seed, task().start);
    publish_snapshot();
  }
  reset_live_monitor();
}

namespace {

// the words of a sentence, lower case, letters and digits only
std::vector<std::string> words_of(const std::string& text) {
  std::vector<std::string> words;
  std::string word;
  for (const char c : text + " ") {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      word.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    } else if (!word.empty()) {
      words.push_back(std::move(word));
      word.clear();
    }
  }
  return words;
}

// the share of the two sentences' distinct words that both have (Jaccard)
double shared_words(const std::string& a, const std::string& b) {
  std::vector<std::string> x = words_of(a), y = words_of(b);
  std::sort(x.begin(), x.end());
  x.erase(std::unique(x.begin(), x.end()), x.end());
  std::sort(y.begin(), y.end());
  y.erase(std::unique(y.begin(), y.end()), y.end());
  std::vector<std::string> both, either;
  std::set_intersection(x.begin(), x.end(), y.begin(), y.end(), std::back_inserter(both));
  std::set_union(x.begin(), x.end(), y.begin(), y.end(), std::back_inserter(either));
  return either.empty() ? 0.0 : static_cast<double>(both.size()) / static_cast<double>(either.size());
}

}  // namespace

// The scene's tasks, nearest the sentence first: by the cosine of xi(sentence) and xi(the
// task's instruction) of a loaded language policy of the scene where there is one, else by
// the words they share.
json Session::Impl::task_candidates(const std::string& instruction) {
  std::vector<double> similarity(tasks.size(), 0.0);
  std::string ranked_by = "shared words";
  for (const auto& p : policies) {
    const DrivingPolicy::Description& info = p->description();
    if (!info.language || !info.alignment || (!info.scene.empty() && info.scene != world->scene().name)) {
      continue;
    }
    try {
      similarity = policy_thread.run([&] {
        const std::vector<float> said = p->instruction_representation(instruction);
        std::vector<double> out;
        for (const sim::Task& t : tasks) {
          const std::vector<float> xi = p->instruction_representation(t.instruction);
          double dot = 0.0;
          for (std::size_t i = 0; i < xi.size() && i < said.size(); ++i) dot += said[i] * xi[i];
          out.push_back(dot);
        }
        return out;
      });
      ranked_by = "policy " + info.id + "'s language representation";
      break;
    } catch (const std::exception&) {
      similarity.assign(tasks.size(), 0.0);  // the next policy, or the words
    }
  }
  if (ranked_by == "shared words") {
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      similarity[i] = shared_words(instruction, tasks[i].instruction);
    }
  }
  std::vector<std::size_t> order(tasks.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return similarity[a] > similarity[b]; });
  json out = json::array();
  for (const std::size_t i : order) {
    out.push_back({{"task", tasks[i].id},
                   {"instruction", tasks[i].instruction},
                   {"similarity", similarity[i]},
                   {"ranked_by", ranked_by}});
  }
  return out;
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
