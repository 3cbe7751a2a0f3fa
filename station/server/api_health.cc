// GET /api/health: the station's own account of itself (docs/api.md), with what the transport
// counts (viewers, connections) and the token and listening warnings.

#include "server/resources.h"

namespace tra::station {

namespace http = boost::beast::http;
using nlohmann::json;

Response health_response(ApiContext& api, const Request& request) {
  require_get(request);
  json health = api.services.describe();
  health["ok"] = true;
  health["viewers"] = api.viewers.load();
  health["connections"] = api.connections.open();
  health["token_required"] = !api.options.token.empty();
  health["warnings"] = json::array();
  if (api.options.open_off_loopback) {
    health["warnings"].push_back("listening on " + api.options.host +
                                 " without a token (--no-token): anyone who can reach the port "
                                 "may control the arm");
  }
  health["recordings"] = api.services.index.dir().string();
  return json_response(request, http::status::ok, health);
}

}  // namespace tra::station
