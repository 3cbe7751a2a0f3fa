#pragma once
// `station policy-serve`: a checkpoint served over HTTP (cli/commands.h says how a command reads
// argv and fails).

namespace tra::station {

/// `station policy-serve CKPT [--host H] [--port P]`: the checkpoint over HTTP (docs/api.md,
/// "Remote policies"); runs until killed.
int run_policy_serve(int argc, char** argv);

}  // namespace tra::station
