#include "sim/episodes/object_state.h"

namespace tra::sim {
namespace {

constexpr int kPoseValues = 7;
constexpr int kClothPoints = 5;

}  // namespace

ObjectStateLayout object_state_layout(const Scene& scene) {
  ObjectStateLayout layout;
  for (const auto& o : scene.objects) {
    ObjectStateLayout::Field field{o.name, o.kind, layout.size, 0, {}};
    switch (o.kind) {
      case ObjectKind::kDrawer:
        field.size = 1;
        break;
      case ObjectKind::kCloth:
        field.size = 3 * kClothPoints;
        for (int k = 0; k < kClothPoints; ++k)
          field.position_offsets.push_back(layout.size + 3 * k);
        break;
      default:
        field.size = kPoseValues;
        field.position_offsets.push_back(layout.size);
        break;
    }
    layout.size += field.size;
    layout.fields.push_back(std::move(field));
  }
  return layout;
}

std::vector<double> object_state(const World& world) {
  const ObjectStateLayout layout = object_state_layout(world.scene());
  std::vector<double> state;
  state.reserve(static_cast<std::size_t>(layout.size));
  auto push = [&](const Eigen::Vector3d& p) { state.insert(state.end(), {p.x(), p.y(), p.z()}); };
  for (const auto& field : layout.fields) {
    switch (field.kind) {
      case ObjectKind::kDrawer:
        state.push_back(world.drawer_opening(field.object));
        break;
      case ObjectKind::kCloth: {
        const auto& o = world.scene().object(field.object);
        const int last_row = o.cloth_count[0] - 1, last_column = o.cloth_count[1] - 1;
        push(world.cloth_point(field.object, 0, 0));
        push(world.cloth_point(field.object, 0, last_column));
        push(world.cloth_point(field.object, last_row, 0));
        push(world.cloth_point(field.object, last_row, last_column));
        push(world.object_pose(field.object).position_m);
        break;
      }
      default: {
        const ObjectPose pose = world.object_pose(field.object);
        push(pose.position_m);
        Eigen::Quaterniond q = pose.orientation.normalized();
        if (q.w() < 0) q.coeffs() = -q.coeffs();
        state.insert(state.end(), {q.w(), q.x(), q.y(), q.z()});
        break;
      }
    }
  }
  return state;
}

std::vector<std::vector<double>> object_states_of(World& world,
                                                  const std::vector<WorldState>& states) {
  std::vector<std::vector<double>> result;
  result.reserve(states.size());
  for (const auto& state : states) {
    world.restore_state(state);
    result.push_back(object_state(world));
  }
  return result;
}

}  // namespace tra::sim
