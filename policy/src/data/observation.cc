#include "policy/observation.h"

#include <cmath>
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

namespace {

constexpr int kYawHarmonics[] = {1, 2, 4};

bool has_orientation(const sim::ObjectStateLayout::Field& field) { return field.size == 7; }

/// Rotation about world z of the unit quaternion (w, x, y, z) at `q`.
double yaw_of(const double* q) {
  return std::atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
}

}  // namespace

StateObservation::StateObservation(const sim::Scene& scene)
    : layout_(sim::object_state_layout(scene)) {
  int positions = 0, oriented = 0;
  for (const auto& field : layout_.fields) {
    positions += static_cast<int>(field.position_offsets.size());
    oriented += has_orientation(field) ? 1 : 0;
  }
  size_ = 7 + layout_.size + 3 * positions + 2 * static_cast<int>(std::size(kYawHarmonics)) * oriented;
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
  const double gripper_yaw = proprio[5];
  for (const auto& field : layout_.fields) {
    if (!has_orientation(field)) continue;
    const double relative = yaw_of(&object_state[static_cast<std::size_t>(field.offset + 3)]) - gripper_yaw;
    for (const int harmonic : kYawHarmonics) {
      out.push_back(static_cast<float>(std::sin(harmonic * relative)));
      out.push_back(static_cast<float>(std::cos(harmonic * relative)));
    }
  }
  return out;
}

std::vector<float> StateObservation::operator()(const sim::World& world) const {
  return (*this)(world.proprio(), sim::object_state(world));
}

std::vector<std::uint8_t> downsample(const sim::Image& image, int size) {
  if (size < 1 || image.width != image.height || image.width % size != 0 ||
      image.rgb.size() != static_cast<std::size_t>(3 * image.width * image.height)) {
    throw std::invalid_argument("cannot average a " + std::to_string(image.width) + " x " +
                                std::to_string(image.height) + " image down to " +
                                std::to_string(size) + " x " + std::to_string(size) +
                                ": it must be square, its side a multiple of " +
                                std::to_string(size));
  }
  const int block = image.width / size;
  const int area = block * block;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(3 * size * size));
  for (int row = 0; row < size; ++row) {
    for (int column = 0; column < size; ++column) {
      for (int channel = 0; channel < 3; ++channel) {
        int sum = 0;
        for (int r = row * block; r < (row + 1) * block; ++r) {
          for (int c = column * block; c < (column + 1) * block; ++c) {
            sum += image.rgb[static_cast<std::size_t>(3 * (r * image.width + c) + channel)];
          }
        }
        out[static_cast<std::size_t>(3 * (row * size + column) + channel)] =
            static_cast<std::uint8_t>((sum + area / 2) / area);
      }
    }
  }
  return out;
}

}  // namespace tra::policy
