#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "policy/policy.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"

namespace tra::station {

/// A policy that drives the station's policy episodes: a checkpoint in this process
/// (local_policy) or one served elsewhere (remote_policy.h). Every call but description() runs
/// on the station's policy thread (PolicyThread), one at a time.
class DrivingPolicy : public sim::Driver {
 public:
  struct Description {
    std::string id;      ///< what the browser and the episodes name it by
    std::string method;  ///< "tra", "gcbc", ..., or "remote:openvla" / "remote:octo"
    std::string scene;   ///< the scene it was trained on; empty: any
    bool language = false, goals = false;  ///< the conditionings it takes
    bool alignment = false;  ///< whether it has phi and psi (alignment, representations)
  };
  virtual const Description& description() const = 0;
  /// What /api/policies lists of it.
  virtual nlohmann::json listing() const = 0;

  /// Conditioning for the episode about to start; each throws std::invalid_argument (a
  /// conditioning it does not take) or std::runtime_error (a remote server that fails).
  virtual void condition_on_instruction(const std::string& instruction) = 0;
  virtual void condition_on_goal(const sim::World& goal) = 0;
  /// Goal conditioning from a picture (a researcher's own over_shoulder image, at the size the
  /// policy sees) with the proprio of the goal; by default std::invalid_argument.
  virtual void condition_on_goal_image(const sim::Image& image, const sim::Proprio& proprio);

  /// Asks the call now running on the policy thread, if any, to give up soon: a remote request
  /// in flight ends with a std::runtime_error saying it was interrupted, and so does every
  /// later call until the next condition_on_* (a new episode) clears it. Thread-safe, and
  /// returns at once; a call in this process runs to its end (by default nothing happens).
  virtual void interrupt() {}

  /// phi(s) . z, and phi and psi themselves; NaN and empty without alignment.
  virtual double alignment(const sim::World&) { return std::numeric_limits<double>::quiet_NaN(); }
  virtual std::vector<float> goal_representation(const sim::World&) { return {}; }
  virtual std::vector<float> state_representation(const sim::World&) { return {}; }
  /// xi of an instruction, unit length, as the policy reads it; empty for a policy without
  /// one (the default). May throw as condition_on_instruction does.
  virtual std::vector<float> instruction_representation(const std::string&) { return {}; }

  /// The chained plan of the instruction conditioned on, as carried out so far
  /// (base/inference_flags.h's plan_json); null when there is none.
  virtual nlohmann::json plan() const { return nullptr; }
};

/// A checkpoint loaded in this process as a DrivingPolicy.
std::unique_ptr<DrivingPolicy> local_policy(std::unique_ptr<policy::Policy> loaded);

}  // namespace tra::station
