#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/episodes/object_state.h"
#include "sim/physics/world.h"
#include "sim/render/image.h"
#include "sim/scene/scene.h"

namespace tra::policy {

/// How a policy sees the world: `state` reads proprio and the object state, `pixels` the
/// over_shoulder camera (plus proprio).
enum class ObservationMode { kState, kPixels };

/// The camera a pixels policy sees, as episodes record it.
inline constexpr const char* kPolicyCamera = "over_shoulder";

/// "state" or "pixels".
std::string to_string(ObservationMode mode);
/// Parses "state" or "pixels"; throws std::invalid_argument naming the text otherwise.
ObservationMode parse_observation_mode(const std::string& text);

/// The state-mode observation of a scene: proprio (7), the object state (sim/object_state.h,
/// D values), then every object position of that layout minus the end-effector position (3
/// each: an object-centric view of where things are from the gripper), then for every object
/// with an orientation the sine and cosine of 1, 2 and 4 times its yaw less the gripper's (6
/// each: how far the gripper is from a grasp of an object whose shape repeats every turn, half
/// turn or quarter turn; the quaternion alone wraps at a half turn). Floats, unnormalised.
class StateObservation final {
 public:
  explicit StateObservation(const sim::Scene& scene);

  /// Values per observation: 7 + D + 3 x (positions in the layout) + 6 x (oriented objects).
  int size() const { return size_; }
  const sim::ObjectStateLayout& layout() const { return layout_; }

  /// The observation of a recorded step; throws std::invalid_argument when `object_state` is
  /// not of the layout's size.
  std::vector<float> operator()(const sim::Proprio& proprio,
                                const std::vector<double>& object_state) const;
  /// The observation of the world now.
  std::vector<float> operator()(const sim::World& world) const;

 private:
  sim::ObjectStateLayout layout_;
  int size_ = 0;
};

/// A pixels observation's image: `image` (square, its side a multiple of `size`) averaged down
/// to `size` x `size` pixels, each the mean of its block, RGB bytes row by row as sim::Image
/// keeps them. Throws std::invalid_argument naming both sizes otherwise.
std::vector<std::uint8_t> downsample(const sim::Image& image, int size);

}  // namespace tra::policy
