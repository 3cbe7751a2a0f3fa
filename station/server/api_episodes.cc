// The episode store's resources: GET /api/episodes (the filtered list), one episode with its
// frames, goal image and video, POST of a human score, and GET /api/stats.

#include "server/resources.h"

#include <charconv>
#include <system_error>

#include "base/utf8.h"
#include "live/jpeg.h"
#include "sim/base/error.h"
#include "sim/episodes/episode_file.h"
#include "sim/episodes/episode_start_json.h"
#include "sim/physics/world.h"
#include "sim/tasks/progress_json.h"

namespace tra::station {

namespace http = boost::beast::http;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// What a policy episode was conditioned on: as recorded, or for a file recorded before episodes
// stored it, inferred from its goal image (a policy episode has one exactly when it was
// goal-conditioned). Null for teleop and expert episodes.
json conditioning_json(const sim::EpisodeSummary& s) {
  if (!s.conditioning.empty()) return s.conditioning;
  if (s.driver.rfind("policy:", 0) != 0) return nullptr;
  return s.has_goal_image ? "goal" : "language";
}

json summary_json(const sim::EpisodeSummary& s) {
  return {{"id", s.id},
          {"scene", s.scene},
          {"task", s.task},
          {"instruction", s.instruction},
          {"driver", s.driver},
          {"checkpoint", s.checkpoint},
          {"conditioning", conditioning_json(s)},
          {"kind", s.kind},
          {"suite_run", s.suite_run.empty() ? json(nullptr) : json(s.suite_run)},
          {"seed", s.seed},
          {"started_at", s.started_at},
          {"wall_s", s.wall_s},
          {"steps", s.steps},
          {"scored", s.scored},
          // an unscored episode has no automatic score, not a failed one
          {"success", s.scored ? json(s.progress.success) : json(nullptr)},
          {"partial", s.scored ? json(s.progress.partial) : json(nullptr)},
          {"sub_goals", s.progress.sub_goals},
          {"predicate_version", s.predicate_version},
          {"recorded_score", s.recorded_score
                                 ? json{{"predicate_version", s.recorded_score->predicate_version},
                                        {"success", s.recorded_score->progress.success},
                                        {"partial", s.recorded_score->progress.partial}}
                                 : json(nullptr)},
          {"error", s.error ? json(*s.error) : json(nullptr)},
          {"has_goal_image", s.has_goal_image},
          {"cameras", s.cameras},
          {"frame_width", s.frame_width},
          {"frame_height", s.frame_height},
          {"control_hz", s.control_hz},
          {"physics", s.physics},
          {"start", s.start}};
}

json human_json(const HumanScore& h) {
  return {{"episode_id", h.episode_id},
          {"label", h.label},
          {"note", h.note},
          {"scorer", h.scorer},
          {"scored_at", h.scored_at}};
}

json row_json(const EpisodeRow& row) {
  json j = summary_json(row.summary);
  j["human"] = row.human ? human_json(*row.human) : json(nullptr);
  return j;
}

}  // namespace

Response episodes_response(ApiContext& api, const Request& request, const Target& target) {
  require_get(request);
  EpisodeFilter filter;
  filter.scene = query_value(target, "scene");
  filter.task = query_value(target, "task");
  filter.driver = query_value(target, "driver");
  filter.kind = query_value(target, "kind");
  if (const auto success = query_value(target, "success")) {
    if (*success != "true" && *success != "false") {
      fail(http::status::bad_request,
           "query 'success': expected true or false, got " + quoted_text(*success));
    }
    filter.success = *success == "true";
  }
  filter.human = query_value(target, "human");  // the index names a bad label
  filter.suite_run = query_value(target, "suite_run");
  filter.physics = query_value(target, "physics");
  if (filter.physics && !sim::physics_named(*filter.physics)) {
    fail(http::status::bad_request,
         "query 'physics': expected mujoco or bullet, got " + quoted_text(*filter.physics));
  }
  filter.instruction = query_value(target, "instruction");  // a substring, any case
  filter.limit = query_int(target, "limit", 200, 1, 1000);
  filter.offset = query_int(target, "offset", 0, 0, 1 << 30);
  json list = json::array();
  for (const EpisodeRow& row : api.services.index.list(filter)) list.push_back(row_json(row));
  return json_response(request, http::status::ok, {{"episodes", list}, {"count", list.size()}});
}

