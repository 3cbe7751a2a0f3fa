#pragma once

#include <memory>
#include <string>
#include <vector>

namespace tra::policy {

/// WordNet 3.0 as a lexical prior for instructions: the database of Debian's wordnet-base, read
/// through wordnet-dev's libwordnet. Words are lower-case single words; WordNet's multi-word
/// entries ("take_hold_of") are left out of every answer. Thread-safe: the library keeps global
/// state, so every call takes one process-wide lock.
class Lexicon final {
 public:
  /// The system's WordNet, opened on first use; nullptr when its database cannot be opened
  /// (then why_unavailable() says why, and callers treat every unseen word as unknown).
  static const Lexicon* wordnet();
  static const std::string& why_unavailable();

  /// The word's dictionary forms in any part of speech, the word itself first when WordNet
  /// knows it: "grabbed" gives "grab", "towels" "towel", "shut" "shut".
  std::vector<std::string> base_forms(const std::string& word) const;

  /// Words that can stand for `word`, nearest first and each once: its base forms, then the
  /// other words of its senses' synsets (most frequent sense first, every part of speech), then
  /// the words of their hypernyms one level at a time, up to `hypernym_levels` levels.
  std::vector<std::string> related(const std::string& word, int hypernym_levels = 2) const;

  /// Whether some noun sense of `word` has a hypernym (transitively, instance-of included)
  /// whose synset holds `category`: is_a("sushi", "food") and is_a("bananas", "food") hold,
  /// is_a("bowl", "food") does not. A word is not a kind of itself.
  bool is_a(const std::string& word, const std::string& category) const;

  /// Whether `word` is a noun whose dictionary form differs from it ("spoons", "items"; not
  /// "spoon", nor "is").
  bool is_plural_noun(const std::string& word) const;

  /// Whether WordNet knows `word` (any form) as a noun / as a verb.
  bool is_noun(const std::string& word) const;
  bool is_verb(const std::string& word) const;

 private:
  Lexicon() = default;
};

}  // namespace tra::policy
