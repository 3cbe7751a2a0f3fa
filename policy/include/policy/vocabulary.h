#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace tra::policy {

class Lexicon;

/// A word-level tokenizer built from the training instructions: lower-cased runs of letters and
/// digits are words; id 0 pads, id 1 stands for every word not seen when it was built.
class Vocabulary final {
 public:
  static constexpr std::int64_t kPad = 0;
  static constexpr std::int64_t kUnknown = 1;

  Vocabulary();
  /// The vocabulary of every word in `sentences`, ids in order of first appearance.
  static Vocabulary build(const std::vector<std::string>& sentences);
  /// The vocabulary with these words (ids 2, 3, ...); as words() returns them.
  static Vocabulary from_words(const std::vector<std::string>& words);

  /// The words of `text`, as above.
  static std::vector<std::string> split(const std::string& text);
  /// The ids of `text`'s words (kUnknown for an unseen word); never empty: a text without words
  /// is one kUnknown.
  std::vector<std::int64_t> encode(const std::string& text) const;
  /// As encode(text), except that a word of three or more letters it has not seen takes the id
  /// of the first word that `lexicon` relates to it (Lexicon::related: its forms, synonyms,
  /// then hypernyms) and this vocabulary knows: "lay" reads as "put" where "put" was trained.
  std::vector<std::int64_t> encode(const std::string& text, const Lexicon* lexicon) const;
  /// The known word that stands for `word` as encode(text, lexicon) reads it: the word itself
  /// when known, its substitute, or "" (the unknown token).
  std::string stand_in(const std::string& word, const Lexicon* lexicon) const;
  /// The known words in id order, from id 2.
  const std::vector<std::string>& words() const { return words_; }
  /// Ids in all, the two reserved ones included.
  std::int64_t size() const { return static_cast<std::int64_t>(words_.size()) + 2; }

 private:
  std::vector<std::string> words_;
  std::map<std::string, std::int64_t> ids_;
};

}  // namespace tra::policy
