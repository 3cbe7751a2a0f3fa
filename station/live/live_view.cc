#include "live/live_view.h"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "base/clock.h"
#include "live/jpeg.h"
#include "sim/physics/world.h"

namespace tra::station {

namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

std::string frame_message(const std::string& header_json, const std::string& jpeg) {
  const auto n = static_cast<std::uint32_t>(header_json.size());
  std::string message;
  message.reserve(4 + header_json.size() + jpeg.size());
  for (int shift = 0; shift < 32; shift += 8) message.push_back(static_cast<char>((n >> shift) & 0xff));
  message += header_json;
  message += jpeg;
  return message;
}

struct LiveView::Impl {
  LiveViewOptions options;
  FrameCallback on_frame;
  std::function<bool()> has_viewers;
  std::function<void(const StateSnapshot&)> observer;

  mutable std::mutex mutex;
  std::condition_variable wake;
  std::optional<StateSnapshot> pending;
  bool stopping = false;
  std::deque<Clock::time_point> recent_frames;
  std::string egl_description;
  std::thread thread;

  // render-thread state
  std::shared_ptr<const mjModel> model;
  sim::DataPtr data;
  std::unique_ptr<sim::Renderer> renderer;
  bool context_tried = false;  // brought up once before any viewer came
  sim::Image image;
  std::int64_t sequence = 0;

  void run() {
    Clock::time_point next_frame = Clock::now();
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / options.max_fps));
    for (;;) {
      StateSnapshot snapshot;
      {
        std::unique_lock lock(mutex);
        wake.wait(lock, [&] { return stopping || pending.has_value(); });
        if (stopping) return;
        snapshot = std::move(*pending);
        pending.reset();
      }
      try {
        // the context comes up with the first snapshot, watched or not, so that /api/health
        // names the EGL platform from the start; frames are drawn only for viewers
        if (!has_viewers()) {
          if (!context_tried) {
            context_tried = true;
            adopt_model(snapshot.model);
          }
          continue;
        }
        render_and_send(snapshot);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "station: live view: %s\n", e.what());
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
      }
      // cap the frame rate; a snapshot published meanwhile waits in `pending`
      next_frame = std::max(next_frame + period, Clock::now());
      std::unique_lock lock(mutex);
      wake.wait_until(lock, next_frame, [&] { return stopping; });
      if (stopping) return;
    }
  }

  // the model is adopted only once its renderer exists: a failed context leaves none, and the
  // next snapshot tries again
  void adopt_model(const std::shared_ptr<const mjModel>& next) {
    renderer.reset();
    model.reset();
    // the main camera's frames, and the wrist camera's at half that size but 16x16 at least
    sim::RendererOptions sized = options.renderer;
    sized.fit_image(options.width, options.height).fit_image(16, 16);
    renderer = std::make_unique<sim::Renderer>(next.get(), sized);
    data.reset(mj_makeData(next.get()));
    model = next;
    std::lock_guard lock(mutex);
    egl_description = renderer->description();
  }

  void render_and_send(const StateSnapshot& snapshot) {
    if (snapshot.model != model) adopt_model(snapshot.model);
    mjData* d = data.get();
    load_snapshot(snapshot, d);

    ++sequence;
    const bool with_wrist = sequence % 2 == 1;
    for (std::size_t slot = 0; slot < kLiveCameras.size(); ++slot) {
      if (slot == 1 && !with_wrist) continue;
      const int w = slot == 0 ? options.width : std::max(16, options.width / 2);
      const int h = slot == 0 ? options.height : std::max(16, options.height / 2);
      renderer->render_into(d, kLiveCameras[slot], w, h, image);
      const std::string jpeg = encode_jpeg(image, options.jpeg_quality);
      const nlohmann::json header = {
          {"camera", kLiveCameras[slot]}, {"seq", sequence},
          {"width", w}, {"height", h},
          {"sim_step", snapshot.step}, {"sim_time_s", snapshot.time_s},
          {"ee", snapshot.ee_m}, {"gripper", snapshot.gripper},
          {"cmd_seq", snapshot.cmd_seq}, {"captured_ms", snapshot.captured_ms},
          {"sent_ms", wall_clock_ms()}};
      on_frame(slot, std::make_shared<const std::string>(frame_message(header.dump(), jpeg)));
    }
    std::lock_guard lock(mutex);
    const auto now = Clock::now();
    recent_frames.push_back(now);
    while (!recent_frames.empty() && now - recent_frames.front() > std::chrono::seconds(1)) {
      recent_frames.pop_front();
    }
  }
};

LiveView::LiveView(LiveViewOptions options, FrameCallback on_frame,
                   std::function<bool()> has_viewers)
    : impl_(std::make_unique<Impl>()) {
  if (options.width < 1 || options.height < 1 || options.width > kMaxStreamWidth ||
      options.height > kMaxStreamHeight) {
    throw std::invalid_argument("live view: stream size " + std::to_string(options.width) + "x" +
                                std::to_string(options.height) + ": at most " +
                                std::to_string(kMaxStreamWidth) + "x" +
                                std::to_string(kMaxStreamHeight) + ", at least 1x1");
  }
  impl_->options = std::move(options);
  impl_->on_frame = std::move(on_frame);
  impl_->has_viewers = std::move(has_viewers);
  impl_->thread = std::thread([this] { impl_->run(); });
}

LiveView::~LiveView() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

void load_snapshot(const StateSnapshot& snapshot, mjData* d) {
  const mjModel* m = snapshot.model.get();
  mju_copy(d->qpos, snapshot.qpos.data(), m->nq);
  if (m->nmocap > 0) {
    mju_copy(d->mocap_pos, snapshot.mocap_pos.data(), 3 * m->nmocap);
    mju_copy(d->mocap_quat, snapshot.mocap_quat.data(), 4 * m->nmocap);
  }
  d->time = snapshot.time_s;
  // positions, centres of mass (for target-tracking cameras) and cameras: what drawing needs
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_camlight(m, d);
}

void LiveView::set_snapshot_observer(std::function<void(const StateSnapshot&)> observer) {
  impl_->observer = std::move(observer);
}

void LiveView::publish(StateSnapshot snapshot) {
  if (impl_->observer) impl_->observer(snapshot);
  {
    std::lock_guard lock(impl_->mutex);
    impl_->pending = std::move(snapshot);
  }
  impl_->wake.notify_one();
}

double LiveView::fps() const {
  std::lock_guard lock(impl_->mutex);
  if (impl_->recent_frames.size() < 2) return static_cast<double>(impl_->recent_frames.size());
  const double span = std::chrono::duration<double>(Clock::now() - impl_->recent_frames.front()).count();
  return span > 0 ? static_cast<double>(impl_->recent_frames.size()) / std::max(span, 1.0) : 0.0;
}

std::string LiveView::egl_description() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->egl_description;
}

const LiveViewOptions& LiveView::options() const { return impl_->options; }

}  // namespace tra::station
