#include "policy/instruction_plan.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

#include "policy/lexicon.h"

namespace tra::policy {
namespace {

using Words = std::vector<std::string>;

const std::set<std::string> kDeterminers = {"the", "a", "an", "this", "that", "these", "those",
                                            "some", "any", "my", "your"};
const std::set<std::string> kQuantifiers = {"all", "every", "each", "both", "everything"};
const std::set<std::string> kPrepositions = {"in", "into", "on", "onto", "to", "inside", "from",
                                             "out", "over", "under", "at", "toward", "towards",
                                             "off", "across", "near", "beside", "next"};
const std::set<std::string> kParticles = {"up", "down", "out", "back"};
// heads that name no kind of their own: "the food items" is a kind of food, "the items" anything
const std::set<std::string> kGenericHeads = {"item", "items", "object", "objects", "thing",
                                             "things", "one", "ones", "stuff"};
const std::set<std::string> kBackReferences = {"it", "them", "its", "their", "there"};
const std::set<std::string> kSequenceOpeners = {"first", "firstly", "then", "next", "finally"};

bool is_determiner(const std::string& w) { return kDeterminers.count(w) || kQuantifiers.count(w); }

// words and the punctuation that separates clauses (",", ".", ";"), lower-cased
Words tokens(const std::string& text) {
  Words out;
  std::string word;
  auto flush = [&] {
    if (!word.empty()) out.push_back(std::move(word));
    word.clear();
  };
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u)) {
      word.push_back(static_cast<char>(std::tolower(u)));
    } else {
      flush();
      if (c == ',' || c == '.' || c == ';') out.emplace_back(1, c == ';' ? '.' : c);
    }
  }
  flush();
  while (!out.empty() && (out.back() == "." || out.back() == ",")) out.pop_back();
  return out;
}

std::string join(const Words& words) {
  std::string out;
  for (const auto& w : words) {
    if (w == "," || w == ".") continue;
    if (!out.empty()) out += ' ';
    out += w;
  }
  return out;
}

Words words_only(const Words& t) {
  Words out;
  for (const auto& w : t) {
    if (w != "," && w != ".") out.push_back(w);
  }
  return out;
}

// a clause's verb (words before its noun phrase), noun phrase and the place it goes
struct Parts {
  Words verb, noun_phrase, tail;
};

Parts parse(const Words& clause, bool has_verb) {
  Parts p;
  std::size_t i = 0;
  if (has_verb) {
    while (i < clause.size() && !is_determiner(clause[i])) ++i;
    if (i == clause.size()) {  // no determiner: the verb and its particles
      i = 1;
      while (i < clause.size() && kParticles.count(clause[i])) ++i;
    }
    p.verb.assign(clause.begin(), clause.begin() + static_cast<std::ptrdiff_t>(i));
  }
  std::size_t end = i;
  while (end < clause.size() && (end == i || !kPrepositions.count(clause[end]))) ++end;
  p.noun_phrase.assign(clause.begin() + static_cast<std::ptrdiff_t>(i),
                       clause.begin() + static_cast<std::ptrdiff_t>(end));
  p.tail.assign(clause.begin() + static_cast<std::ptrdiff_t>(end), clause.end());
  return p;
}

Words content_words(const Words& noun_phrase) {
  Words out;
  for (const auto& w : noun_phrase) {
    if (!is_determiner(w)) out.push_back(w);
  }
  return out;
}

std::string singular(const std::string& word, const Lexicon* lexicon) {
  if (lexicon != nullptr && lexicon->is_plural_noun(word)) {
    for (const auto& form : lexicon->base_forms(word)) {
      if (form != word) return form;
    }
  }
  if (lexicon == nullptr && word.size() > 3 && word.back() == 's' && word[word.size() - 2] != 's') {
    return word.substr(0, word.size() - 1);
  }
  return word;
}

Words concat(const Words& a, const Words& b, const Words& c) {
  Words out(a);
  out.insert(out.end(), b.begin(), b.end());
  out.insert(out.end(), c.begin(), c.end());
  return out;
}

// the object a training task moves, where its success names one
std::string moved_object(const sim::Predicate& p) {
  using Type = sim::Predicate::Type;
  switch (p.type) {
    case Type::kOn:
    case Type::kInside:
    case Type::kInArea:
    case Type::kDisplaced:
      return p.object;
    case Type::kAll:
    case Type::kSequence:
      return p.children.size() == 1 ? moved_object(p.children.front()) : std::string();
    default:
      return {};
  }
}

}  // namespace

