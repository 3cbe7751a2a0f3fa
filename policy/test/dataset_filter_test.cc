// Which recorded episodes a Dataset takes: demonstrations of a compositional task stay out of a
// training set unless a ceiling run asks for them (DatasetFilter::include_compositional).

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>

#include "demo_data.h"
#include "policy/dataset.h"

namespace tra::policy {
namespace {

namespace fs = std::filesystem;

class DatasetFilterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tra_dataset_filter_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    // one single-step demonstration and one of the two-stage take_mushroom_out, both successes
    test::record_demos(dir_, "dependency", {"open_drawer", "take_mushroom_out"}, 1);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path DatasetFilterTest::dir_;

bool has_task(const Dataset& d, const std::string& task) {
  return std::find(d.tasks().begin(), d.tasks().end(), task) != d.tasks().end();
}

TEST_F(DatasetFilterTest, ACompositionalDemonstrationIsSkippedAndCounted) {
  const Dataset d = Dataset::load({dir_}, {}, {});
  EXPECT_EQ(d.report().episodes, 1);
  EXPECT_EQ(d.report().compositional, 1);
  EXPECT_EQ(d.report().compositional_taken, 0);
  EXPECT_TRUE(has_task(d, "open_drawer"));
  EXPECT_FALSE(has_task(d, "take_mushroom_out"));
}

TEST_F(DatasetFilterTest, ACeilingRunTakesItWithItsOwnInstruction) {
  DatasetFilter filter;
  filter.include_compositional = true;
  const Dataset d = Dataset::load({dir_}, filter, {});
  EXPECT_EQ(d.report().episodes, 2);
  EXPECT_EQ(d.report().compositional, 0);
  EXPECT_EQ(d.report().compositional_taken, 1);
  ASSERT_TRUE(has_task(d, "take_mushroom_out"));
  const auto two_stage =
      std::find_if(d.episodes().begin(), d.episodes().end(),
                   [](const DatasetEpisode& e) { return e.task == "take_mushroom_out"; });
  const auto one_stage =
      std::find_if(d.episodes().begin(), d.episodes().end(),
                   [](const DatasetEpisode& e) { return e.task == "open_drawer"; });
  ASSERT_NE(two_stage, d.episodes().end());
  ASSERT_NE(one_stage, d.episodes().end());
  EXPECT_GT(two_stage->steps, one_stage->steps + 10)
      << "it opens the drawer, then takes the mushroom";
  ASSERT_FALSE(two_stage->instructions.empty());
  EXPECT_EQ(d.instructions()[static_cast<std::size_t>(two_stage->instructions.front())],
            "open the drawer and then take the mushroom out of the drawer");
}

}  // namespace
}  // namespace tra::policy
