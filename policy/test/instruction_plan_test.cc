// The splitter and the kinds (policy/instruction_plan.h) on the scenes' own words: a table of
// sentences, those it must split and those it must leave whole.

#include "policy/instruction_plan.h"

#include <gtest/gtest.h>

#include "policy/lexicon.h"

namespace tra::policy {
namespace {

InstructionPlanner planner_of(const std::string& scene_name, bool with_wordnet = true) {
  const sim::Scene scene = sim::load_scene(scene_name);
  return InstructionPlanner(scene, sim::load_tasks(scene), with_wordnet ? Lexicon::wordnet() : nullptr);
}

struct Row {
  std::string scene, sentence, plan;  // plan as InstructionPlan::describe() prints it
};

void PrintTo(const Row& row, std::ostream* os) { *os << row.scene << ": \"" << row.sentence << "\""; }

class SplitterTable : public ::testing::TestWithParam<Row> {};

TEST_P(SplitterTable, GivesThePlan) {
  ASSERT_NE(Lexicon::wordnet(), nullptr) << Lexicon::why_unavailable();
  const Row& row = GetParam();
  EXPECT_EQ(planner_of(row.scene).plan(row.sentence).describe(), row.plan) << row.sentence;
}

INSTANTIATE_TEST_SUITE_P(
    Sentences, SplitterTable,
    ::testing::Values(
        // sequences
        Row{"dependency", "open the drawer and then take the mushroom out of the drawer",
            "open the drawer ; take the mushroom out of the drawer"},
        Row{"dependency",
            "move the bell pepper to the bottom right corner of the table, and then sweep the towel "
            "to the top right corner of the table",
            "move the bell pepper to the bottom right corner of the table ; sweep the towel to the "
            "top right corner of the table"},
        Row{"dependency", "First put the corn on the plate, then put the sushi in the pot.",
            "put the corn on the plate ; put the sushi in the pot"},
        Row{"dependency", "put the corn on the plate. Then put the sushi in the pot",
            "put the corn on the plate ; put the sushi in the pot"},
        // a conjunction of clauses: one stage, any order
        Row{"dependency", "put the corn on the plate and put the sushi in the pot",
            "put the corn on the plate | put the sushi in the pot"},
        Row{"dependency", "put the corn on the plate and the sushi in the pot",
            "put the corn on the plate | put the sushi in the pot"},
        // noun phrases sharing a verb and a place
        Row{"semantic_generalization", "put the sushi and the corn on the plate",
            "put the sushi on the plate | put the corn on the plate"},
        Row{"semantic_generalization", "put the sushi, corn, and the banana in the bowl",
            "put the sushi in the bowl | put the corn in the bowl | put the banana in the bowl"},
        // kinds and quantities, through WordNet's hypernyms
        Row{"semantic_generalization", "put the food items on the plate",
            "put the banana on the plate | put the corn on the plate | put the sushi on the plate | "
            "put the mushroom on the plate"},
        Row{"semantic_generalization", "put all the food in the bowl",
            "put the banana in the bowl | put the corn in the bowl | put the sushi in the bowl | "
            "put the mushroom in the bowl"},
        Row{"semantic_generalization", "put everything in the bowl",
            "put the banana in the bowl | put the corn in the bowl | put the sushi in the bowl | "
            "put the mushroom in the bowl"},
        Row{"task_generalization", "sweep the towels to the right",
            "sweep the light blue towel to the right | sweep the orange towel to the right"},
        Row{"task_generalization", "move both spoons onto the left plate",
            "move the silver spoon onto the left plate | move the blue spoon onto the left plate"},
        // left whole
        Row{"drawer", "pick up the mushroom and put it in the drawer",
            "pick up the mushroom and put it in the drawer"},
        Row{"drawer", "open the drawer", "open the drawer"},
        Row{"semantic_generalization", "put the sushi on the plate", "put the sushi on the plate"},
        Row{"semantic_generalization", "Put the sushi on the plate, please!",
            "Put the sushi on the plate, please!"},
        Row{"drawer", "stow the mushroom in the drawer", "stow the mushroom in the drawer"},
        Row{"dependency", "open the drawer and take the mushroom out",
            "open the drawer | take the mushroom out"},
        Row{"task_generalization", "fold the cloth into center", "fold the cloth into center"}));

TEST(InstructionPlanner, NamesEachObjectInItsTrainingWords) {
  const InstructionPlanner p = planner_of("task_generalization");
  const auto& phrases = p.object_phrases();
  const auto phrase_of = [&](const std::string& object) {
    for (const auto& [name, phrase] : phrases) {
      if (name == object) return phrase;
    }
    return std::string("(none)");
  };
  EXPECT_EQ(phrase_of("spoon_a"), "the silver spoon");
  EXPECT_EQ(phrase_of("towel_b"), "the orange towel");
  EXPECT_EQ(phrase_of("cloth"), "(none)");  // folding names a corner, not the cloth
  EXPECT_EQ(planner_of("semantic_generalization").object_phrases().size(), 4u);
}

TEST(InstructionPlanner, WithoutWordNetKindsNeedTheObjectsOwnWords) {
  const InstructionPlanner p = planner_of("semantic_generalization", false);
  EXPECT_EQ(p.plan("put the food items on the plate").describe(), "put the food items on the plate");
  EXPECT_EQ(p.plan("put everything in the bowl").clauses(), 4);
  EXPECT_EQ(p.plan("put the sushi and the corn on the plate").clauses(), 2);
}

}  // namespace
}  // namespace tra::policy