int InstructionPlan::clauses() const {
  int n = 0;
  for (const auto& stage : stages) n += static_cast<int>(stage.size());
  return n;
}

std::string InstructionPlan::describe() const {
  std::string out;
  for (std::size_t s = 0; s < stages.size(); ++s) {
    if (s > 0) out += " ; ";
    for (std::size_t c = 0; c < stages[s].size(); ++c) out += (c > 0 ? " | " : "") + stages[s][c];
  }
  return out;
}

InstructionPlanner::InstructionPlanner(const sim::Scene& scene, const std::vector<sim::Task>& tasks,
                                       const Lexicon* lexicon)
    : lexicon_(lexicon) {
  std::map<std::string, std::string> phrases;
  for (const auto& task : tasks) {
    if (task.compositional) continue;
    for (const auto& sentence : task.paraphrases) {
      const Words w = words_only(tokens(sentence));
      known_sentences_.push_back(join(w));
      if (!w.empty()) known_verbs_.push_back(w.front());
    }
    const Words sentence_words = words_only(tokens(task.instruction));
    known_sentences_.push_back(join(sentence_words));
    if (!sentence_words.empty()) known_verbs_.push_back(sentence_words.front());
    const std::string object = moved_object(task.success);
    if (object.empty() || phrases.count(object)) continue;
    const Parts parts = parse(sentence_words, true);
    if (!content_words(parts.noun_phrase).empty()) phrases[object] = join(parts.noun_phrase);
  }
  for (const auto& o : scene.objects) {  // in the scene's order
    if (const auto it = phrases.find(o.name); it != phrases.end()) object_phrases_.push_back(*it);
    std::string part;
    for (const char c : o.name + "_") {
      if (c != '_') {
        part.push_back(c);
      } else if (!part.empty()) {
        object_name_words_.push_back(std::move(part));
        part.clear();
      }
    }
  }
  std::sort(known_verbs_.begin(), known_verbs_.end());
  known_verbs_.erase(std::unique(known_verbs_.begin(), known_verbs_.end()), known_verbs_.end());
  std::sort(known_sentences_.begin(), known_sentences_.end());
}

bool InstructionPlanner::starts_clause(const Words& part) const {
  if (part.empty() || is_determiner(part.front())) return false;
  if (std::binary_search(known_verbs_.begin(), known_verbs_.end(), part.front())) return true;
  // a word it never trained on is a verb when WordNet says so and a noun phrase follows
  const bool object_follows =
      (part.size() > 1 && is_determiner(part[1])) ||
      (part.size() > 2 && kParticles.count(part[1]) && is_determiner(part[2]));
  return object_follows && (lexicon_ == nullptr || lexicon_->is_verb(part.front()));
}

std::vector<std::string> InstructionPlanner::objects_of_kind(const Words& noun_phrase) const {
  const bool quantified =
      std::any_of(noun_phrase.begin(), noun_phrase.end(), [](const std::string& w) {
        return kQuantifiers.count(w) > 0;
      });
  const Words rest = content_words(noun_phrase);
  std::vector<std::string> all;
  for (const auto& [object, phrase] : object_phrases_) all.push_back(object);
  if (rest.empty()) return quantified ? all : std::vector<std::string>{};

  const std::string head = rest.back();
  const std::string base = singular(head, lexicon_);
  const bool plural = base != head;
  std::string kind = base;
  if (kGenericHeads.count(head)) kind = rest.size() > 1 ? singular(rest[rest.size() - 2], lexicon_) : "";
  if (kind.empty()) return all;

  // a phrase naming one object ("the sushi", "corn", "the silver spoon") is that object
  for (const auto& [object, phrase] : object_phrases_) {
    const Words own = content_words(tokens(phrase));
    const bool named = std::all_of(own.begin(), own.end(), [&](const std::string& w) {
      return std::find(rest.begin(), rest.end(), w) != rest.end();
    });
    if (named && !plural && !quantified) return {object};  // in the training words
  }
  // "the cloth" is the scene's cloth, not every kind of cloth in it
  const bool names_a_scene_object =
      std::find(object_name_words_.begin(), object_name_words_.end(), kind) != object_name_words_.end();
  if (names_a_scene_object && !plural && !quantified) return {};

  std::vector<std::string> matched;
  for (const auto& [object, phrase] : object_phrases_) {
    const Words own = content_words(tokens(phrase));
    const bool of_kind = std::any_of(own.begin(), own.end(), [&](const std::string& w) {
      return w == kind || singular(w, lexicon_) == kind;
    }) || (lexicon_ != nullptr && !own.empty() && lexicon_->is_a(own.back(), kind));
    if (of_kind) matched.push_back(object);
  }
  // a singular noun that names no object and is the kind of just one is that one
  if (!plural && !quantified && matched.size() < 2) return {};
  return matched;
}

