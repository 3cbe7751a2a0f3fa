// The `station` executable: one binary for rendering, demonstrations, expert evaluation,
// benchmarks and (from the next issue) the server.

#include <malloc.h>

#include <cstdio>
#include <exception>
#include <iostream>
#include <map>
#include <stdexcept>
#include <string>

#include "bench/bench.h"
#include "cli/commands.h"
#include "policies/policy_serve.h"
#include "sim/base/error.h"

namespace {

struct Command {
  int (*run)(int argc, char** argv);
  const char* summary;
};

const std::map<std::string, Command>& commands() {
  using namespace tra::station;
  static const std::map<std::string, Command> table = {
      {"scenes", {run_scenes, "list the scenes and their objects"}},
      {"tasks", {run_tasks, "list a scene's tasks: --scene S"}},
      {"render", {run_render, "render one frame: --scene S --camera C --size WxH --seed N --out F.png"}},
      {"demos", {run_demos, "expert training data: --scene S --task T|--tasks training|a,b --episodes-per-task N --out DIR [--workers W] [--noise M] [--staged-starts [--staged-by-expert]] [--random-placement] [--arm-starts P] [--no-frames | --cameras a,b] [--resume] [--allow-compositional]"}},
      {"expert-eval", {run_expert_eval, "expert success table: [--scene S] [--task T] [--seeds N] [--physics mujoco|bullet] [--trace]"}},
      {"showcase", {run_showcase, "video + contact sheet of an expert episode: --out DIR [--scene S] [--task T] [--seed N] [--size WxH] [--physics mujoco|bullet]"}},
      {"bench", {run_bench, "simulation, rendering and expert throughput as JSON; --policy: training samples/s against python3-torch and inference latency"}},
      {"index", {run_index, "index an episode folder and count its episodes: --recordings DIR [--rebuild]"}},
      {"replay", {run_replay, "re-simulate an episode and compare every state: EPISODE [--recordings DIR]"}},
      {"export", {run_export, "a robomimic dataset of indexed episodes: --recordings DIR --out DIR [--scene S] [--task T] [--driver D] [--kind K] [--success B]"}},
      {"rescore", {run_rescore, "score recorded episodes again with today's predicates, beside the recorded score: [--recordings DIR] [--scene S] [--task T]"}},
      {"leaderboard", {run_leaderboard, "the arena's leaderboard of a store's judged comparisons (Bradley-Terry with ties, standard errors) as Markdown: [--recordings DIR] [--scene S] [--format markdown|json]"}},
      {"bench-stream", {run_bench_stream, "frames per second to 1 and 8 viewers, key-to-motion latency, as JSON"}},
      {"train", {run_train, "train a policy on recorded demos: --method tra|grif|gcbc|lcbc|awr [--mode state|pixels] --data DIR --steps N --out CKPT [--resume] [--holdout F [--holdout-seed N]]"}},
      {"policy-eval", {run_policy_eval, "a policy's success on single-step tasks from unseen seeds: --policy CKPT [--conditioning language|goal|both] [--seeds N] [--video DIR] [--staged-starts [--staged-by-expert [--random-placement]]] [--expert-stages K]"}},
      {"policy-probe", {run_policy_probe, "which training instructions a policy's language representation puts each multi-step instruction near (cosine of xi): --policy CKPT [--instruction TEXT ... | --paraphrases] [--json F]"}},
      {"policy-serve", {run_policy_serve, "a checkpoint over HTTP for remote stations and scripts: CKPT [--protocol http|openpi] [--host 127.0.0.1] [--port 8000] [--token-file F]; POST /act (OpenVLA), POST /reset + /query (Octo), GET /info; or openpi's WebSocket + GET /healthz"}},
      {"eval", {run_eval, "an evaluation suite in worker processes, every episode recorded, the paper's table with Wilson intervals and Fisher tests: --suite compositional|one-step|training|SCENE:TASK,... --policy CKPT... [--remote-policy openvla|octo:http://HOST:PORT[,name=N] | openpi:ws://HOST:PORT]... --out DIR [--conditioning language|goal|both] [--seeds A-B | --episodes-per-task N] [--workers W] [--instructions task|paraphrases|FILE] [--goal-images FILE] [--video policy|hq|none] [--recordings STORE] [--shard I/N] [--run-id ID] [--resume]; `station eval merge DIR... --out DIR` merges the shards of a run into its table"}},
      {"dds-echo", {run_dds_echo, "print a station's DDS topic as JSON lines: TOPIC (rt/joint_states, rt/ee_pose, rt/camera/over_shoulder/image_raw, rt/camera/wrist/image_raw, rt/station/episode_events) [--count N] [--timeout S] [--dds-domain N] [--dds-interface lo|NAME|any]"}},
      {"dds-send", {run_dds_send, "publish commands to a station over DDS: rt/cmd_vel '{\"linear\": {\"x\": 0.05}}' | rt/gripper_command '{\"data\": 0}' [--count N (0: until killed)] [--rate HZ] [--wait S] [--dds-domain N] [--dds-interface ...]"}},
      {"eval-table", {run_eval_table, "one table of several eval runs, each episode counted once: --run DIR [--run DIR ...] --out DIR"}},
      {"serve", {run_serve, "the live station: [--scene S] [--port P] [--token-file F] [--recordings DIR] [--policy CKPT]... [--remote-policy openvla|octo:http://HOST:PORT[,name=N] | openpi:ws://HOST:PORT]... [--eval-workers N] [--eval-slurm DIR [--eval-shards N]]"}},
  };
  return table;
}

void usage(std::FILE* out) {
  std::fprintf(out, "usage: station COMMAND [flags]\n\ncommands:\n");
  for (const auto& [name, command] : commands()) {
    std::fprintf(out, "  %-12s %s\n", name.c_str(), command.summary);
  }
}

}  // namespace

int main(int argc, char** argv) {
  // torch frees and re-maps its step-sized buffers on every training step under glibc's
  // defaults: keeping them mapped took pixels training from about 180 to 600 samples/s
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "help") {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const auto it = commands().find(argv[1]);
  if (it == commands().end()) {
    std::fprintf(stderr, "station: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return 2;
  }
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::printf("usage: station %s: %s\n", argv[1], it->second.summary);
      return 0;
    }
  }
  try {
    return it->second.run(argc, argv);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "station %s: %s\n", argv[1], e.what());
    return 2;
  } catch (const tra::sim::InputError& e) {
    std::fprintf(stderr, "station %s: %s\n", argv[1], e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "station %s: error: %s\n", argv[1], e.what());
    return 1;
  }
}
