#include "eval/table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace tra::station::eval {

namespace {

using nlohmann::json;

void add_once(std::vector<std::string>& list, const std::string& value) {
  if (std::find(list.begin(), list.end(), value) == list.end()) list.push_back(value);
}

struct Tally {
  int episodes = 0, successes = 0;
  double partial = 0;
  void add(const EpisodeOutcome& o) {
    ++episodes;
    successes += o.success ? 1 : 0;
    partial += o.partial;
  }
};

Cell cell_of(std::string set, std::string task, std::string method, std::string conditioning,
             const Tally& t) {
  return {std::move(set),   std::move(task), std::move(method), std::move(conditioning),
          t.episodes,       t.successes,     t.episodes ? t.partial / t.episodes : 0.0,
          wilson_interval(t.successes, t.episodes)};
}

std::string format(const char* pattern, double a, double b = 0, double c = 0) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, a, b, c);
  return buffer;
}

// text for an SVG element: labels are the user's (method names), so escape them
std::string xml(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

int percent(double rate) { return static_cast<int>(std::lround(100.0 * rate)); }

// "17/20 · 85% [64, 95]"
std::string rate_text(const Cell& c) {
  const double rate = c.episodes ? static_cast<double>(c.successes) / c.episodes : 0.0;
  return std::to_string(c.successes) + "/" + std::to_string(c.episodes) + " · " +
         std::to_string(percent(rate)) + "% [" + std::to_string(percent(c.wilson95.low)) + ", " +
         std::to_string(percent(c.wilson95.high)) + "]";
}

const Cell* find_cell(const std::vector<Cell>& cells, const std::string& set,
                      const std::string& task, const std::string& method,
                      const std::string& conditioning) {
  for (const Cell& c : cells) {
    if (c.set == set && c.task == task && c.method == method && c.conditioning == conditioning) {
      return &c;
    }
  }
  return nullptr;
}

json cell_json(const Cell& c) {
  json j = {{"set", c.set},
            {"method", c.method},
            {"conditioning", c.conditioning},
            {"episodes", c.episodes},
            {"successes", c.successes},
            {"success_rate", c.episodes ? static_cast<double>(c.successes) / c.episodes : 0.0},
            {"wilson95", {c.wilson95.low, c.wilson95.high}},
            {"mean_partial", c.mean_partial}};
  if (!c.task.empty()) j["task"] = c.task;
  return j;
}

// Each method's checkpoints per set and conditioning, and the reference against each baseline
// over them where both have two or more.
void add_checkpoints(const std::vector<EpisodeOutcome>& outcomes,
                     const std::vector<std::string>& sets, EvalTable& table) {
  using Key = std::tuple<std::string, std::string, std::string>;  // set, conditioning, method
  std::map<Key, std::vector<std::pair<std::string, Tally>>> by_method;
  for (const EpisodeOutcome& o : outcomes) {
    auto& checkpoints = by_method[{o.set, o.conditioning, o.method}];
    auto it = std::find_if(checkpoints.begin(), checkpoints.end(),
                           [&](const auto& c) { return c.first == o.checkpoint; });
    if (it == checkpoints.end()) it = checkpoints.insert(checkpoints.end(), {o.checkpoint, {}});
    it->second.add(o);
  }
  const auto rates = [&](const Key& key) {
    std::vector<double> out;
    const auto it = by_method.find(key);
    if (it == by_method.end()) return out;
    for (const auto& [checkpoint, t] : it->second) {
      out.push_back(static_cast<double>(t.successes) / t.episodes);
    }
    return out;
  };
  for (const std::string& set : sets) {
    for (const std::string& conditioning : table.conditionings) {
      for (const std::string& method : table.methods) {
        const auto it = by_method.find({set, conditioning, method});
        if (it == by_method.end()) continue;
        for (const auto& [checkpoint, t] : it->second) {
          table.checkpoints.push_back({set, method, conditioning, checkpoint, t.episodes,
                                       t.successes});
        }
      }
      const std::vector<double> ours = rates({set, conditioning, table.reference});
      for (const std::string& method : table.methods) {
        if (method == table.reference) continue;
        const std::vector<double> theirs = rates({set, conditioning, method});
        if (ours.size() < 2 || theirs.size() < 2 ||
            ours.size() + theirs.size() > static_cast<std::size_t>(kMannWhitneyMaxValues)) {
          continue;
        }
        table.checkpoint_comparisons.push_back(
            {set, conditioning, method, ours, theirs, mann_whitney_exact_two_sided(ours, theirs),
             mann_whitney_smallest_p(static_cast<int>(ours.size()),
                                     static_cast<int>(theirs.size()))});
      }
    }
  }
}

// Markdown of the checkpoints of methods with two or more in a set, and the tests over them
void write_checkpoints(const EvalTable& table, std::ostringstream& out) {
  // table.checkpoints holds each (set, conditioning, method) as one run of cells
  const auto same_row = [](const CheckpointCell& a, const CheckpointCell& b) {
    return a.set == b.set && a.conditioning == b.conditioning && a.method == b.method;
  };
  bool header = false;
  for (auto first = table.checkpoints.begin(); first != table.checkpoints.end();) {
    const auto last = std::find_if_not(first, table.checkpoints.end(),
                                       [&](const CheckpointCell& c) { return same_row(*first, c); });
    if (last - first > 1) {
      if (!header) {
        out << "\n### Per checkpoint\n\n"
               "Successes of each checkpoint (training seed) of the methods with two or more in "
               "a set.\n\n"
               "| set, conditioning | method | checkpoints |\n|---|---|---|\n";
        header = true;
      }
      out << "| " << first->set << ", " << first->conditioning << " | " << first->method << " |";
      for (auto c = first; c != last; ++c) {
        out << (c == first ? " " : ", ") << c->successes << "/" << c->episodes << " ("
            << c->checkpoint << ")";
      }
      out << " |\n";
    }
    first = last;
  }
  if (table.checkpoint_comparisons.empty()) return;
  const auto percents = [](const std::vector<double>& rates) {
    std::string text;
    for (const double r : rates) {
      text += (text.empty() ? "" : ", ") + std::to_string(percent(r)) + "%";
    }
    return text;
  };
  out << "\n### " << table.reference
      << " against each baseline over checkpoints (Mann-Whitney, exact, two-sided)\n\n"
         "Each checkpoint's success rate is one sample, so the spread between training seeds "
         "counts; \"smallest p\": the least this test can give with so few checkpoints.\n\n"
      << "| set | conditioning | baseline | " << table.reference
      << " | baseline | p | smallest p |\n|---|---|---|---|---|---|---|\n";
  for (const CheckpointComparison& c : table.checkpoint_comparisons) {
    out << "| " << c.set << " | " << c.conditioning << " | " << c.baseline << " | "
        << percents(c.reference_rates) << " | " << percents(c.baseline_rates) << " | "
        << format("%.3g", c.p_value) << (c.p_value < 0.05 ? " *" : "") << " | "
        << format("%.3g", c.smallest_p) << " |\n";
  }
}

}  // namespace

