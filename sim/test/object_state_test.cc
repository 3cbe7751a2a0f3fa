#include "sim/episodes/object_state.h"

#include <gtest/gtest.h>

#include "sim/tasks/task.h"

namespace tra::sim {
namespace {

TEST(ObjectState, LaysOutEveryObjectInManifestOrderWithItsDocumentedSize) {
  const Scene scene = load_scene("dependency");
  const ObjectStateLayout layout = object_state_layout(scene);
  ASSERT_EQ(layout.fields.size(), scene.objects.size());
  int offset = 0;
  for (std::size_t i = 0; i < layout.fields.size(); ++i) {
    const auto& field = layout.fields[i];
    EXPECT_EQ(field.object, scene.objects[i].name);
    EXPECT_EQ(field.offset, offset);
    const int expected = field.kind == ObjectKind::kDrawer  ? 1
                         : field.kind == ObjectKind::kCloth ? 15
                                                            : 7;
    EXPECT_EQ(field.size, expected) << field.object;
    EXPECT_EQ(field.position_offsets.size(), field.kind == ObjectKind::kDrawer  ? 0u
                                             : field.kind == ObjectKind::kCloth ? 5u
                                                                                : 1u);
    offset += field.size;
  }
  EXPECT_EQ(layout.size, offset);
}

TEST(ObjectState, ReadsPosesDrawerOpeningsAndClothCornersOfTheWorldNow) {
  const Scene scene = load_scene("dependency");
  World world(scene);
  world.reset(3);
  world.set_joint_position("drawer_slide", 0.05);  // an opening other than the start's
  const std::vector<double> state = object_state(world);
  const ObjectStateLayout layout = object_state_layout(scene);
  ASSERT_EQ(static_cast<int>(state.size()), layout.size);
  for (const auto& field : layout.fields) {
    const auto at = [&](int k) { return state[static_cast<std::size_t>(field.offset + k)]; };
    switch (field.kind) {
      case ObjectKind::kDrawer:
        EXPECT_NEAR(at(0), world.drawer_opening(field.object), 1e-12);
        break;
      case ObjectKind::kCloth: {
        const auto& o = scene.object(field.object);
        const Eigen::Vector3d far =
            world.cloth_point(field.object, o.cloth_count[0] - 1, o.cloth_count[1] - 1);
        EXPECT_EQ(Eigen::Vector3d(at(9), at(10), at(11)), far) << field.object;
        EXPECT_EQ(Eigen::Vector3d(at(12), at(13), at(14)),
                  world.object_pose(field.object).position_m);
        break;
      }
      default: {
        const ObjectPose pose = world.object_pose(field.object);
        EXPECT_EQ(Eigen::Vector3d(at(0), at(1), at(2)), pose.position_m) << field.object;
        EXPECT_GE(at(3), 0.0) << field.object << ": the quaternion's sign is chosen with w >= 0";
        EXPECT_NEAR(std::abs(pose.orientation.normalized().dot(
                        Eigen::Quaterniond(at(3), at(4), at(5), at(6)))),
                    1.0, 1e-9);
        break;
      }
    }
  }
}

TEST(ObjectState, IsDerivedAgainFromSavedStates) {
  const Scene scene = load_scene("semantic_generalization");
  const Task task = load_tasks(scene).front();
  World world(scene);
  world.reset(1, task.start);
  std::vector<WorldState> states = {world.save_state()};
  std::vector<std::vector<double>> live = {object_state(world)};
  for (int t = 0; t < 3; ++t) {
    world.step({0.02, 0.0, -0.02, 0, 0, 0, 1.0});
    states.push_back(world.save_state());
    live.push_back(object_state(world));
  }
  World other(scene);
  EXPECT_EQ(object_states_of(other, states), live);
}

}  // namespace
}  // namespace tra::sim
