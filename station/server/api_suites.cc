// GET /api/suites: the `station eval` runs in the store, each run's table and its chart.

#include "server/resources.h"

#include <algorithm>
#include <system_error>

#include "base/utf8.h"
#include "eval/runner.h"
#include "sim/episodes/episode_file.h"

namespace tra::station {

namespace http = boost::beast::http;
namespace fs = std::filesystem;
using nlohmann::json;

// /api/suites: the store's `station eval` runs, newest first, from the tables eval keeps in it;
// /api/suites/RUN: one run's table with every outcome; /api/suites/RUN/chart.svg: its chart
Response suites_response(ApiContext& api, const Request& request, const Target& target) {
  require_get(request);
  const auto& s = target.segments;
  const fs::path store = api.services.index.dir();
  if (s.size() == 2) {
    api.services.index.reconcile();  // a run may have recorded into the store since it was opened
    json runs = json::array();
    std::error_code error;
    for (const auto& entry : fs::directory_iterator(store / "suites", error)) {
      if (entry.path().extension() != ".json") continue;
      const std::string id = entry.path().stem().string();
      const auto text = read_file(entry.path());
      const json t = text ? json::parse(*text, nullptr, false) : json();
      if (!t.is_object() || !t.contains("request") || !t["request"].is_object()) {
        runs.push_back(
            {{"run_id", id},
             {"error", "'" + entry.path().string() + "' is not a table of station eval"}});
        continue;
      }
      const json& r = t["request"];
      runs.push_back({{"run_id", id},
                      {"suite", r.value("suite", json::array())},
                      {"first_seed", r.value("first_seed", 0)},
                      {"seeds", r.value("seeds", 0)},
                      {"instructions", r.value("instructions", "")},
                      {"conditionings", t.value("conditionings", json::array())},
                      {"methods", t.value("methods", json::array())},
                      {"checkpoints", t.value("checkpoints", json::array())},
                      {"episodes", t.value("episodes", 0)}});
    }
    std::sort(runs.begin(), runs.end(), [](const json& a, const json& b) {
      return a["run_id"].get<std::string>() > b["run_id"].get<std::string>();
    });
    return json_response(request, http::status::ok, {{"runs", runs}});
  }
  const std::string& id = s[2];
  if (!sim::is_valid_episode_id(id)) {
    fail(http::status::bad_request,
         "invalid run id " + quoted_text(id) + ": ids are 1-64 characters of A-Z a-z 0-9 _ -");
  }
  const fs::path table = eval::suite_table_path(store, id);
  if (s.size() == 4 && s[3] == "chart.svg") {
    const auto svg = read_file(fs::path(table).replace_extension(".svg"));
    if (!svg) fail(http::status::not_found, "no chart of run '" + id + "'");
    return bytes_response(request, "image/svg+xml", *svg, false);
  }
  if (s.size() != 3) fail(http::status::not_found, "suites are /api/suites/RUN[/chart.svg]");
  const auto text = read_file(table);
  if (!text)
    fail(http::status::not_found, "no run '" + id + "' in the store '" + store.string() + "'");
  json t = json::parse(*text, nullptr, false);
  if (t.is_discarded())
    fail(http::status::internal_server_error, "'" + table.string() + "' is not JSON");
  t["run_id"] = id;
  return json_response(request, http::status::ok, t);
}

}  // namespace tra::station