EvalTable summarise(const std::vector<EpisodeOutcome>& outcomes, const std::string& reference) {
  EvalTable table;
  table.reference = reference;
  std::vector<std::string> sets;
  std::vector<std::pair<std::string, std::string>> tasks;  // (set, task)
  bool has_reference = false;
  for (const EpisodeOutcome& o : outcomes) has_reference |= o.method == reference;
  if (has_reference) table.methods.push_back(reference);
  for (const EpisodeOutcome& o : outcomes) {
    add_once(table.methods, o.method);
    add_once(sets, o.set);
    if (std::find(tasks.begin(), tasks.end(), std::pair(o.set, o.task)) == tasks.end()) {
      tasks.emplace_back(o.set, o.task);
    }
  }
  for (const char* c : {"language", "goal"}) {
    if (std::any_of(outcomes.begin(), outcomes.end(),
                    [&](const EpisodeOutcome& o) { return o.conditioning == c; })) {
      table.conditionings.push_back(c);
    }
  }
  // (set, task, method, conditioning); task "" for the set's aggregate
  std::map<std::tuple<std::string, std::string, std::string, std::string>, Tally> tallies;
  for (const EpisodeOutcome& o : outcomes) {
    tallies[{o.set, o.task, o.method, o.conditioning}].add(o);
    tallies[{o.set, "", o.method, o.conditioning}].add(o);
  }
  std::map<std::tuple<std::string, std::string, std::string, std::string>, SubGoalCell> sub_goal_tallies;
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> sub_goals_of_task;
  for (const EpisodeOutcome& o : outcomes) {
    if (o.sub_goals.size() < 2) continue;
    std::vector<std::string> names;
    for (const SubGoalMet& g : o.sub_goals) names.push_back(g.description);
    // an episode recorded by another version of the task is not counted with this one's
    const auto known = sub_goals_of_task.emplace(std::pair(o.set, o.task), names).first;
    if (known->second != names) continue;
    SubGoalCell& cell = sub_goal_tallies[{o.set, o.task, o.method, o.conditioning}];
    if (cell.episodes == 0) {
      const std::vector<int> zeros(names.size(), 0);
      cell = {o.set, o.task, o.method, o.conditioning, names, zeros, zeros, 0, 0};
    }
    ++cell.episodes;
    bool any = false;
    for (std::size_t i = 0; i < names.size(); ++i) {
      cell.met[i] += o.sub_goals[i].met ? 1 : 0;
      cell.out_of_order[i] += o.sub_goals[i].out_of_order ? 1 : 0;
      any = any || o.sub_goals[i].met || o.sub_goals[i].out_of_order;
    }
    cell.none += any ? 0 : 1;
  }
  for (const std::string& set : sets) {
    for (const auto& [task_set, task] : tasks) {
      if (task_set != set) continue;
      for (const std::string& conditioning : table.conditionings) {
        for (const std::string& method : table.methods) {
          const auto it = tallies.find({set, task, method, conditioning});
          if (it != tallies.end()) table.tasks.push_back(cell_of(set, task, method, conditioning, it->second));
          const auto sub = sub_goal_tallies.find({set, task, method, conditioning});
          if (sub != sub_goal_tallies.end()) table.sub_goals.push_back(sub->second);
        }
      }
    }
    for (const std::string& conditioning : table.conditionings) {
      for (const std::string& method : table.methods) {
        const auto it = tallies.find({set, "", method, conditioning});
        if (it == tallies.end()) continue;
        Cell cell = cell_of(set, "", method, conditioning, it->second);
        std::set<int> task_episodes;
        for (const Cell& t : table.tasks) {
          if (t.set == set && t.method == method && t.conditioning == conditioning) {
            task_episodes.insert(t.episodes);
          }
        }
        cell.tasks_unequal = task_episodes.size() > 1;
        table.sets.push_back(cell);
      }
      const auto ours = tallies.find({set, "", reference, conditioning});
      if (ours == tallies.end()) continue;
      for (const std::string& method : table.methods) {
        if (method == reference) continue;
        const auto theirs = tallies.find({set, "", method, conditioning});
        if (theirs == tallies.end()) continue;
        const Tally& r = ours->second;
        const Tally& b = theirs->second;
        table.comparisons.push_back(
            {set, conditioning, method, r.successes, r.episodes, b.successes, b.episodes,
             fisher_exact_two_sided(r.successes, r.episodes - r.successes, b.successes,
                                    b.episodes - b.successes)});
      }
    }
  }
  add_checkpoints(outcomes, sets, table);
  return table;
}

