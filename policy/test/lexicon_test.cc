// WordNet as the instruction encoder's lexical prior (policy/lexicon.h), and the vocabulary
// reading words it never trained on through it.

#include "policy/lexicon.h"

#include <gtest/gtest.h>

#include "policy/vocabulary.h"

namespace tra::policy {
namespace {

const Lexicon& wordnet() {
  const Lexicon* lexicon = Lexicon::wordnet();
  if (lexicon == nullptr) throw std::runtime_error(Lexicon::why_unavailable());
  return *lexicon;
}

TEST(Lexicon, FindsDictionaryFormsSynonymsAndKinds) {
  const Lexicon& wn = wordnet();
  EXPECT_EQ(wn.base_forms("towels").front(), "towel");
  EXPECT_EQ(wn.base_forms("grabbed").front(), "grab");
  EXPECT_EQ(wn.base_forms("shut").front(), "shut");
  const auto lay = wn.related("lay");
  EXPECT_NE(std::find(lay.begin(), lay.end(), "put"), lay.end());
  EXPECT_TRUE(wn.is_a("sushi", "food"));
  EXPECT_TRUE(wn.is_a("bananas", "food"));
  EXPECT_TRUE(wn.is_a("corn", "food"));
  EXPECT_FALSE(wn.is_a("bowl", "food"));
  EXPECT_FALSE(wn.is_a("food", "food"));
  EXPECT_TRUE(wn.is_plural_noun("spoons"));
  EXPECT_TRUE(wn.is_plural_noun("items"));
  EXPECT_FALSE(wn.is_plural_noun("spoon"));
  EXPECT_FALSE(wn.is_plural_noun("corn"));
  EXPECT_TRUE(wn.is_verb("stow"));
  EXPECT_FALSE(wn.is_noun("stow"));
}

TEST(Vocabulary, AnUnseenWordInWordNetReadsAsItsTrainingSynonymAndOneNotInItAsUnknown) {
  const Lexicon* wn = &wordnet();
  const Vocabulary v = Vocabulary::build({"put the mushroom in the drawer", "pull the drawer open",
                                          "close the drawer"});
  // synonyms: "lay" and "place" share put's first sense, "draw" pull's, "shut" close's
  EXPECT_EQ(v.stand_in("lay", wn), "put");
  EXPECT_EQ(v.stand_in("draw", wn), "pull");
  EXPECT_EQ(v.stand_in("shut", wn), "close");
  EXPECT_EQ(v.encode("lay the mushroom in the drawer", wn), v.encode("put the mushroom in the drawer"));
  // a word WordNet does not have, and one that relates to nothing it trained on
  EXPECT_EQ(v.stand_in("zqxv", wn), "");
  EXPECT_EQ(v.encode("zqxv the drawer", wn).front(), Vocabulary::kUnknown);
  EXPECT_EQ(v.stand_in("stow", wn), "");
  // without a lexicon nothing unseen is read, and a letter or two never goes through WordNet
  EXPECT_EQ(v.encode("lay the mushroom", nullptr).front(), Vocabulary::kUnknown);
  EXPECT_EQ(v.stand_in("a", wn), "");
  EXPECT_EQ(v.stand_in("drawer", wn), "drawer");
}

}  // namespace
}  // namespace tra::policy
