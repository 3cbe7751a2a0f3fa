#pragma once

#include <memory>

#include "policies/driving_policy.h"
#include "policies/remote_policy.h"
#include "sim/render/renderer.h"

namespace tra::station {

/// A policy behind an openpi policy server (Physical Intelligence's WebsocketPolicyServer, or
/// `station policy-serve --protocol openpi`; docs/api.md, "openpi"), reached at
/// ws://HOST:PORT/BASE: one WebSocket per episode, opened at its first step (a new episode's
/// conditioning drops the last one), the server's metadata read first, then one msgpack
/// observation (openpi_protocol.h) per control step carrying the episode's prompt or goal, and
/// the action read back (the first row of an action chunk).
///
/// Every observation has the options' time-out, connecting included, and `retries` more tries
/// on a new connection when it cannot connect, times out, the connection closes, or the server
/// answers with an error (a text frame, then close 1011); a server that still fails, answers
/// what is not msgpack, not a map with "actions", or not a 7-D action of finite numbers with a
/// gripper in [0, 1] is a std::runtime_error naming the server and what it did, which ends the
/// episode. interrupt() ends an observation in flight within about 20 ms. A token-file's token
/// is sent as `Authorization: Api-Key TOKEN`, as openpi_client does. Its driver name is
/// "remote:<name>"; it takes language and goals. Use remote_policy(), which makes one of these
/// for the protocol "openpi".
std::unique_ptr<DrivingPolicy> openpi_policy(const RemotePolicyOptions& options,
                                             const sim::RendererOptions& renderer = {});

}  // namespace tra::station
