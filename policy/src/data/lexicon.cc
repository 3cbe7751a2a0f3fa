#include "policy/lexicon.h"

#include <algorithm>
#include <cctype>
#include <deque>
#include <mutex>
#include <set>

#include <wn.h>

namespace tra::policy {
namespace {

std::mutex& library_lock() {
  static std::mutex lock;
  return lock;
}

std::string& unavailable_reason() {
  static std::string why;
  return why;
}

constexpr int kPartsOfSpeech[] = {NOUN, VERB, ADJ, ADV};

// a synset member as our words are: lower case, no sense marker ("fit(p)"), a single word
std::string plain_word(const char* member) {
  std::string word(member);
  if (const auto paren = word.find('('); paren != std::string::npos) word.erase(paren);
  for (char& c : word) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const bool single = !word.empty() && std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0;
  });
  return single ? word : std::string();
}

// what follows runs under library_lock(): libwordnet's buffers and file positions are global

std::vector<std::string> forms_in(const std::string& word, int pos) {
  std::vector<std::string> forms;
  std::vector<char> buffer(word.begin(), word.end());
  buffer.push_back('\0');
  if (IndexPtr index = index_lookup(buffer.data(), pos)) {
    forms.push_back(word);
    free_index(index);
  }
  for (char* form = morphstr(buffer.data(), pos); form != nullptr; form = morphstr(nullptr, pos)) {
    if (std::find(forms.begin(), forms.end(), form) == forms.end()) forms.emplace_back(form);
  }
  return forms;
}

// the synset offsets of a word's senses in one part of speech, most frequent first
std::vector<long> senses_of(const std::string& lemma, int pos) {
  std::vector<char> buffer(lemma.begin(), lemma.end());
  buffer.push_back('\0');
  std::vector<long> offsets;
  if (IndexPtr index = index_lookup(buffer.data(), pos)) {
    offsets.assign(index->offset, index->offset + index->off_cnt);
    free_index(index);
  }
  return offsets;
}

struct SynsetView {
  std::vector<std::string> words;
  std::vector<std::pair<int, long>> hypernyms;  // (part of speech, offset)
};

SynsetView read(int pos, long offset) {
  SynsetView view;
  char nothing[] = "";
  SynsetPtr synset = read_synset(pos, offset, nothing);
  if (synset == nullptr) return view;
  for (int k = 0; k < synset->wcount; ++k) view.words.push_back(plain_word(synset->words[k]));
  for (int p = 0; p < synset->ptrcount; ++p) {
    if (synset->ptrtyp[p] == HYPERPTR || synset->ptrtyp[p] == INSTANCE) {
      view.hypernyms.emplace_back(synset->ppos[p], synset->ptroff[p]);
    }
  }
  free_synset(synset);
  return view;
}

}  // namespace

const Lexicon* Lexicon::wordnet() {
  static const Lexicon* opened = [] {
    const std::lock_guard<std::mutex> hold(library_lock());
    if (wninit() != 0) {
      unavailable_reason() =
          "WordNet's database could not be opened (install wordnet-base, or set WNSEARCHDIR)";
      return static_cast<const Lexicon*>(nullptr);
    }
    static const Lexicon lexicon;
    return &lexicon;
  }();
  return opened;
}

const std::string& Lexicon::why_unavailable() { return unavailable_reason(); }

std::vector<std::string> Lexicon::base_forms(const std::string& word) const {
  const std::lock_guard<std::mutex> hold(library_lock());
  std::vector<std::string> forms;
  for (const int pos : kPartsOfSpeech) {
    for (auto& form : forms_in(word, pos)) {
      if (std::find(forms.begin(), forms.end(), form) == forms.end()) forms.push_back(std::move(form));
    }
  }
  // the word itself first where it is a dictionary form of its own
  if (const auto self = std::find(forms.begin(), forms.end(), word); self != forms.end()) {
    std::rotate(forms.begin(), self, self + 1);
  }
  return forms;
}

std::vector<std::string> Lexicon::related(const std::string& word, int hypernym_levels) const {
  const std::vector<std::string> forms = base_forms(word);
  const std::lock_guard<std::mutex> hold(library_lock());
  std::vector<std::string> out;
  std::set<std::string> seen;
  auto add = [&](const std::string& w) {
    if (!w.empty() && seen.insert(w).second) out.push_back(w);
  };
  for (const auto& form : forms) add(form);
  // the senses in order: the most frequent sense of every part of speech before the second
  std::vector<std::pair<int, long>> level;
  for (const auto& form : forms) {
    std::vector<std::vector<long>> by_pos;
    std::size_t most = 0;
    for (const int pos : kPartsOfSpeech) {
      by_pos.push_back(senses_of(form, pos));
      most = std::max(most, by_pos.back().size());
    }
    for (std::size_t rank = 0; rank < most; ++rank) {
      for (std::size_t p = 0; p < by_pos.size(); ++p) {
        if (rank < by_pos[p].size()) level.emplace_back(kPartsOfSpeech[p], by_pos[p][rank]);
      }
    }
  }
  std::set<std::pair<int, long>> visited(level.begin(), level.end());
  for (int depth = 0; depth <= hypernym_levels && !level.empty(); ++depth) {
    std::vector<std::pair<int, long>> up;
    for (const auto& [pos, offset] : level) {
      const SynsetView synset = read(pos, offset);
      for (const auto& w : synset.words) add(w);
      for (const auto& h : synset.hypernyms) {
        if (visited.insert(h).second) up.push_back(h);
      }
    }
    level = std::move(up);
  }
  return out;
}

bool Lexicon::is_a(const std::string& word, const std::string& category) const {
  const std::lock_guard<std::mutex> hold(library_lock());
  const std::vector<std::string> forms = forms_in(word, NOUN);
  std::set<long> visited;
  std::deque<long> queue;
  for (const auto& form : forms) {
    for (const long offset : senses_of(form, NOUN)) {
      for (const auto& [pos, up] : read(NOUN, offset).hypernyms) {
        if (pos == NOUN && visited.insert(up).second) queue.push_back(up);
      }
    }
  }
  while (!queue.empty()) {
    const SynsetView synset = read(NOUN, queue.front());
    queue.pop_front();
    if (std::find(synset.words.begin(), synset.words.end(), category) != synset.words.end()) {
      return true;
    }
    for (const auto& [pos, up] : synset.hypernyms) {
      if (pos == NOUN && visited.insert(up).second) queue.push_back(up);
    }
  }
  return false;
}

bool Lexicon::is_plural_noun(const std::string& word) const {
  const std::lock_guard<std::mutex> hold(library_lock());
  const std::vector<std::string> forms = forms_in(word, NOUN);
  return !forms.empty() && std::find(forms.begin(), forms.end(), word) == forms.end();
}

bool Lexicon::is_noun(const std::string& word) const {
  const std::lock_guard<std::mutex> hold(library_lock());
  return !forms_in(word, NOUN).empty();
}

bool Lexicon::is_verb(const std::string& word) const {
  const std::lock_guard<std::mutex> hold(library_lock());
  return !forms_in(word, VERB).empty();
}

}  // namespace tra::policy
