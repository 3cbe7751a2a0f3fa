#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/arena.h"
#include "eval/jobs.h"
#include "live/goal_gallery.h"
#include "live/session.h"
#include "store/index.h"

namespace tra::station {

struct ServerOptions {
  std::string host = "127.0.0.1";
  /// 0 picks a free port (see Server::port()).
  std::uint16_t port = 8080;
  /// When not empty, only a client that presents it may control or change anything.
  std::string token;
  /// Host names answered beside the loopback names, IP literals, the machine's name and `host`
  /// (HostAllowList); a request for any other gets 403.
  std::vector<std::string> allowed_hosts;
  /// Said in /api/health's `warnings`: the station listens off loopback without a token, as
  /// `--no-token` asked.
  bool open_off_loopback = false;
  /// The built web UI to serve at `/`.
  std::filesystem::path web_dir;
  /// Largest request body and WebSocket message accepted from a client, bytes.
  std::size_t max_message_bytes = 64 * 1024;
  /// A request's headers must arrive within this of its first byte (or of the connection's
  /// opening), its body within `body_timeout` of its headers; a kept-alive connection may wait
  /// `idle_timeout` for its next request. Past any of them the connection is closed.
  std::chrono::milliseconds header_timeout{10'000};
  std::chrono::milliseconds body_timeout{30'000};
  std::chrono::milliseconds idle_timeout{60'000};
  /// A WebSocket peer that sends nothing, not even the pong to the ping sent halfway, for this
  /// long is dropped.
  std::chrono::milliseconds websocket_timeout{30'000};
  /// Open connections (HTTP and WebSocket together); one more gets 503 and is closed.
  int max_connections = 256;
  /// Open connections from one remote address; one more from it gets 503 and is closed, so
  /// that one client cannot hold every slot.
  int max_connections_per_address = 64;
  /// With both: HTTPS and WSS on the port, from this PEM certificate chain and private key.
  std::filesystem::path tls_cert, tls_key;
};

/// A checkpoint the station loaded, as `GET /api/policies` lists it.
struct PolicyListing {
  std::string id;
  /// The listing's JSON: what the checkpoint says of itself and what it can be conditioned on.
  nlohmann::json description;
  /// The training run's `<checkpoint stem>.metrics.jsonl` beside the checkpoint; served while it
  /// exists (a run still training appends to it).
  std::filesystem::path metrics;
};

/// What the server serves and forwards to: the episode store, the goal gallery, the session's
/// command queue, a few facts for /api/health and the loaded policies.
struct ServerServices {
  EpisodeIndex& index;
  GoalGallery& goals;
  /// Queues a command for the session; false when it is refused (the queue is full).
  std::function<bool(SessionCommand)> submit;
  /// Extra fields for /api/health and the WebSocket `welcome` (scene, stream, policy, ...).
  std::function<nlohmann::json()> describe;
  std::vector<PolicyListing> policies;
  /// The evaluation queue and the arena (/api/jobs, /api/arena, /api/leaderboard); null: none.
  eval::JobQueue* jobs = nullptr;
  eval::Arena* arena = nullptr;
  /// The policies, checkpoints and remote, that a job or a comparison may run.
  std::vector<eval::StationPolicy> station_policies{};
};

/// The station's HTTP and WebSocket server (Boost.Beast over Asio), as documented in docs/api.md:
/// static files, the REST API, and `/ws` with binary frames and JSON events and commands.
/// Each viewer's outgoing frames wait in one slot per camera where the newest frame replaces an
/// unsent one, so a slow viewer never delays the simulation or other viewers.
/// Not copyable. broadcast_frame, send_event, viewer_count and stop are thread-safe.
class Server final {
 public:
  /// Binds and listens; throws std::runtime_error naming host:port when it cannot, and
  /// std::invalid_argument naming a TLS file that does not load.
  Server(ServerOptions options, ServerServices services);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The port listened on (the chosen one when options.port was 0).
  std::uint16_t port() const;
  /// "https" with TLS, else "http".
  std::string scheme() const;
  /// Serves on the calling thread until stop() (or SIGINT / SIGTERM when `handle_signals`).
  void run(bool handle_signals = true);
  void stop();

  /// Queues a frame message for every viewer, replacing any unsent frame of the same slot.
  void broadcast_frame(std::size_t slot, std::shared_ptr<const std::string> message);
  /// Sends a JSON event to one viewer, or to all when `viewer` is 0.
  void send_event(int viewer, std::string json);
  /// WebSocket viewers connected now (local viewers are not counted).
  int viewer_count() const;

  /// A viewer inside this process (the DDS bridge). It gets every event a WebSocket viewer gets,
  /// through `on_text` on the server's thread (no frames), and its commands pass the same checks
  /// and control lock; it counts as holding the token, since the operator started it. Returns
  /// its id. Thread-safe, as are local_command and leave_local_viewer.
  int join_local_viewer(std::string name, std::function<void(std::shared_ptr<const std::string>)> on_text);
  /// A command from a local viewer, as JSON text (docs/api.md's client messages).
  void local_command(int viewer, std::string text);
  /// The local viewer leaves; a control lock it held is released.
  void leave_local_viewer(int viewer);

  /// The implementation (public only so that server.cc's connection classes can name it).
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station
