#pragma once

#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

namespace tra::station {

/// The connection test of a remote policy before it is evaluated (after AutoEval's "test
/// connection"): parses `spec` (parse_remote_policy's form), conditions the server on an
/// instruction and sends it one observation of `scene` just after its reset (seed 0), which must
/// come back as a 7-D action of finite numbers within `limit` (the spec's own time-out when
/// shorter), without retries. Returns {"ok": true, "spec", "name", "protocol", "latency_ms",
/// "action"} or {"ok": false, "spec", "error"} naming what the server did; throws
/// std::invalid_argument only for a spec or scene that is not one.
nlohmann::json test_remote_policy(const std::string& spec, const std::string& scene,
                                  std::chrono::milliseconds limit = std::chrono::seconds(8));

}  // namespace tra::station
