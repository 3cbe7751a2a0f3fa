#pragma once

#include <string>
#include <vector>

namespace tra::station::eval {

/// One task of an evaluation suite.
struct SuiteTask {
  std::string scene;
  std::string task;
  /// The paper's evaluation set ("A one-step", "B task concatenation", "C semantic
  /// generalisation", "D tasks with dependency"), or "training" for a single-step task.
  std::string set;
  bool compositional = false;
  std::string instruction;
  std::vector<std::string> paraphrases;
};

/// The tasks `names` stand for, in order and without repeats:
/// - `compositional`: the paper's table, set A's three one-step tasks of the drawer scene and
///   the compositional tasks of sets B, C and D, scene by scene as the paper lists them;
/// - `one-step`: set A alone;
/// - `training`: every single-step task of every scene;
/// - `SCENE:TASK`, or a bare task id that only one scene has.
/// Throws sim::InputError naming an unknown suite, scene or task (listing the choices) or a
/// bare task id that several scenes share (naming them).
std::vector<SuiteTask> resolve_suite(const std::vector<std::string>& names);

}  // namespace tra::station::eval