std::vector<std::string> InstructionPlanner::expand(const Words& verb, const Words& noun_phrase,
                                                    const Words& tail) const {
  std::vector<std::string> clauses;
  for (const auto& object : objects_of_kind(noun_phrase)) {
    const auto named = std::find_if(object_phrases_.begin(), object_phrases_.end(),
                                    [&](const auto& entry) { return entry.first == object; });
    const Words phrase = tokens(named->second);
    // "put everything in the bowl" leaves the bowl where it is
    const bool is_the_place = std::find(tail.begin(), tail.end(), phrase.back()) != tail.end();
    if (!is_the_place) clauses.push_back(join(concat(verb, phrase, tail)));
  }
  if (clauses.empty()) clauses.push_back(join(concat(verb, noun_phrase, tail)));
  return clauses;
}

InstructionPlan InstructionPlanner::plan(const std::string& instruction) const {
  InstructionPlan plan;
  plan.instruction = instruction;
  const Words all = tokens(instruction);
  if (std::binary_search(known_sentences_.begin(), known_sentences_.end(), join(all)) ||
      words_only(all).empty()) {
    plan.stages.push_back({instruction});
    return plan;
  }

  // stages: split at "then" and at a full stop, the "and" or comma before it dropped
  std::vector<Words> sequence(1);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const std::string& w = all[i];
    Words& current = sequence.back();
    if (w == "." || w == "then") {
      while (!current.empty() && (current.back() == "and" || current.back() == ",")) current.pop_back();
      if (!current.empty()) sequence.emplace_back();
      continue;
    }
    if (current.empty() && (kSequenceOpeners.count(w) || w == ",")) continue;
    current.push_back(w);
  }
  if (sequence.back().empty()) sequence.pop_back();

  for (const Words& stage_words : sequence) {
    // the parts between "and" and commas, each a clause or a noun phrase of the one before
    std::vector<Words> parts(1);
    for (const auto& w : stage_words) {
      if (w == "and" || w == ",") {
        if (!parts.back().empty()) parts.emplace_back();
      } else {
        parts.back().push_back(w);
      }
    }
    if (parts.back().empty()) parts.pop_back();
    struct Group {
      std::vector<Words> parts;
      bool refers_back = false;
    };
    std::vector<Group> groups;
    for (auto& part : parts) {
      const bool back = std::any_of(part.begin(), part.end(), [](const std::string& w) {
        return kBackReferences.count(w) > 0;
      });
      if (!groups.empty() && (back || !starts_clause(part))) {
        groups.back().parts.push_back(std::move(part));
        groups.back().refers_back |= back;
      } else {
        groups.push_back({{std::move(part)}, false});
      }
    }
    std::vector<std::string> stage;
    for (const Group& g : groups) {
      if (g.refers_back) {  // "pick up the mushroom and put it in the drawer": one clause
        std::string whole;
        for (const auto& p : g.parts) whole += (whole.empty() ? "" : " and ") + join(p);
        stage.push_back(whole);
        continue;
      }
      std::vector<Parts> phrases;
      for (std::size_t k = 0; k < g.parts.size(); ++k) phrases.push_back(parse(g.parts[k], k == 0));
      for (std::size_t k = 0; k < phrases.size(); ++k) {
        Words tail = phrases[k].tail;
        // a noun phrase without a place of its own goes where the next one with a place does
        for (std::size_t next = k + 1; tail.empty() && next < phrases.size(); ++next) {
          tail = phrases[next].tail;
        }
        for (auto& clause : expand(phrases.front().verb, phrases[k].noun_phrase, tail)) {
          if (std::find(stage.begin(), stage.end(), clause) == stage.end()) {
            stage.push_back(std::move(clause));
          }
        }
      }
    }
    if (!stage.empty()) plan.stages.push_back(std::move(stage));
  }
  if (plan.clauses() <= 1) plan.stages = {{instruction}};
  return plan;
}

}  // namespace tra::policy
