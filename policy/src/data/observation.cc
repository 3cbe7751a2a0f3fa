#include "policy/observation.h"

#include <stdexcept>

namespace tra::policy {

std::string to_string(ObservationMode mode) {
  return mode == ObservationMode::kState ? "state" : "pixels";
}

ObservationMode parse_observation_mode(const std::string& text) {
  if (text == "state") return ObservationMode::kState;
  if (text == "pixels") return ObservationMode::kPixels;
  throw std::invalid_argument("observation mode '" + text + "': expected 'state' or 'pixels'");
}

StateObservation::StateObservation(const sim::Scene& scene)
    : layout_(sim::object_state_layout(scene)) {
  int positions = 0;
  for (const auto& field : layout_.fields) positions += static_cast<int>(field.position_offsets.size());
  size_ = 7 + layout_.size + 3 * positions;
}

std::vector<float> StateObservation::operator()(const sim::Proprio& proprio,
                                                const std::vector<double>& object_state) const {
  if (static_cast<int>(object_state.size()) != layout_.size) {
    throw std::invalid_argument("object state has " + std::to_string(object_state.size()) +
                                " values, the scene's layout " + std::to_string(layout_.size));
  }
  std::vector<float> out;
  out.reserve(static_cast<std::size_t>(size_));
  for (const double v : proprio) out.push_back(static_cast<float>(v));
  for (const double v : object_state) out.push_back(static_cast<float>(v));
  for (const auto& field : layout_.fields) {
    for (const int offset : field.position_offsets) {
      for (int k = 0; k < 3; ++k) {
        out.push_back(static_cast<float>(object_state[static_cast<std::size_t>(offset + k)] -
                                         proprio[static_cast<std::size_t>(k)]));
      }
    }
  }
  return out;
}

std::vector<float> StateObservation::operator()(const sim::World& world) const {
  return (*this)(world.proprio(), sim::object_state(world));
}

}  // namespace tra::policy