std::string to_markdown(const EvalTable& table) {
  std::ostringstream out;
  auto header = [&](const std::string& first) {
    out << "| " << first << " |";
    for (const std::string& m : table.methods) out << " " << m << " |";
    out << "\n|---|";
    for (std::size_t i = 0; i < table.methods.size(); ++i) out << "---|";
    out << "\n";
  };
  out << "Success of episodes, rate, Wilson 95% interval and mean partial success.\n";
  for (const std::string& conditioning : table.conditionings) {
    out << "\n### Per task, " << conditioning << "\n\n";
    header("set / task");
    std::vector<std::pair<std::string, std::string>> rows;
    for (const Cell& c : table.tasks) {
      if (c.conditioning == conditioning &&
          std::find(rows.begin(), rows.end(), std::pair(c.set, c.task)) == rows.end()) {
        rows.emplace_back(c.set, c.task);
      }
    }
    for (const auto& [set, task] : rows) {
      out << "| " << set << " / " << task << " |";
      for (const std::string& m : table.methods) {
        const Cell* c = find_cell(table.tasks, set, task, m, conditioning);
        out << " " << (c ? rate_text(*c) + " · " + format("%.2f", c->mean_partial) : "–") << " |";
      }
      out << "\n";
    }
  }
  out << "\n### Per set\n\n";
  header("set, conditioning");
  std::vector<std::pair<std::string, std::string>> rows;
  for (const Cell& c : table.sets) {
    if (std::find(rows.begin(), rows.end(), std::pair(c.set, c.conditioning)) == rows.end()) {
      rows.emplace_back(c.set, c.conditioning);
    }
  }
  bool any_unequal = false;
  for (const auto& [set, conditioning] : rows) {
    const bool unequal = std::any_of(table.sets.begin(), table.sets.end(), [&](const Cell& c) {
      return c.set == set && c.conditioning == conditioning && c.tasks_unequal;
    });
    any_unequal = any_unequal || unequal;
    out << "| " << set << ", " << conditioning << (unequal ? " †" : "") << " |";
    for (const std::string& m : table.methods) {
      const Cell* c = find_cell(table.sets, set, "", m, conditioning);
      out << " " << (c ? rate_text(*c) : "–") << " |";
    }
    out << "\n";
  }
  if (any_unequal) {
    out << "\n† its tasks have unequal episodes: the row and its Fisher tests pool them, each task "
           "weighted by its episodes.\n";
  }
  if (!table.comparisons.empty()) {
    out << "\n### " << table.reference << " against each baseline (Fisher's exact test, two-sided)\n\n";
    out << "| set | conditioning | baseline | " << table.reference << " | baseline | p |\n";
    out << "|---|---|---|---|---|---|\n";
    for (const Comparison& c : table.comparisons) {
      out << "| " << c.set << " | " << c.conditioning << " | " << c.baseline << " | "
          << c.reference_successes << "/" << c.reference_episodes << " | " << c.baseline_successes
          << "/" << c.baseline_episodes << " | " << format("%.3g", c.p_value)
          << (c.p_value < 0.05 ? " *" : "") << " |\n";
    }
    out << "\n\\* p < 0.05\n";
  }
  write_checkpoints(table, out);
  for (const std::string& conditioning : table.conditionings) {
    // each task's first cell names its rows: one per sub-goal, then "none"
    std::vector<const SubGoalCell*> firsts;
    for (const SubGoalCell& c : table.sub_goals) {
      if (c.conditioning == conditioning &&
          std::none_of(firsts.begin(), firsts.end(), [&](const SubGoalCell* f) {
            return f->set == c.set && f->task == c.task;
          })) {
        firsts.push_back(&c);
      }
    }
    if (firsts.empty()) continue;
    out << "\n### Sub-goals at the end, " << conditioning << "\n\n"
        << "Episodes of each multi-step task that ended with each of its sub-goals met, in the "
           "task's order; \"+N out of order\": N more ended with it holding, but done before the "
           "sub-goal ahead of it; \"none\": episodes that ended with no sub-goal holding.\n\n";
    header("set / task / sub-goal");
    // count_of gives the text of a method's cell in the row, "count/episodes" and any note
    const auto row = [&](const SubGoalCell& first, const std::string& name, const auto& count_of) {
      out << "| " << first.set << " / " << first.task << " / " << name << " |";
      for (const std::string& m : table.methods) {
        const auto c =
            std::find_if(table.sub_goals.begin(), table.sub_goals.end(), [&](const SubGoalCell& s) {
              return s.set == first.set && s.task == first.task && s.method == m &&
                     s.conditioning == conditioning;
            });
        out << " " << (c == table.sub_goals.end() ? "–" : count_of(*c)) << " |";
      }
      out << "\n";
    };
    const auto of = [](int count, const SubGoalCell& c) {
      return std::to_string(count) + "/" + std::to_string(c.episodes);
    };
    for (const SubGoalCell* first : firsts) {
      for (std::size_t i = 0; i < first->sub_goals.size(); ++i) {
        row(*first, std::to_string(i + 1) + ". " + first->sub_goals[i],
            [&, i](const SubGoalCell& c) {
              const int late = c.out_of_order[i];
              return of(c.met[i], c) +
                     (late > 0 ? " (+" + std::to_string(late) + " out of order)" : "");
            });
      }
      row(*first, "none", [&](const SubGoalCell& c) { return of(c.none, c); });
    }
  }
  return out.str();
}

