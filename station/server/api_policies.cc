// GET /api/policies: the checkpoints the station loaded, and each one's training metrics.

#include "server/resources.h"

#include <algorithm>
#include <fstream>
#include <system_error>
#include <utility>

#include "base/utf8.h"

namespace tra::station {

namespace http = boost::beast::http;
namespace fs = std::filesystem;
using nlohmann::json;

Response policies_response(ApiContext& api, const Request& request) {
  require_get(request);
  json list = json::array();
  for (const PolicyListing& p : api.services.policies) {
    json entry = p.description;
    std::error_code error;
    const bool has_metrics = !p.metrics.empty() && fs::is_regular_file(p.metrics, error);
    entry["metrics"] = has_metrics ? json(p.metrics.string()) : json(nullptr);
    entry["metrics_url"] =
        has_metrics ? json("/api/policies/" + percent_encode(p.id) + "/metrics") : json(nullptr);
    list.push_back(std::move(entry));
  }
  return json_response(request, http::status::ok, list);
}

Response policy_metrics_response(ApiContext& api, const Request& request, const Target& target) {
  const auto& s = target.segments;
  require_get(request);
  const auto listing = std::find_if(api.services.policies.begin(), api.services.policies.end(),
                                    [&](const PolicyListing& p) { return p.id == s[2]; });
  if (listing == api.services.policies.end()) {
    fail(http::status::not_found, "no policy " + quoted_text(s[2]) + " is loaded");
  }
  std::ifstream in(listing->metrics);
  if (listing->metrics.empty() || !in) {
    fail(http::status::not_found, "policy " + quoted_text(s[2]) + " has no training metrics (" +
                                      listing->metrics.string() + ")");
  }
  json lines = json::array();
  for (std::string line; std::getline(in, line);) {
    // a run still training may be halfway through its last line
    json parsed = json::parse(line, nullptr, false);
    if (!parsed.is_discarded() && parsed.is_object()) lines.push_back(std::move(parsed));
  }
  return json_response(request, http::status::ok, lines);
}

}  // namespace tra::station
