#pragma once
// `station policy-serve`: a checkpoint served over HTTP (cli/commands.h says how a command reads
// argv and fails).

namespace tra::station {

/// `station policy-serve CKPT [--protocol http|openpi] [--host H] [--port P]`: the checkpoint
/// over HTTP, or over openpi's WebSocket protocol (docs/api.md, "Remote policies" and "openpi");
/// runs until killed.
int run_policy_serve(int argc, char** argv);

}  // namespace tra::station