json to_json(const EvalTable& table) {
  json tasks = json::array(), sets = json::array(), comparisons = json::array();
  for (const Cell& c : table.tasks) tasks.push_back(cell_json(c));
  for (const Cell& c : table.sets) {
    sets.push_back(cell_json(c));
    sets.back()["tasks_unequal"] = c.tasks_unequal;
  }
  for (const Comparison& c : table.comparisons) {
    comparisons.push_back({{"set", c.set},
                           {"conditioning", c.conditioning},
                           {"baseline", c.baseline},
                           {"reference", {{"successes", c.reference_successes},
                                          {"episodes", c.reference_episodes}}},
                           {"baseline_result", {{"successes", c.baseline_successes},
                                                {"episodes", c.baseline_episodes}}},
                           {"p_value", c.p_value},
                           {"significant", c.p_value < 0.05}});
  }
  json sub_goals = json::array();
  for (const SubGoalCell& c : table.sub_goals) {
    json each = json::array();
    for (std::size_t i = 0; i < c.sub_goals.size(); ++i) {
      each.push_back({{"description", c.sub_goals[i]},
                      {"met", c.met[i]},
                      {"out_of_order", c.out_of_order[i]}});
    }
    sub_goals.push_back({{"set", c.set}, {"task", c.task}, {"method", c.method},
                         {"conditioning", c.conditioning}, {"episodes", c.episodes},
                         {"none", c.none}, {"sub_goals", each}});
  }
  json per_checkpoint = json::array(), checkpoint_comparisons = json::array();
  for (const CheckpointCell& c : table.checkpoints) {
    per_checkpoint.push_back({{"set", c.set},
                              {"method", c.method},
                              {"conditioning", c.conditioning},
                              {"checkpoint", c.checkpoint},
                              {"episodes", c.episodes},
                              {"successes", c.successes}});
  }
  for (const CheckpointComparison& c : table.checkpoint_comparisons) {
    checkpoint_comparisons.push_back({{"set", c.set},
                                      {"conditioning", c.conditioning},
                                      {"baseline", c.baseline},
                                      {"reference_rates", c.reference_rates},
                                      {"baseline_rates", c.baseline_rates},
                                      {"p_value", c.p_value},
                                      {"smallest_p", c.smallest_p},
                                      {"significant", c.p_value < 0.05}});
  }
  return {{"reference", table.reference}, {"methods", table.methods},
          {"conditionings", table.conditionings}, {"tasks", tasks},
          {"sets", sets}, {"comparisons", comparisons}, {"sub_goals", sub_goals},
          {"per_checkpoint", per_checkpoint}, {"checkpoint_comparisons", checkpoint_comparisons}};
}

