#pragma once

#include <string>
#include <vector>

#include "policy/instruction_plan.h"

namespace tra::policy {

/// What a ClauseChainer asks of the policy it steers, about the state now. The simulator's
/// predicates never answer these: only the policy's own representations do.
class ClauseCritic {
 public:
  virtual ~ClauseCritic() = default;
  /// How reachable each clause looks from the state now, higher nearer: TRA's phi(s) . xi(c).
  virtual std::vector<double> reachability(const std::vector<std::string>& clauses) = 0;
  /// How much the state now looks like each sentence carried out: psi(s) . xi(sentence).
  virtual std::vector<double> outcome(const std::vector<std::string>& sentences) = 0;
  /// Whether the gripper, as the policy observes it (its proprio), is open: no clause is done
  /// while it still holds what the clause moves (the outcome's cosine climbs as the carried
  /// object nears its place, before it is let go).
  virtual bool hand_open() = 0;
};

struct ChainOptions {
  /// A clause is done when its outcome ranks first among its rivals this many steps in a row,
  /// having risen by at least `min_rise` since the clause began (carried out, the cosine rises
  /// by 0.37 to 0.40 in the drawer checkpoint under the expert, and by at most 0.14 while the
  /// arm only approaches the mushroom), or leading its rivals by at least `min_margin`. A state
  /// can lead for a clause merely by looking like its start: tra-dependency's "open the drawer"
  /// led by 0.34 at step 5 with the drawer shut. So a lead alone counts only when asked
  /// (--clause-lead): 2, more than any two cosines differ, never. On set D that took 6/60
  /// against 1/60 with a lead of 0.15, and set C held as many sub-goals (policy/RESULTS.md)...
  int done_streak = 3;
  double min_rise = 0.3;
  double min_margin = 2.0;
  /// ...and not before it has been acted on this many steps.
  int min_clause_steps = 5;
  /// A clause still not done after this many steps is left for the next one.
  int clause_step_limit = 80;
};

/// One switch of a chained plan, as the station shows and records it.
struct PlanEvent {
  int step = 0;          ///< the episode's control step it happened before
  int clause = -1;       ///< the clause acted on from then, in the order taken; -1: none left
  std::string text;      ///< that clause, "" when none is left
  std::string reason;    ///< "start", "done" (its outcome ranked first), "step limit"
  std::string left;      ///< the clause it moved on from, "" at the start
  double score = 0.0;    ///< "start": its reachability; "done": its outcome margin over the best rival
};

/// Carries out an InstructionPlan one clause at a time: within a stage the clause its critic
/// rates most reachable first, moving on when the current clause's own outcome ranks first
/// among the rivals (the scene's training instructions, less clauses already done) for
/// `done_streak` steps, risen by `min_rise`, with the hand open, or when it reaches its step
/// limit. When every clause has ended it stays
/// on the last one.
class ClauseChainer final {
 public:
  ClauseChainer(InstructionPlan plan, std::vector<std::string> rivals, ChainOptions options = {});

  /// Call before acting at each control step (`step` counts from 0): the clause to act on now.
  const std::string& step(int step, ClauseCritic& critic);
  /// Whether the last step() moved to another clause (or started the first).
  bool switched() const { return switched_; }
  const std::vector<PlanEvent>& events() const { return events_; }
  const InstructionPlan& plan() const { return plan_; }
  /// The clauses begun so far, in the order taken.
  const std::vector<std::string>& taken() const { return taken_; }
  /// Every clause has ended (done or at its limit).
  bool finished() const { return finished_; }

 private:
  void begin_next(int step, ClauseCritic& critic, const std::string& reason, double score);

  InstructionPlan plan_;
  std::vector<std::string> rivals_;
  ChainOptions options_;
  std::size_t stage_ = 0;
  std::vector<std::string> remaining_;  // of the stage now
  std::vector<std::string> taken_, done_;
  std::string current_;
  int started_at_ = 0;
  int streak_ = 0;
  double baseline_ = 0.0;  // the clause's outcome when it began
  bool has_baseline_ = false;
  bool switched_ = false;
  bool started_ = false;
  bool finished_ = false;
  std::vector<PlanEvent> events_;
};

}  // namespace tra::policy
