#pragma once

#include <stdexcept>
#include <string>

namespace tra::sim {

/// Thrown for bad input to the simulation layer: a missing or malformed scene or task file, an
/// unknown name, an invalid action. The message names the offending input, e.g.
/// `scene 'drawer': task 'open_drawer': unknown object 'mushrom'`.
class InputError final : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown when the physics goes bad (non-finite or exploding state). The message names the scene
/// and the control step. The world must be reset before it is stepped again.
class SimulationError final : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown when an off-screen rendering context cannot be created or used.
class RenderError final : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace tra::sim
