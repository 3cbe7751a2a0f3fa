#pragma once

#include <utility>
#include <string>
#include <vector>

#include "sim/scene/scene.h"
#include "sim/tasks/task.h"

namespace tra::policy {

class Lexicon;

/// What a typed instruction asks for, as clauses a single-step policy can carry out: stages in
/// order, and in each stage clauses that may be done in any order.
struct InstructionPlan {
  std::string instruction;
  std::vector<std::vector<std::string>> stages;

  int clauses() const;
  /// More than one clause: the instruction is carried out by chaining them.
  bool composite() const { return clauses() > 1; }
  /// "a | b ; c": stages by " ; ", the clauses of one by " | ".
  std::string describe() const;
};

/// Splits instructions into clauses for one scene, in the words of its training tasks.
///  - Sequence: "X and then Y", "X, then Y", "first X, then Y", "X then Y", "X. Then Y" give
///    the stages X, Y.
///  - Conjunction: "X and Y", "X, Y and Z" give one stage of clauses in any order, where each
///    part starts with a verb; parts that do not ("put the sushi, corn, and the banana in the
///    bowl") are noun phrases sharing the first part's verb and the last part's place: "put the
///    sushi in the bowl", "put the corn in the bowl", "put the banana in the bowl".
///  - Kinds and quantities: "the food items", "everything", "all the fruit", "each spoon",
///    "both towels", "the spoons" stand for every object of the scene that its training
///    instructions name and whose name is of that kind (WordNet's hypernyms: sushi is a kind
///    of food) or that word: one clause each, in the training instructions' words ("the
///    sushi").
///  - Left whole: a sentence the scene trains on ("pick up the mushroom and put it in the
///    drawer"), a part that refers back to the one before it ("it", "them"), and anything with
///    one clause.
/// Without a lexicon, kinds resolve by the object words alone (plurals by a trailing "s").
class InstructionPlanner final {
 public:
  InstructionPlanner(const sim::Scene& scene, const std::vector<sim::Task>& tasks,
                     const Lexicon* lexicon);

  InstructionPlan plan(const std::string& instruction) const;

  /// The phrase naming each object its training instructions name, in the scene's order:
  /// ("sushi", "the sushi"), ("spoon_a", "the silver spoon").
  const std::vector<std::pair<std::string, std::string>>& object_phrases() const {
    return object_phrases_;
  }

 private:
  using Words = std::vector<std::string>;
  std::vector<std::string> expand(const Words& verb, const Words& noun_phrase,
                                  const Words& tail) const;
  std::vector<std::string> objects_of_kind(const Words& noun_phrase) const;
  bool starts_clause(const Words& part) const;

  const Lexicon* lexicon_;
  std::vector<std::string> known_sentences_;  // normalised training instructions and paraphrases
  std::vector<std::string> known_verbs_;      // first words of those
  std::vector<std::pair<std::string, std::string>> object_phrases_;
  std::vector<std::string> object_name_words_;  // "spoon_a" gives "spoon" and "a"
};

}  // namespace tra::policy
