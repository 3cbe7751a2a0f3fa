#pragma once

#include <string>

#include "sim/physics/world.h"

namespace tra::sim {

/// Whatever chooses the actions of an episode: the scripted expert, a policy, a teleoperator.
class Driver {
 public:
  virtual ~Driver() = default;
  /// The action for the world's current state.
  virtual Action act(const World& world) = 0;
  /// Whether the driver has nothing more to do (a plan ran out); a policy never finishes.
  virtual bool finished() const { return false; }
  /// A label for logs and records, e.g. "expert" or "policy:tra-0042".
  virtual std::string name() const = 0;
};

}  // namespace tra::sim
