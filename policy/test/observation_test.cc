// The state observation's features and the pixels observation's averaging.

#include "policy/observation.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/scene/scene.h"

namespace tra::policy {
namespace {

// the unit quaternion (w >= 0) of a turn about z
std::vector<double> yaw_quaternion(double yaw) {
  const double w = std::cos(yaw / 2), z = std::sin(yaw / 2);
  return w >= 0 ? std::vector<double>{w, 0, 0, z} : std::vector<double>{-w, 0, 0, -z};
}

class StateObservationTest : public ::testing::Test {
 protected:
  StateObservationTest() : scene_(sim::load_scene("semantic_generalization")), observe_(scene_) {}

  // the scene's first oriented object turned to `yaw`, the gripper at `gripper_yaw`
  std::vector<float> observe(double yaw, double gripper_yaw) const {
    std::vector<double> state(static_cast<std::size_t>(observe_.layout().size), 0.0);
    for (const auto& field : observe_.layout().fields) {
      if (field.size == 7) state[static_cast<std::size_t>(field.offset + 3)] = 1.0;
    }
    const auto q = yaw_quaternion(yaw);
    std::copy(q.begin(), q.end(), state.begin() + first_oriented().offset + 3);
    sim::Proprio proprio{0.3, 0.0, 0.1, 0.0, 0.0, gripper_yaw, 1.0};
    return observe_(proprio, state);
  }

  const sim::ObjectStateLayout::Field& first_oriented() const {
    for (const auto& field : observe_.layout().fields) {
      if (field.size == 7) return field;
    }
    throw std::logic_error("no oriented object");
  }

  // the six yaw features of the first oriented object
  std::vector<float> yaw_features(const std::vector<float>& o) const {
    int positions = 0;
    for (const auto& field : observe_.layout().fields) positions += static_cast<int>(field.position_offsets.size());
    const auto start = o.begin() + 7 + observe_.layout().size + 3 * positions;
    return {start, start + 6};
  }

  sim::Scene scene_;
  StateObservation observe_;
};

TEST_F(StateObservationTest, ItsSizeCountsProprioStatePositionsAndYawHarmonics) {
  int positions = 0, oriented = 0;
  for (const auto& field : observe_.layout().fields) {
    positions += static_cast<int>(field.position_offsets.size());
    oriented += field.size == 7;
  }
  ASSERT_GT(oriented, 0);
  EXPECT_EQ(observe_.size(), 7 + observe_.layout().size + 3 * positions + 6 * oriented);
  EXPECT_EQ(observe(0.3, 0.1).size(), static_cast<std::size_t>(observe_.size()));
}

TEST_F(StateObservationTest, YawFeaturesReadTheObjectAgainstTheGripperAndRepeatWithItsSymmetry) {
  const double pi = std::numbers::pi;
  // only the difference counts
  const auto a = yaw_features(observe(0.7, 0.2)), b = yaw_features(observe(1.0, 0.5));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(a[i], b[i], 1e-5) << i;
  const auto aligned = yaw_features(observe(0.4, 0.4));
  EXPECT_NEAR(aligned[0], 0.0, 1e-6);
  EXPECT_NEAR(aligned[1], 1.0, 1e-6);
  // a half turn flips the first harmonic and leaves the second and fourth alone
  const auto turned = yaw_features(observe(0.4 + pi, 0.4));
  EXPECT_NEAR(turned[1], -1.0, 1e-5);
  EXPECT_NEAR(turned[3], 1.0, 1e-5);
  EXPECT_NEAR(turned[5], 1.0, 1e-5);
  // a quarter turn: only the fourth harmonic repeats
  const auto quarter = yaw_features(observe(0.4 + pi / 2, 0.4));
  EXPECT_NEAR(quarter[3], -1.0, 1e-5);
  EXPECT_NEAR(quarter[5], 1.0, 1e-5);
  // continuous across the quaternion's wrap at a half turn, where w changes sign
  const auto below = yaw_features(observe(pi - 1e-4, 0.0)), above = yaw_features(observe(-pi + 1e-4, 0.0));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(below[i], above[i], 1e-3) << i;
}

TEST(DownsampleTest, EachPixelIsTheRoundedMeanOfItsBlock) {
  sim::Image image{4, 4, std::vector<std::uint8_t>(48, 0)};
  for (int row = 0; row < 4; ++row) {
    for (int column = 0; column < 4; ++column) {
      for (int c = 0; c < 3; ++c) {
        image.rgb[static_cast<std::size_t>(3 * (row * 4 + column) + c)] =
            static_cast<std::uint8_t>(10 * row + column + 100 * c);
      }
    }
  }
  const auto small = downsample(image, 2);
  ASSERT_EQ(small.size(), 12u);
  // top-left block: 0, 1, 10, 11 -> 5.5 -> 6; bottom-right: 22, 23, 32, 33 -> 27.5 -> 28
  EXPECT_EQ(small[0], 6);
  EXPECT_EQ(small[1], 106);
  EXPECT_EQ(small[9], 28);
  EXPECT_EQ(small[11], 228);
  EXPECT_EQ(downsample(image, 4), image.rgb);
}

TEST(DownsampleTest, AnImageThatDoesNotDivideIsRefusedNamingBothSizes) {
  const sim::Image image{6, 6, std::vector<std::uint8_t>(108, 0)};
  try {
    downsample(image, 4);
    FAIL() << "6 averaged to 4";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("6 x 6 image down to 4 x 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(downsample(sim::Image{6, 4, std::vector<std::uint8_t>(72, 0)}, 2), std::invalid_argument);
}

}  // namespace
}  // namespace tra::policy
