#include "policy/vocabulary.h"

#include <cctype>

#include "policy/lexicon.h"

namespace tra::policy {

Vocabulary::Vocabulary() = default;

std::vector<std::string> Vocabulary::split(const std::string& text) {
  std::vector<std::string> words;
  std::string word;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u)) {
      word.push_back(static_cast<char>(std::tolower(u)));
    } else if (!word.empty()) {
      words.push_back(std::move(word));
      word.clear();
    }
  }
  if (!word.empty()) words.push_back(std::move(word));
  return words;
}

Vocabulary Vocabulary::build(const std::vector<std::string>& sentences) {
  std::vector<std::string> words;
  std::map<std::string, bool> seen;
  for (const auto& sentence : sentences) {
    for (auto& w : split(sentence)) {
      if (seen.emplace(w, true).second) words.push_back(std::move(w));
    }
  }
  return from_words(words);
}

Vocabulary Vocabulary::from_words(const std::vector<std::string>& words) {
  Vocabulary v;
  for (const auto& w : words) {
    if (v.ids_.emplace(w, static_cast<std::int64_t>(v.words_.size()) + 2).second) {
      v.words_.push_back(w);
    }
  }
  return v;
}

std::vector<std::int64_t> Vocabulary::encode(const std::string& text) const {
  return encode(text, nullptr);
}

std::string Vocabulary::stand_in(const std::string& word, const Lexicon* lexicon) const {
  if (ids_.count(word) > 0) return word;
  // a letter or two ("a", "u") is a WordNet entry far from what a person meant by it
  constexpr std::size_t kShortest = 3;
  if (lexicon == nullptr || word.size() < kShortest) return {};
  for (const auto& related : lexicon->related(word)) {
    if (ids_.count(related) > 0) return related;
  }
  return {};
}

std::vector<std::int64_t> Vocabulary::encode(const std::string& text,
                                             const Lexicon* lexicon) const {
  std::vector<std::int64_t> ids;
  for (const auto& w : split(text)) {
    const std::string known = stand_in(w, lexicon);
    ids.push_back(known.empty() ? kUnknown : ids_.at(known));
  }
  if (ids.empty()) ids.push_back(kUnknown);
  return ids;
}

}  // namespace tra::policy