std::string to_svg(const EvalTable& table) {
  std::vector<std::string> sets;
  for (const Cell& c : table.sets) add_once(sets, c.set);
  const int panels = std::max<int>(1, static_cast<int>(table.conditionings.size()));
  const int methods = std::max<int>(1, static_cast<int>(table.methods.size()));
  constexpr int kBar = 14, kGap = 18, kPlotHeight = 200, kTop = 56, kLeft = 50;
  const int group = methods * kBar + kGap;
  const int panel_width = std::max(200, static_cast<int>(sets.size()) * group + kGap);
  const int width = kLeft + panels * (panel_width + 30) + 20;
  const int height = kTop + kPlotHeight + 70 + 14 * static_cast<int>(sets.size());
  // a palette that stays apart in grey scale too
  const char* colours[] = {"#1b6ca8", "#e07b39", "#3a9d5d", "#b23a48", "#7a5195", "#8c8c8c"};
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\""
      << height << "\" font-family=\"sans-serif\" font-size=\"11\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<text x=\"" << kLeft << "\" y=\"20\" font-size=\"13\">success per set and method "
      << "(lines: Wilson 95% intervals)</text>\n";
  for (int p = 0; p < panels; ++p) {
    const std::string conditioning =
        table.conditionings.empty() ? "" : table.conditionings[static_cast<std::size_t>(p)];
    const int x0 = kLeft + p * (panel_width + 30);
    svg << "<text x=\"" << x0 << "\" y=\"" << kTop - 12 << "\" font-size=\"12\">" << xml(conditioning)
        << "</text>\n";
    for (int tick = 0; tick <= 100; tick += 25) {
      const int y = kTop + kPlotHeight - tick * kPlotHeight / 100;
      svg << "<line x1=\"" << x0 << "\" x2=\"" << x0 + panel_width << "\" y1=\"" << y
          << "\" y2=\"" << y << "\" stroke=\"#ddd\"/>\n"
          << "<text x=\"" << x0 - 6 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">" << tick
          << "%</text>\n";
    }
    for (std::size_t s = 0; s < sets.size(); ++s) {
      const int gx = x0 + kGap + static_cast<int>(s) * group;
      for (std::size_t m = 0; m < table.methods.size(); ++m) {
        const Cell* c = find_cell(table.sets, sets[s], "", table.methods[m], conditioning);
        if (!c || c->episodes == 0) continue;
        const double rate = static_cast<double>(c->successes) / c->episodes;
        const int x = gx + static_cast<int>(m) * kBar;
        const double bar_height = rate * kPlotHeight;
        svg << "<rect x=\"" << x << "\" y=\"" << format("%.1f", kTop + kPlotHeight - bar_height)
            << "\" width=\"" << kBar - 2 << "\" height=\"" << format("%.1f", bar_height)
            << "\" fill=\"" << colours[m % 6] << "\"><title>" << xml(table.methods[m]) << ", "
            << xml(sets[s]) << ": " << rate_text(*c) << "</title></rect>\n";
        const double cx = x + (kBar - 2) / 2.0;
        svg << "<line x1=\"" << cx << "\" x2=\"" << cx << "\" y1=\""
            << format("%.1f", kTop + kPlotHeight * (1 - c->wilson95.low)) << "\" y2=\""
            << format("%.1f", kTop + kPlotHeight * (1 - c->wilson95.high))
            << "\" stroke=\"black\"/>\n";
      }
      svg << "<text x=\"" << gx << "\" y=\"" << kTop + kPlotHeight + 16 << "\">"
          << xml(sets[s].substr(0, 1)) << "</text>\n";
    }
  }
  // legends: the methods' colours, and the sets' full names
  int y = kTop + kPlotHeight + 40;
  for (std::size_t m = 0; m < table.methods.size(); ++m) {
    const int x = kLeft + static_cast<int>(m) * 90;
    svg << "<rect x=\"" << x << "\" y=\"" << y - 10 << "\" width=\"10\" height=\"10\" fill=\""
        << colours[m % 6] << "\"/><text x=\"" << x + 14 << "\" y=\"" << y << "\">"
        << xml(table.methods[m]) << "</text>\n";
  }
  y += 18;
  for (const std::string& s : sets) {
    svg << "<text x=\"" << kLeft << "\" y=\"" << y << "\">" << xml(s) << "</text>\n";
    y += 14;
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace tra::station::eval
