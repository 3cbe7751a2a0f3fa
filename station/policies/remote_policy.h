#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "policies/driving_policy.h"
#include "policies/remote_protocol.h"
#include "sim/render/image.h"
#include "sim/render/renderer.h"

namespace tra::station {

/// Where and how to reach a policy served elsewhere (docs/api.md, "Remote policies"):
///   openvla  POST BASE/act with the observation and the instruction, the 7-D action back
///            (OpenVLA's deploy.py), language only;
///   octo     POST BASE/reset with the instruction or the goal when an episode starts, then
///            POST BASE/query with each observation, the action back;
///   openpi   a WebSocket to ws://HOST:PORT/BASE, msgpack observations carrying the prompt or
///            the goal, the action (chunk) back (openpi's WebsocketPolicyServer; openpi_policy.h).
struct RemotePolicyOptions {
  std::string protocol;  ///< "openvla", "octo" or "openpi"
  std::string host;
  std::uint16_t port = 80;
  std::string base;      ///< a path prefix of the endpoints, "" or e.g. "/v1"
  std::string name;      ///< its id in the station; "HOST-PORT" by default
  std::chrono::milliseconds timeout{10000};  ///< per request
  int retries = 2;       ///< tries after the first when a request fails or times out
  int image_size = 128;  ///< side of the over_shoulder frame it is sent
  /// Sent as `Authorization: Bearer TOKEN` when not empty (a `policy-serve --token-file`).
  std::string token;
};

/// Parses `PROTOCOL:http://HOST[:PORT][/BASE][,name=N][,timeout=SECONDS][,retries=R][,image=SIDE]
/// [,token-file=PATH]` (station serve --remote-policy; the token is the file's first line), the
/// URL `ws://...` for openpi. Throws std::invalid_argument naming what is wrong.
RemotePolicyOptions parse_remote_policy(const std::string& spec);

/// A policy served elsewhere. Every request has the options' time-out (connecting included) and
/// retries, and interrupt() ends one in flight within about 20 ms; a server that does not
/// answer, answers an HTTP error or something that is not a 7-D action of finite numbers is a
/// std::runtime_error naming the server and what it did, which ends the episode. An action's
/// motion is clipped to the world's limits; a gripper command outside [0, 1] is such an error.
/// Its driver name is "remote:<name>". For "openpi", openpi_policy() (openpi_policy.h).
std::unique_ptr<DrivingPolicy> remote_policy(const RemotePolicyOptions& options,
                                             const sim::RendererOptions& renderer = {});

/// Whether the server keeps one conditioning per client session (a "session" in each request's
/// body; `station policy-serve` does, and says "sessions": true in GET BASE/info): false when it
/// answers /info without saying so, or answers it with an error; nullopt when it cannot be
/// reached. Clients that share a server without sessions condition each other's episodes. An
/// openpi server is not asked: true, since each of its observations carries its conditioning.
std::optional<bool> keeps_sessions(const RemotePolicyOptions& options);

}  // namespace tra::station
