#pragma once

#include <string>

#include "sim/episodes/episode.h"

namespace tra::station {

/// Why a failed episode failed, as evaluation tables count it: the first unmet sub-goal's
/// explanation without its parenthesised measurements (or the sub-goal's description),
/// "simulation error", or "not settled long enough" when every sub-goal is met but not for
/// long enough.
std::string failure_reason(const sim::EpisodeResult& episode);

// Each subcommand (these, bench/bench.h's and policies/policy_serve.h's) parses argv from index 2 and returns the process exit code. Bad flags throw
// std::invalid_argument, bad scene or task input tra::sim::InputError; main reports them.
int run_scenes(int argc, char** argv);
int run_tasks(int argc, char** argv);
int run_render(int argc, char** argv);
int run_demos(int argc, char** argv);
int run_expert_eval(int argc, char** argv);
int run_showcase(int argc, char** argv);
int run_index(int argc, char** argv);
int run_replay(int argc, char** argv);
int run_export(int argc, char** argv);
int run_rescore(int argc, char** argv);
/// `station leaderboard [--recordings STORE] [--scene S] [--format markdown|json]`: the arena's
/// Bradley-Terry leaderboard of a store's judged comparisons.
int run_leaderboard(int argc, char** argv);
int run_serve(int argc, char** argv);
int run_train(int argc, char** argv);
int run_policy_eval(int argc, char** argv);
/// `station policy-probe --policy CKPT [--instruction TEXT ...] [--paraphrases] [--json F]`: how
/// close each multi-step task's instruction (or each sentence given) lies to each training
/// task's instruction in the policy's language representation xi, as a Markdown table.
int run_policy_probe(int argc, char** argv);
int run_eval(int argc, char** argv);
/// `station dds-echo TOPIC [--count N] [--timeout S]`: a station topic's samples as JSON lines.
int run_dds_echo(int argc, char** argv);
/// `station dds-send TOPIC JSON [--count N] [--rate HZ]`: commands to a station over DDS.
int run_dds_send(int argc, char** argv);
/// `station eval-table --run DIR... --out DIR`: one table of several eval runs' episodes (each
/// counted once: two runs holding the same checkpoint, task, conditioning and seed are refused).
int run_eval_table(int argc, char** argv);

}  // namespace tra::station
