#pragma once
// The benchmarks' commands (cli/commands.h says how a command reads argv and fails).

namespace tra::station {

/// `station bench [--quick] [--policy ... | --eval ...]`: simulation, rendering and expert
/// throughput, the trainer against python3-torch, or evaluation episodes per hour, as JSON.
int run_bench(int argc, char** argv);
/// `station bench-stream [--quick]`: frames per second to 1 and 8 viewers and key-to-motion
/// latency of a station it starts, as JSON.
int run_bench_stream(int argc, char** argv);

}  // namespace tra::station
