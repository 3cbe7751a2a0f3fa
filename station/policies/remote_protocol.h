#pragma once
// The remote-policy protocols' data, apart from the network (docs/api.md, "Remote policies"): numpy
// arrays as json_numpy writes them, and the action a server answers. Every size is checked
// before it is used, since both sides read what the other sends. Free of the simulation, so
// that the fuzzer (fuzz/) builds it alone.

#include <array>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/render/image.h"

namespace tra::station {

/// numpy arrays as json_numpy writes them (what OpenVLA's deploy.py reads and answers):
/// {"__numpy__": base64 of the bytes, "dtype": "|u1" or "<f4" / "<f8", "shape": [...]}.
nlohmann::json numpy_image(const sim::Image& image);
/// An RGB uint8 image of [H, W, 3] (at most 4096 a side); throws std::invalid_argument naming
/// what is wrong.
sim::Image image_of_numpy(const nlohmann::json& array);
/// A list of numbers, or a json_numpy float array of at most 2^26 elements and 8 dimensions,
/// as doubles; throws std::invalid_argument naming what is wrong.
std::vector<double> numbers_of(const nlohmann::json& value);

/// The 7-D action of a server's answer (`{"action": A}` or A itself, A a list of numbers or a
/// json_numpy array), every component finite and the gripper in [0, 1]; the motion is as
/// answered (the caller clips it to its limits). Throws std::invalid_argument beginning with
/// what the answer is instead ("an action of 2 numbers, not 7 ...: <excerpt>").
std::array<double, 7> action_of_answer(const nlohmann::json& answer);

}  // namespace tra::station
