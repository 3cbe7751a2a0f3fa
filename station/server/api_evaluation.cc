// The evaluation queue, the arena and the leaderboard (docs/api.md, "Jobs", "Arena"):
//   GET /api/jobs, POST /api/jobs, GET /api/jobs/ID, DELETE /api/jobs/ID (cancel),
//   POST /api/jobs/ID/retry;
//   GET /api/arena, POST /api/arena, GET /api/arena/ID, POST /api/arena/ID/verdict,
//   GET /api/arena/ID/{A,B}/{video,goal.jpg};
//   GET /api/leaderboard[?scene=S][&format=markdown];
//   POST /api/policies/test (a remote policy's connection test).
// Whatever changes something needs the token.

#include <stdexcept>

#include "base/utf8.h"
#include "eval/arena.h"
#include "eval/jobs.h"
#include "policies/connection_test.h"
#include "server/resources.h"
#include "sim/episodes/episode_file.h"

namespace tra::station {
namespace {

namespace http = boost::beast::http;
using nlohmann::json;

json body_of(const Request& request) {
  const json body = json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object()) fail(http::status::bad_request, "the body must be a JSON object");
  return body;
}

void require_id(const std::string& id, const char* what) {
  if (!sim::is_valid_episode_id(id)) {
    fail(http::status::bad_request, std::string("invalid ") + what + " id " + quoted_text(id));
  }
}

// a refusal of the queue or the arena (what was wrong with the request) as 400
template <typename F>
auto checked(F&& f) {
  try {
    return f();
  } catch (const std::invalid_argument& e) {
    fail(http::status::bad_request, e.what());
  }
}

}  // namespace

Response jobs_response(ApiContext& api, const Request& request, const Target& target, const std::string& peer) {
  eval::JobQueue* jobs = api.services.jobs;
  if (!jobs) fail(http::status::not_found, "this station runs no evaluation queue");
  const auto& s = target.segments;
  if (s.size() == 2) {
    if (request.method() == http::verb::post) {
      api.require_token(request, peer, "submitting a job");
      const json body = body_of(request);
      std::string by = "browser";
      json job_request = body;
      if (body.contains("submitted_by")) {
        if (!body["submitted_by"].is_string()) fail(http::status::bad_request, "'submitted_by' must be a string");
        by = utf8_excerpt(body["submitted_by"].get<std::string>(), 200);
        job_request.erase("submitted_by");
      }
      return json_response(request, http::status::created,
                           checked([&] { return jobs->submit(job_request, api.services.station_policies, by); }));
    }
    require_get(request);
    const std::vector<json> list = jobs->list();
    return json_response(request, http::status::ok, {{"jobs", list}, {"count", list.size()}});
  }
  const std::string& id = s[2];
  require_id(id, "job");
  if (s.size() == 4 && s[3] == "retry") {
    if (request.method() != http::verb::post) fail(http::status::method_not_allowed, "POST to retry a job");
    api.require_token(request, peer, "retrying a job");
    const auto job = checked([&] { return jobs->retry(id); });
    if (!job) fail(http::status::not_found, "no job '" + id + "'");
    return json_response(request, http::status::ok, *job);
  }
  if (s.size() != 3) fail(http::status::not_found, "no API endpoint " + quoted_text(request.target()));
  if (request.method() == http::verb::delete_) {
    api.require_token(request, peer, "cancelling a job");
    const auto job = checked([&] { return jobs->cancel(id); });
    if (!job) fail(http::status::not_found, "no job '" + id + "'");
    return json_response(request, http::status::ok, *job);
  }
  require_get(request);
  const auto job = jobs->find(id);
  if (!job) fail(http::status::not_found, "no job '" + id + "'");
  return json_response(request, http::status::ok, *job);
}

Response arena_response(ApiContext& api, const Request& request, const Target& target, const std::string& peer) {
  eval::Arena* arena = api.services.arena;
  if (!arena) fail(http::status::not_found, "this station runs no arena");
  const auto& s = target.segments;
  if (s.size() == 2) {
    if (request.method() == http::verb::post) {
      api.require_token(request, peer, "starting a comparison");
      const json body = body_of(request);
      return json_response(request, http::status::created,
                           checked([&] { return arena->start(body, api.services.station_policies); }));
    }
    require_get(request);
    const std::vector<json> list = arena->list();
    return json_response(request, http::status::ok, {{"comparisons", list}, {"count", list.size()}});
  }
  const std::string& id = s[2];
  require_id(id, "comparison");
  if (s.size() == 4 && s[3] == "verdict") {
    if (request.method() != http::verb::post) fail(http::status::method_not_allowed, "POST a verdict");
    api.require_token(request, peer, "judging a comparison");
    const json body = body_of(request);
    const auto judged = checked([&] { return arena->judge(id, body); });
    if (!judged) fail(http::status::not_found, "no comparison '" + id + "'");
    return json_response(request, http::status::created, *judged);
  }
  if (s.size() == 5 && (s[3] == "A" || s[3] == "B") && (s[4] == "video" || s[4] == "goal.jpg")) {
    // the episode's own resource, under a name that does not say which policy ran it
    const auto episode = arena->episode_of(id, s[3]);
    if (!episode) fail(http::status::not_found, "comparison '" + id + "' has no episode " + s[3] + " yet");
    Target inner;
    inner.segments = {"api", "episodes", *episode, s[4]};
    try {
      return episode_response(api, request, inner, peer);
    } catch (const HttpError& e) {
      // its message names the episode, whose id names the policy
      fail(e.status, "comparison '" + id + "': episode " + s[3] + " has no " + (s[4] == "video" ? "video" : "goal image"));
    }
  }
  if (s.size() != 3) fail(http::status::not_found, "no API endpoint " + quoted_text(request.target()));
  require_get(request);
  const auto comparison = arena->find(id);
  if (!comparison) fail(http::status::not_found, "no comparison '" + id + "'");
  return json_response(request, http::status::ok, *comparison);
}

Response policy_test_response(ApiContext& api, const Request& request, const std::string& peer) {
  if (request.method() != http::verb::post) fail(http::status::method_not_allowed, "POST a remote policy's spec to test it");
  // the station connects where the spec says: only the operator may have it do that
  api.require_token(request, peer, "testing a remote policy");
  const json body = body_of(request);
  if (!body.contains("remote") || !body["remote"].is_string()) {
    fail(http::status::bad_request, "'remote': a remote policy's spec, e.g. openpi:ws://gpu:8000,name=pi0");
  }
  const std::string scene = body.value("scene", std::string("drawer"));
  return json_response(request, http::status::ok, checked([&] { return test_remote_policy(body["remote"], scene); }));
}

Response leaderboard_response(ApiContext& api, const Request& request, const Target& target) {
  require_get(request);
  eval::Arena* arena = api.services.arena;
  if (!arena) fail(http::status::not_found, "this station runs no arena");
  const std::string scene = query_value(target, "scene").value_or("");
  const json board = arena->leaderboard(scene);
  if (query_value(target, "format").value_or("json") == "markdown") {
    Response response{http::status::ok, request.version()};
    response.set(http::field::content_type, "text/markdown; charset=utf-8");
    response.set(http::field::cache_control, "no-store");
    response.keep_alive(request.keep_alive());
    response.body() = eval::leaderboard_markdown(board);
    response.prepare_payload();
    return response;
  }
  return json_response(request, http::status::ok, board);
}

}  // namespace tra::station
