// The scene catalogue: GET /api/scenes, /api/tasks and the goal gallery (/api/goals and its
// task goal images), from the scene and task files, read once.

#include "server/resources.h"

#include <algorithm>
#include <cctype>
#include <cstddef>
#include <string_view>
#include <utility>
#include <vector>

#include "base/utf8.h"
#include "live/jpeg.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"

namespace tra::station {

namespace http = boost::beast::http;
using nlohmann::json;

namespace {

json task_json(const sim::Task& t, const sim::World* world) {
  json sub_goals = json::array();
  if (world) {
    sim::TaskMonitor monitor(t, *world);
    for (const sim::SubGoal& g : monitor.update(*world).sub_goals)
      sub_goals.push_back(g.description);
  }
  return {{"id", t.id},
          {"scene", t.scene},
          {"set", t.set},
          {"compositional", t.compositional},
          {"instruction", t.instruction},
          {"paraphrases", t.paraphrases},
          {"step_limit", t.step_limit},
          {"sub_goals", sub_goals}};
}

bool is_scene_name(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

const json& scenes(ApiContext& api) {
  std::lock_guard lock(api.catalogue_mutex);
  if (!api.scenes_catalogue) {
    json list = json::array();
    for (const std::string& name : sim::list_scenes()) {
      const sim::Scene scene = sim::load_scene(name);
      json objects = json::array();
      for (const sim::SceneObject& o : scene.objects) objects.push_back(o.name);
      std::size_t tasks = 0;
      if (sim::scene_has_tasks(name)) tasks = sim::load_tasks(scene).size();
      list.push_back({{"name", name}, {"objects", objects}, {"tasks", tasks}});
    }
    api.scenes_catalogue = std::move(list);
  }
  return *api.scenes_catalogue;
}

const json& tasks_of(ApiContext& api, const std::string& scene_name) {
  {
    std::lock_guard lock(api.catalogue_mutex);
    if (const auto it = api.tasks_catalogue.find(scene_name); it != api.tasks_catalogue.end()) {
      return it->second;
    }
  }
  if (!is_scene_name(scene_name))
    fail(http::status::bad_request, "invalid scene name " + quoted_text(scene_name));
  const auto names = sim::list_scenes();
  if (std::find(names.begin(), names.end(), scene_name) == names.end()) {
    fail(http::status::not_found, "no scene '" + scene_name + "'");
  }
  sim::Scene scene = sim::load_scene(scene_name);
  const std::vector<sim::Task> tasks =
      sim::scene_has_tasks(scene_name) ? sim::load_tasks(scene) : std::vector<sim::Task>{};
  // the sub-goal descriptions come from a monitor, which needs a world
  sim::World world(std::move(scene));
  world.reset(0);
  json list = json::array();
  for (const sim::Task& t : tasks) list.push_back(task_json(t, &world));
  std::lock_guard lock(api.catalogue_mutex);
  return api.tasks_catalogue[scene_name] = std::move(list);
}

}  // namespace

Response scenes_response(ApiContext& api, const Request& request) {
  require_get(request);
  return json_response(request, http::status::ok, scenes(api));
}

Response tasks_response(ApiContext& api, const Request& request, const Target& target) {
  require_get(request);
  if (const auto scene = query_value(target, "scene")) {
    return json_response(request, http::status::ok, tasks_of(api, *scene));
  }
  json all = json::array();
  for (const json& scene : scenes(api)) {
    for (const json& t : tasks_of(api, scene["name"])) all.push_back(t);
  }
  return json_response(request, http::status::ok, all);
}

Response goals_response(ApiContext& api, const Request& request, const Target& target) {
  require_get(request);
  const auto scene = query_value(target, "scene");
  if (!scene) fail(http::status::bad_request, "query 'scene' is required");
  json gallery = json::array();
  for (const json& t : tasks_of(api, *scene)) {
    gallery.push_back(
        {{"id", "task:" + t["id"].get<std::string>()},
         {"source", "task"},
         {"scene", *scene},
         {"task", t["id"]},
         {"instruction", t["instruction"]},
         {"url", "/api/goals/" + *scene + "/" + t["id"].get<std::string>() + ".jpg"}});
  }
  EpisodeFilter filter;
  filter.scene = *scene;
  filter.limit = 100;
  for (const EpisodeRow& row : api.services.index.list(filter)) {
    gallery.push_back(
        {{"id", "episode:" + row.summary.id},
         {"source", "episode"},
         {"scene", row.summary.scene},
         {"task", row.summary.task},
         {"instruction", row.summary.instruction},
         {"url", "/api/episodes/" + row.summary.id + "/frames/over_shoulder/last.jpg"}});
  }
  return json_response(request, http::status::ok, gallery);
}

Response goal_image_response(ApiContext& api, const Request& request, const Target& target) {
  const auto& s = target.segments;
  require_get(request);
  const std::string& scene = s[2];
  std::string task = s[3];
  if (task.size() < 5 || task.substr(task.size() - 4) != ".jpg") {
    fail(http::status::not_found, "goal images are /api/goals/SCENE/TASK.jpg");
  }
  task.resize(task.size() - 4);
  if (!is_scene_name(scene) || !is_scene_name(task))
    fail(http::status::bad_request, "invalid scene or task name");
  const auto& tasks = tasks_of(api, scene);  // 404 for an unknown scene
  if (std::none_of(tasks.begin(), tasks.end(), [&](const json& t) { return t["id"] == task; })) {
    fail(http::status::not_found, "scene '" + scene + "' has no task '" + task + "'");
  }
  return bytes_response(request, "image/jpeg",
                        encode_jpeg(api.services.goals.goal_image(scene, task, 256, 256), 90),
                        true);
}

}  // namespace tra::station