Response episode_response(ApiContext& api, const Request& request, const Target& target,
                          const std::string& peer) {
  const auto& s = target.segments;
  const std::string& id = s[2];
  if (!sim::is_valid_episode_id(id)) {
    fail(http::status::bad_request,
         "invalid episode id " + quoted_text(id) + ": ids are 1-64 characters of A-Z a-z 0-9 _ -");
  }
  const bool scoring = s.size() == 4 && s[3] == "scores";
  if (scoring) api.require_token(request, peer, "scoring");
  const auto row = api.services.index.find(id);
  if (!row) fail(http::status::not_found, "no episode '" + id + "'");
  if (scoring) {
    if (request.method() != http::verb::post)
      fail(http::status::method_not_allowed, "POST a score");
    const json body = json::parse(request.body(), nullptr, false);
    if (body.is_discarded() || !body.is_object())
      fail(http::status::bad_request, "the body must be a JSON object");
    const auto text = [&](const char* key) -> std::string {
      if (!body.contains(key) || body[key].is_null()) return "";
      if (!body[key].is_string())
        fail(http::status::bad_request, std::string("'") + key + "' must be a string");
      return body[key];
    };
    const HumanScore score = api.services.index.add_human_score(
        id, text("label"), text("note"), text("scorer").empty() ? "browser" : text("scorer"));
    return json_response(request, http::status::created, human_json(score));
  }
  require_get(request);
  if (s.size() == 3) {
    const sim::EpisodeRecord record =
        sim::read_episode_file(row->file, sim::EpisodeContent::kWithoutFrames);
    json j = row_json(*row);
    j["actions"] = record.actions;
    j["proprio"] = record.proprio;
    j["rewards"] = sim::episode_rewards(record);
    j["sub_goals_met"] = record.sub_goals_met;
    j["step_wall_s"] = record.step_wall_s;
    j["plan"] = record.summary.plan.empty() ? json(nullptr) : json::parse(record.summary.plan);
    json scores = json::array();
    for (const HumanScore& h : api.services.index.human_scores(id)) scores.push_back(human_json(h));
    j["human_scores"] = scores;
    return json_response(request, http::status::ok, j);
  }
  if (s.size() == 6 && s[3] == "frames") {
    const std::string& camera = s[4];
    std::string frame = s[5];
    if (frame.size() < 5 || frame.substr(frame.size() - 4) != ".jpg") {
      fail(http::status::not_found, "frames are .../frames/CAMERA/INDEX.jpg");
    }
    frame.resize(frame.size() - 4);
    int index = row->summary.steps;
    if (frame != "last") {
      const auto [end, error] = std::from_chars(frame.data(), frame.data() + frame.size(), index);
      if (error != std::errc() || end != frame.data() + frame.size()) {
        fail(http::status::bad_request,
             "frame index must be a number or 'last', not '" + frame + "'");
      }
    }
    try {
      return bytes_response(request, "image/jpeg",
                            encode_jpeg(sim::read_episode_frame(row->file, camera, index), 90),
                            true);
    } catch (const sim::InputError& e) {
      fail(http::status::not_found, e.what());
    }
  }
  if (s.size() == 4 && s[3] == "goal.jpg") {
    const sim::EpisodeRecord record =
        sim::read_episode_file(row->file, sim::EpisodeContent::kWithoutFrames);
    if (!record.goal_image) fail(http::status::not_found, "episode '" + id + "' has no goal image");
    return bytes_response(request, "image/jpeg", encode_jpeg(*record.goal_image, 90), true);
  }
  if (s.size() == 4 && s[3] == "video") {
    for (const char* extension : {".mp4", ".webm"}) {
      const fs::path file =
          fs::path(api.services.index.video_path(id)).replace_extension(extension);
      if (const auto body = read_file(file)) {
        return bytes_response(request, content_type_of(file), *body, true);
      }
    }
    fail(http::status::not_found, "episode '" + id + "' has no video");
  }
  fail(http::status::not_found, "no such episode resource " + quoted_text(request.target()));
}

Response stats_response(ApiContext& api, const Request& request) {
  require_get(request);
  json list = json::array();
  for (const TaskDriverStats& st : api.services.index.stats()) {
    list.push_back({{"scene", st.scene},
                    {"task", st.task},
                    {"driver", st.driver},
                    {"episodes", st.episodes},
                    {"successes", st.successes},
                    {"rate", st.episodes ? static_cast<double>(st.successes) / st.episodes : 0.0},
                    {"mean_partial", st.mean_partial},
                    {"human_scored", st.human_scored},
                    {"human_successes", st.human_successes}});
  }
  return json_response(request, http::status::ok, list);
}

}  // namespace tra::station
