#include "policy/chainer.h"

#include <algorithm>
#include <stdexcept>

namespace tra::policy {

ClauseChainer::ClauseChainer(InstructionPlan plan, std::vector<std::string> rivals,
                             ChainOptions options)
    : plan_(std::move(plan)), rivals_(std::move(rivals)), options_(options) {
  if (plan_.clauses() == 0) throw std::invalid_argument("a plan without clauses to chain");
  if (options_.done_streak < 1 || options_.clause_step_limit < 1 || options_.min_clause_steps < 0) {
    throw std::invalid_argument(
        "chain options: the streak and the step limit must be at least 1, the minimum steps at "
        "least 0");
  }
  while (stage_ < plan_.stages.size() && plan_.stages[stage_].empty()) ++stage_;
  remaining_ = plan_.stages[stage_];
}

void ClauseChainer::begin_next(int step, ClauseCritic& critic, const std::string& reason,
                               double score) {
  PlanEvent event;
  event.step = step;
  event.reason = reason;
  event.left = started_ ? current_ : "";
  event.score = score;
  while (remaining_.empty() && stage_ + 1 < plan_.stages.size()) remaining_ = plan_.stages[++stage_];
  if (remaining_.empty()) {
    finished_ = true;
    events_.push_back(event);
    return;
  }
  std::size_t pick = 0;
  if (remaining_.size() > 1 || reason == "start") {
    const std::vector<double> reach = critic.reachability(remaining_);
    pick = static_cast<std::size_t>(std::max_element(reach.begin(), reach.end()) - reach.begin());
    if (reason == "start") event.score = reach[pick];
  }
  current_ = remaining_[pick];
  remaining_.erase(remaining_.begin() + static_cast<std::ptrdiff_t>(pick));
  taken_.push_back(current_);
  event.clause = static_cast<int>(taken_.size()) - 1;
  event.text = current_;
  events_.push_back(event);
  started_at_ = step;
  streak_ = 0;
  has_baseline_ = false;
  started_ = true;
  switched_ = true;
}

const std::string& ClauseChainer::step(int step, ClauseCritic& critic) {
  switched_ = false;
  if (!started_) {
    begin_next(step, critic, "start", 0.0);
    return current_;
  }
  if (finished_) return current_;

  // the clause's outcome against every rival sentence not already carried out
  std::vector<std::string> sentences{current_};
  for (const auto& r : rivals_) {
    const bool done = std::find(done_.begin(), done_.end(), r) != done_.end();
    if (!done && r != current_) sentences.push_back(r);
  }
  const std::vector<double> scores = critic.outcome(sentences);
  const double best_rival =
      scores.size() > 1 ? *std::max_element(scores.begin() + 1, scores.end()) : -1e300;
  const double margin = scores.front() - best_rival;
  if (!has_baseline_) {
    baseline_ = scores.front();
    has_baseline_ = true;
  }
  const bool risen = scores.front() - baseline_ >= options_.min_rise;
  const bool clear = margin >= options_.min_margin;
  streak_ = margin > 0 && (risen || clear) && critic.hand_open() ? streak_ + 1 : 0;

  const int ran = step - started_at_;
  if (streak_ >= options_.done_streak && ran >= options_.min_clause_steps) {
    done_.push_back(current_);
    begin_next(step, critic, "done", margin);
  } else if (ran >= options_.clause_step_limit) {
    begin_next(step, critic, "step limit", margin);
  }
  return current_;
}

}  // namespace tra::policy
