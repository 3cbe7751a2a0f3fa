#include "policy/vocabulary.h"

#include <gtest/gtest.h>

namespace tra::policy {
namespace {

TEST(Vocabulary, SplitsLowerCasedWordsAndMapsUnseenOnesToUnknown) {
  const Vocabulary v = Vocabulary::build({"Put the corn on the plate.", "open the drawer"});
  EXPECT_EQ(Vocabulary::split("Put the corn, please!"),
            (std::vector<std::string>{"put", "the", "corn", "please"}));
  EXPECT_EQ(v.words(), (std::vector<std::string>{"put", "the", "corn", "on", "plate", "open", "drawer"}));
  EXPECT_EQ(v.size(), 9);
  EXPECT_EQ(v.encode("open THE drawer"), (std::vector<std::int64_t>{7, 3, 8}));
  EXPECT_EQ(v.encode("close the drawer"), (std::vector<std::int64_t>{Vocabulary::kUnknown, 3, 8}));
  EXPECT_EQ(v.encode("?!"), (std::vector<std::int64_t>{Vocabulary::kUnknown}));
  EXPECT_EQ(Vocabulary::from_words(v.words()).encode("put the corn"), v.encode("put the corn"));
}

}  // namespace
}  // namespace tra::policy
