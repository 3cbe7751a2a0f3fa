#include "policies/connection_test.h"

#include <algorithm>
#include <stdexcept>

#include "policies/remote_policy.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"

namespace tra::station {

nlohmann::json test_remote_policy(const std::string& spec, const std::string& scene, std::chrono::milliseconds limit) {
  RemotePolicyOptions options = parse_remote_policy(spec);
  options.timeout = std::min(options.timeout, limit);
  options.retries = 0;
  sim::World world(sim::load_scene(scene));
  world.reset(0);
  try {
    const auto policy = remote_policy(options);
    const auto started = std::chrono::steady_clock::now();
    policy->condition_on_instruction("test the connection");
    const sim::Action action = policy->act(world);
    const double latency_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
    return {{"ok", true},
            {"spec", spec},
            {"name", options.name},
            {"protocol", options.protocol},
            {"latency_ms", latency_ms},
            {"action", std::vector<double>(action.begin(), action.end())}};
  } catch (const std::exception& e) {
    return {{"ok", false}, {"spec", spec}, {"name", options.name}, {"error", e.what()}};
  }
}

}  // namespace tra::station
