#pragma once
// Physical Intelligence's openpi policy-server protocol, apart from the network (docs/api.md,
// "openpi"): msgpack messages as openpi's msgpack_numpy packs them, numpy arrays among them, and
// the observation, action and metadata the station sends and reads. Every size, type and dtype is
// checked before it is used, since both sides read what the other sends. Free of the simulation,
// as remote_protocol.h is.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/render/image.h"

namespace tra::station::openpi {

/// The deepest nesting of maps and arrays a message may have.
constexpr int kMaxDepth = 64;

/// `message` as msgpack bytes (nlohmann's to_msgpack), the keys of every ndarray map (one with a
/// "__ndarray__" key) written as msgpack bin, as msgpack_numpy writes them (b"__ndarray__", ...),
/// so that openpi's Python unpackb turns them back into numpy arrays; every other key is a str.
std::string pack(const nlohmann::json& message);
/// The message of msgpack `bytes`: map keys of type bin (msgpack_numpy's) read as strings, bin
/// values as nlohmann::json::binary. Throws std::invalid_argument saying where the bytes stop
/// being msgpack (a length past the end, a byte no type begins with, a key neither str nor bin,
/// nesting deeper than kMaxDepth, bytes after the message).
nlohmann::json unpack(std::string_view bytes);

/// A numpy array as msgpack_numpy packs it: {"__ndarray__": true, "data": bin of the C-order
/// bytes, "dtype": "|u1" or "<f8", "shape": [...]}.
nlohmann::json ndarray_of_image(const sim::Image& image);
nlohmann::json ndarray_of_values(const std::vector<double>& values);  ///< "<f8", shape [N]

/// The values of a float ndarray ("<f4" or "<f8", at most 8 dimensions and 2^26 elements, its
/// data exactly their bytes) or of a msgpack list of numbers (shape [N]), with its shape.
struct Values {
  std::vector<double> values;
  std::vector<std::int64_t> shape;
};
/// Throws std::invalid_argument naming what is wrong (a dtype, a shape that does not match the
/// data's size, too many dimensions, what is not an ndarray).
Values values_of(const nlohmann::json& array);
/// An RGB image of an ndarray of dtype "|u1" and shape [H, W, 3] (at most 4096 a side); throws
/// std::invalid_argument naming what is wrong.
sim::Image image_of(const nlohmann::json& array);

/// What a client sends each control step. Both the station's client and its server read and
/// write these keys:
///   "observation/image"        |u1 [H, W, 3], the over_shoulder frame
///   "observation/wrist_image"  |u1 [H, W, 3], the wrist camera's (optional)
///   "observation/state"        <f8 (or <f4) [7], proprio: x y z (m) roll pitch yaw (rad) gripper
///   "observation/object_state" <f8 (or <f4) [N], sim::object_state's layout (optional)
///   "prompt"                   the instruction, for language conditioning
///   "goal/image", "goal/state", "goal/object_state"  the goal's, for goal conditioning
/// Exactly one conditioning travels with every observation: a prompt, or a goal (its state with
/// its object state or its image).
struct Observation {
  std::optional<sim::Image> image, wrist_image;
  std::array<double, 7> state{};
  std::optional<std::vector<double>> object_state;
  std::string prompt;  ///< empty with a goal
  std::optional<sim::Image> goal_image;
  std::optional<std::array<double, 7>> goal_state;
  std::optional<std::vector<double>> goal_object_state;
};
nlohmann::json observation_message(const Observation& observation);
/// Throws std::invalid_argument beginning with the key that is wrong ("'observation/state': an
/// array of shape [7] ..., not [6]"), for a non-finite number, or when the observation carries
/// no conditioning or two; keys it does not know are left alone.
Observation observation_of(const nlohmann::json& message);
/// A string that differs when the conditioning an observation carries differs (the prompt, or
/// the goal's bytes).
std::string conditioning_key(const Observation& observation);

/// The server's answer: {"actions": <f8 [7], "server_timing": {"infer_ms": infer_ms}}.
nlohmann::json action_message(const std::array<double, 7>& action, double infer_ms);
/// The 7-D action of an answer: "actions" of shape [7], or an action chunk [H, 7] whose first
/// row is taken, every component finite and the gripper in [0, 1] (action_of_answer's checks).
/// Throws std::invalid_argument beginning with what the answer is instead ("a msgpack array, not
/// a map with \"actions\"", "actions of shape [2], not [7] or [H, 7]", ...).
std::array<double, 7> action_of(const nlohmann::json& message);

/// Throws std::invalid_argument unless a server's first message, its metadata, is a map, and
/// one whose "action_dim" (when it has one) is 7.
void check_metadata(const nlohmann::json& metadata);

/// The first `max_bytes` of `bytes` in hex ("c1 ff 00 ..."), for a message about bytes that are
/// not msgpack.
std::string hex_excerpt(std::string_view bytes, std::size_t max_bytes = 16);

}  // namespace tra::station::openpi
