#pragma once
// Private to station/server: the REST resources (api_*.cc) and the static files
// (static_files.cc) that the transport (server.cc) dispatches a request to, and what they need
// from the server.

#include <atomic>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "net/connection_limits.h"
#include "net/http_target.h"
#include "net/request_guard.h"
#include "server/server.h"

namespace tra::station {

using Request = HttpRequest;
using Response = boost::beast::http::response<boost::beast::http::string_body>;

/// What the resources read of the server: references into Server::Impl, which owns one of these
/// beside them, and the scene catalogue the resources keep. API requests run on the server's
/// worker threads, two at a time.
struct ApiContext {
  const ServerOptions& options;
  ServerServices& services;
  TokenGate& token_gate;
  const ConnectionCounts& connections;
  /// WebSocket viewers connected now.
  const std::atomic<int>& viewers;
  // the scenes and their tasks, read on first use (api_scenes_tasks.cc); `{}`, since the server
  // names only the references above
  std::mutex catalogue_mutex{};
  std::optional<nlohmann::json> scenes_catalogue{};
  std::map<std::string, nlohmann::json> tasks_catalogue{};

  /// Throws HttpError 403 (no or a wrong token) or 429 (too many wrong ones from `peer`) unless
  /// the request carries the token as `Authorization: Bearer TOKEN`; `what` names what needs it.
  void require_token(const Request& request, const std::string& peer, const std::string& what);
};

// server.cc: the answers the transport and the resources share

/// A JSON response (no-store) in the request's HTTP version and keep-alive.
Response json_response(const Request& request, boost::beast::http::status status,
                       const nlohmann::json& body);
/// Throws HttpError 405 unless the request is a GET.
void require_get(const Request& request);

// static_files.cc: the web UI's files, and the bytes of files a resource serves

/// A 200 with the body, or for a GET with a Range header the 206 of the span it asks for (how a
/// browser's <video> seeks) or a 416 naming the size; cached for an hour when `cacheable`.
Response bytes_response(const Request& request, const std::string& content_type, std::string body,
                        bool cacheable);
/// The Content-Type of a file, from its extension (application/octet-stream when unknown).
std::string content_type_of(const std::filesystem::path& path);
/// The file's bytes; nullopt when it cannot be opened.
std::optional<std::string> read_file(const std::filesystem::path& path);
/// The web UI's file that `target` (outside /api) names, from `web_dir`: GET and HEAD only;
/// throws HttpError 405 for another method, 404 for a file that is not there.
Response static_file_response(const Request& request, const Target& target,
                              const std::filesystem::path& web_dir);

// The resources, as server.cc's Server::Impl::handle_api routes docs/api.md's REST endpoints to
// them. Each throws HttpError (its status and message) for a request it refuses.

// api_health.cc: GET /api/health
Response health_response(ApiContext& api, const Request& request);

// api_scenes_tasks.cc: GET /api/scenes, /api/tasks[?scene=S], /api/goals?scene=S and
// /api/goals/SCENE/TASK.jpg
Response scenes_response(ApiContext& api, const Request& request);
Response tasks_response(ApiContext& api, const Request& request, const Target& target);
Response goals_response(ApiContext& api, const Request& request, const Target& target);
Response goal_image_response(ApiContext& api, const Request& request, const Target& target);

// api_suites.cc: GET /api/suites, /api/suites/RUN and /api/suites/RUN/chart.svg
Response suites_response(ApiContext& api, const Request& request, const Target& target);

// api_episodes.cc: GET /api/episodes, /api/episodes/ID and its frames, goal image and video,
// POST /api/episodes/ID/scores (with the token), and GET /api/stats
Response episodes_response(ApiContext& api, const Request& request, const Target& target);
Response episode_response(ApiContext& api, const Request& request, const Target& target,
                          const std::string& peer);
Response stats_response(ApiContext& api, const Request& request);

// api_policies.cc: GET /api/policies and /api/policies/ID/metrics
Response policies_response(ApiContext& api, const Request& request);
Response policy_metrics_response(ApiContext& api, const Request& request, const Target& target);

// api_evaluation.cc: /api/jobs (the evaluation queue), /api/arena and /api/leaderboard
Response jobs_response(ApiContext& api, const Request& request, const Target& target, const std::string& peer);
Response arena_response(ApiContext& api, const Request& request, const Target& target, const std::string& peer);
Response leaderboard_response(ApiContext& api, const Request& request, const Target& target);
Response policy_test_response(ApiContext& api, const Request& request, const std::string& peer);

}  // namespace tra::station
