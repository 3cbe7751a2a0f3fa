#include "sim/episodes/episode_file.h"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <future>
#include <limits>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/episodes/episode_start_json.h"
#include "sim/physics/world.h"
#include "sim/tasks/progress_json.h"

namespace tra::sim {
namespace {

namespace fs = std::filesystem;

static_assert(sizeof(Action) == 7 * sizeof(double) && sizeof(Proprio) == 7 * sizeof(double),
              "actions and proprio are written as contiguous [T, 7] arrays");

// level 1 gives most of deflate's size gain on rendered frames at a fraction of its time
constexpr int kDeflateLevel = 1;
constexpr hsize_t kAnyExtent = std::numeric_limits<hsize_t>::max();

// HDF5 prints its error stack to stderr unless told not to; our exceptions carry the reason.
// The setting is per thread in a thread-safe build, so every entry point calls this.
void silence_hdf5_errors() {
  thread_local const bool silenced = H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0;
  (void)silenced;
}

// the most specific message on HDF5's error stack, e.g. "truncated file: eof = 4096, ..."
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned depth, const H5E_error2_t* error, void* out) -> herr_t {
        if (depth == 0 && error->desc != nullptr) *static_cast<std::string*>(out) = error->desc;
        return 0;
      },
      &reason);
  // the POSIX driver's text carries a timestamp, a buffer address and byte counts around the
  // system's own message: keep what failed and why ("file write failed: No space left on device")
  const std::string marker = "error message = '";
  const std::size_t message = reason.find(marker);
  if (message != std::string::npos) {
    const std::size_t begin = message + marker.size();
    const std::size_t end = reason.find('\'', begin);
    const std::string what = reason.substr(0, reason.find(':'));
    if (end != std::string::npos) reason = what + ": " + reason.substr(begin, end - begin);
  }
  return reason;
}

// owns one HDF5 identifier (file, group, dataset, dataspace, datatype, attribute, property list)
class Handle final {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), close_(closer) {}
  Handle(Handle&& other) noexcept
      : id_(std::exchange(other.id_, H5I_INVALID_HID)), close_(other.close_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      close();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      close_ = other.close_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { close(); }

  hid_t get() const { return id_; }
  /// Closes now and reports HDF5's status (closing a file flushes it).
  herr_t close() {
    const herr_t status = id_ >= 0 ? close_(id_) : 0;
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

// names the file in every error: "episode file 'x.h5': <problem> (<HDF5's reason>)"
class FileContext final {
 public:
  FileContext(std::string kind, const fs::path& path)
      : name_(std::move(kind) + " '" + path.string() + "'") {}

  // the same file, errors naming a part of it too: "dataset file 'x.h5': demo_2: <problem>"
  FileContext within(const std::string& part) const {
    FileContext part_ctx = *this;
    part_ctx.name_ += ": " + part;
    return part_ctx;
  }

  [[noreturn]] void fail(const std::string& problem) const {
    throw InputError(name_ + ": " + problem);
  }
  // the reason must be read before any other HDF5 call clears the stack
  [[noreturn]] void fail_hdf5(const std::string& problem) const {
    const std::string reason = hdf5_reason();
    fail(reason.empty() ? problem : problem + " (" + reason + ")");
  }
  Handle check(hid_t id, Handle::Closer close, const std::string& what) const {
    if (id < 0) fail_hdf5(what);
    return Handle(id, close);
  }
  void check(herr_t status, const std::string& what) const {
    if (status < 0) fail_hdf5(what);
  }

 private:
  std::string name_;
};

template <typename T>
struct H5Types;
template <>
struct H5Types<double> {
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};
template <>
struct H5Types<std::int64_t> {
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
};
template <>
struct H5Types<std::uint64_t> {
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static hid_t file() { return H5T_STD_U64LE; }
};
template <>
struct H5Types<std::uint8_t> {
  static hid_t memory() { return H5T_NATIVE_UINT8; }
  static hid_t file() { return H5T_STD_U8LE; }
};

// the values of T rows of 7 as one [T, 7] array (null when there are none)
const double* flat(const std::vector<std::array<double, 7>>& rows) {
  return rows.empty() ? nullptr : rows.front().data();
}
double* flat(std::vector<std::array<double, 7>>& rows) {
  return rows.empty() ? nullptr : rows.front().data();
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string out = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    out += (i ? ", " : "") + (dims[i] == kAnyExtent ? std::string("*") : std::to_string(dims[i]));
  }
  return out + "]";
}

Handle simple_space(const FileContext& ctx, const std::vector<hsize_t>& dims,
                    const std::vector<hsize_t>& max_dims = {}) {
  return ctx.check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(),
                                    max_dims.empty() ? nullptr : max_dims.data()),
                   H5Sclose, "cannot create a dataspace");
}

Handle scalar_space(const FileContext& ctx) {
  return ctx.check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a dataspace");
}

// UTF-8, null-padded, exactly as long as the text (at least one byte: HDF5 has no empty type)
Handle text_type(const FileContext& ctx, std::size_t bytes) {
  Handle type = ctx.check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create a string type");
  ctx.check(H5Tset_size(type.get(), std::max<std::size_t>(1, bytes)), "cannot size a string type");
  ctx.check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot set a string type's encoding");
  ctx.check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "cannot set a string type's padding");
  return type;
}

// ---- writing ------------------------------------------------------------------------------

Handle create_group(const FileContext& ctx, hid_t parent, const std::string& name) {
  return ctx.check(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Gclose, "cannot create group '" + name + "'");
}

template <typename T>
void write_attribute(const FileContext& ctx, hid_t loc, const char* name, T value) {
  const Handle space = scalar_space(ctx);
  const Handle attribute =
      ctx.check(H5Acreate2(loc, name, H5Types<T>::file(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose, std::string("cannot create attribute '") + name + "'");
  ctx.check(H5Awrite(attribute.get(), H5Types<T>::memory(), &value),
            std::string("cannot write attribute '") + name + "'");
}

void write_text_attribute(const FileContext& ctx, hid_t loc, const char* name,
                          std::string_view text) {
  const Handle type = text_type(ctx, text.size());
  const Handle space = scalar_space(ctx);
  const Handle attribute =
      ctx.check(H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                std::string("cannot create attribute '") + name + "'");
  std::string padded(text);
  padded.resize(std::max<std::size_t>(1, text.size()), '\0');
  ctx.check(H5Awrite(attribute.get(), type.get(), padded.data()),
            std::string("cannot write attribute '") + name + "'");
}

template <typename T>
void write_dataset(const FileContext& ctx, hid_t loc, const std::string& name,
                   const std::vector<hsize_t>& dims, const T* data) {
  const Handle space = simple_space(ctx, dims);
  const Handle dataset = ctx.check(H5Dcreate2(loc, name.c_str(), H5Types<T>::file(), space.get(),
                                              H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                                   H5Dclose, "cannot create dataset '" + name + "'");
  if (H5Sget_simple_extent_npoints(space.get()) == 0) return;
  ctx.check(H5Dwrite(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
            "cannot write dataset '" + name + "'");
}

// an image dataset: [frames..., H, W, 3] with one deflated chunk per frame
Handle create_image_dataset(const FileContext& ctx, hid_t loc, const std::string& name,
                            const std::vector<hsize_t>& dims) {
  std::vector<hsize_t> chunk = dims;
  std::vector<hsize_t> max_dims = dims;
  // a leading frame axis may be empty (an episode of 0 steps); a chunk may exceed only an
  // unlimited extent
  if (dims.size() == 4) {
    chunk[0] = 1;
    max_dims[0] = H5S_UNLIMITED;
  }
  const Handle space = simple_space(ctx, dims, max_dims);
  const Handle properties =
      ctx.check(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create dataset properties");
  ctx.check(H5Pset_chunk(properties.get(), static_cast<int>(chunk.size()), chunk.data()),
            "cannot chunk dataset '" + name + "'");
  ctx.check(H5Pset_deflate(properties.get(), static_cast<unsigned>(kDeflateLevel)),
            "cannot compress dataset '" + name + "'");
  return ctx.check(H5Dcreate2(loc, name.c_str(), H5T_STD_U8LE, space.get(), H5P_DEFAULT,
                              properties.get(), H5P_DEFAULT),
                   H5Dclose, "cannot create dataset '" + name + "'");
}

// Deflates frames into the zlib streams HDF5's deflate filter reads, reusing one stream: the
// filter itself sets a stream up per chunk, which costs as much as compressing a small frame, and
// a frame shared by obs and next_obs is compressed once.
class FrameCompressor final {
 public:
  explicit FrameCompressor(const FileContext& ctx) : ctx_(ctx) {
    if (deflateInit(&stream_, kDeflateLevel) != Z_OK) ctx_.fail("cannot set up zlib");
  }
  ~FrameCompressor() { deflateEnd(&stream_); }
  FrameCompressor(const FrameCompressor&) = delete;
  FrameCompressor& operator=(const FrameCompressor&) = delete;

  std::vector<std::uint8_t> compress(const Image& image) {
    std::vector<std::uint8_t> out(deflateBound(&stream_, image.rgb.size()));
    deflateReset(&stream_);
    stream_.next_in = const_cast<Bytef*>(image.rgb.data());  // zlib's API is not const
    stream_.avail_in = static_cast<uInt>(image.rgb.size());
    stream_.next_out = out.data();
    stream_.avail_out = static_cast<uInt>(out.size());
    if (deflate(&stream_, Z_FINISH) != Z_STREAM_END) ctx_.fail("cannot compress a frame");
    out.resize(stream_.total_out);
    return out;
  }

 private:
  const FileContext& ctx_;
  z_stream stream_{};
};

using CompressedFrame = std::vector<std::uint8_t>;

// frames [first, first + count) of a camera as [count, H, W, 3], one chunk per frame
void write_frames(const FileContext& ctx, hid_t loc, const std::string& name,
                  const std::vector<CompressedFrame>& chunks, std::size_t first, std::size_t count,
                  hsize_t height, hsize_t width) {
  const Handle dataset = create_image_dataset(ctx, loc, name, {count, height, width, 3});
  for (std::size_t i = 0; i < count; ++i) {
    const hsize_t offset[4] = {i, 0, 0, 0};
    const CompressedFrame& chunk = chunks[first + i];
    ctx.check(H5Dwrite_chunk(dataset.get(), H5P_DEFAULT, 0, offset, chunk.size(), chunk.data()),
              "cannot write frame " + std::to_string(i) + " of '" + name + "'");
  }
}

// one image as [H, W, 3] in a single chunk
void write_image(const FileContext& ctx, hid_t loc, const std::string& name,
                 const CompressedFrame& chunk, hsize_t height, hsize_t width) {
  const Handle dataset = create_image_dataset(ctx, loc, name, {height, width, 3});
  const hsize_t offset[3] = {0, 0, 0};
  ctx.check(H5Dwrite_chunk(dataset.get(), H5P_DEFAULT, 0, offset, chunk.size(), chunk.data()),
            "cannot write dataset '" + name + "'");
}


void write_summary_attributes(const FileContext& ctx, hid_t demo, const EpisodeSummary& s) {
  write_attribute(ctx, demo, "num_samples", static_cast<std::int64_t>(s.steps));
  write_text_attribute(ctx, demo, "format", kEpisodeFormat);
  write_text_attribute(ctx, demo, "id", s.id);
  write_text_attribute(ctx, demo, "scene", s.scene);
  write_text_attribute(ctx, demo, "task", s.task);
  write_text_attribute(ctx, demo, "instruction", s.instruction);
  write_text_attribute(ctx, demo, "driver", s.driver);
  write_text_attribute(ctx, demo, "checkpoint", s.checkpoint);
  write_text_attribute(ctx, demo, "conditioning", s.conditioning);
  write_text_attribute(ctx, demo, "kind", s.kind);
  if (!s.suite_run.empty()) write_text_attribute(ctx, demo, "suite_run", s.suite_run);
  if (!s.plan.empty()) write_text_attribute(ctx, demo, "plan", s.plan);
  write_attribute(ctx, demo, "seed", s.seed);
  write_text_attribute(ctx, demo, "started_at", s.started_at);
  write_attribute(ctx, demo, "wall_s", s.wall_s);
  write_attribute(ctx, demo, "steps", static_cast<std::int64_t>(s.steps));
  write_text_attribute(ctx, demo, "progress", nlohmann::json(s.progress).dump());
  if (!s.scored) write_attribute(ctx, demo, "scored", static_cast<std::uint8_t>(0));
  write_attribute(ctx, demo, "predicate_version", static_cast<std::int64_t>(s.predicate_version));
  if (s.error) write_text_attribute(ctx, demo, "error", *s.error);
  write_attribute(ctx, demo, "has_goal_image", static_cast<std::uint8_t>(s.has_goal_image));
  write_text_attribute(ctx, demo, "cameras", nlohmann::json(s.cameras).dump());
  write_attribute(ctx, demo, "frame_width", static_cast<std::int64_t>(s.frame_width));
  write_attribute(ctx, demo, "frame_height", static_cast<std::int64_t>(s.frame_height));
  write_attribute(ctx, demo, "control_hz", s.control_hz);
  write_text_attribute(ctx, demo, "physics", s.physics);
  write_text_attribute(ctx, demo, "start", nlohmann::json(s.start).dump());
}

void write_demo(const FileContext& ctx, hid_t data, const std::string& name,
                const EpisodeRecord& record) {
  const EpisodeSummary& s = record.summary;
  const auto steps = static_cast<std::size_t>(s.steps);
  const auto state_size = static_cast<hsize_t>(record.states.front().values.size());
  const Handle demo = create_group(ctx, data, name);
  write_summary_attributes(ctx, demo.get(), s);

  write_dataset(ctx, demo.get(), "actions", {steps, 7}, flat(record.actions));
  std::vector<double> states;
  states.reserve(steps * state_size);
  for (std::size_t t = 0; t < steps; ++t) {
    states.insert(states.end(), record.states[t].values.begin(), record.states[t].values.end());
  }
  write_dataset(ctx, demo.get(), "states", {steps, state_size}, states.data());
  write_dataset(ctx, demo.get(), "final_state", {state_size}, record.states.back().values.data());

  const std::size_t sub_goals = s.progress.sub_goals.size();
  std::vector<std::uint8_t> met;
  met.reserve((steps + 1) * sub_goals);
  for (const auto& row : record.sub_goals_met) met.insert(met.end(), row.begin(), row.end());
  write_dataset(ctx, demo.get(), "sub_goals_met", {steps + 1, sub_goals}, met.data());
  const std::vector<double> rewards = episode_rewards(record);
  std::vector<std::uint8_t> dones(steps, 0);
  if (steps > 0) dones.back() = 1;
  write_dataset(ctx, demo.get(), "rewards", {steps}, rewards.data());
  write_dataset(ctx, demo.get(), "dones", {steps}, dones.data());
  write_dataset(ctx, demo.get(), "step_wall_s", {steps}, record.step_wall_s.data());

  const Handle obs = create_group(ctx, demo.get(), "obs");
  const Handle next_obs = create_group(ctx, demo.get(), "next_obs");
  const Handle final_obs = create_group(ctx, demo.get(), "final_obs");
  write_dataset(ctx, obs.get(), "proprio", {steps, 7}, flat(record.proprio));
  write_dataset(ctx, next_obs.get(), "proprio", {steps, 7},
                steps > 0 ? record.proprio[1].data() : nullptr);
  write_dataset(ctx, final_obs.get(), "proprio", {7}, record.proprio.back().data());
  if (!record.object_states.empty() && !record.object_states.front().empty()) {
    const std::size_t width = record.object_states.front().size();
    std::vector<double> objects;
    objects.reserve((steps + 1) * width);
    for (const auto& row : record.object_states) objects.insert(objects.end(), row.begin(), row.end());
    write_dataset(ctx, obs.get(), "object", {steps, width}, objects.data());
    write_dataset(ctx, next_obs.get(), "object", {steps, width},
                  steps > 0 ? objects.data() + width : nullptr);
    write_dataset(ctx, final_obs.get(), "object", {width}, record.object_states.back().data());
  }
  // compression is most of a write's time: one thread per camera
  std::vector<std::future<std::vector<CompressedFrame>>> compressed;
  for (const auto& [camera, frames] : record.frames) {
    compressed.push_back(std::async(std::launch::async, [&ctx, &images = frames] {
      FrameCompressor compressor(ctx);
      std::vector<CompressedFrame> chunks;
      for (const Image& frame : images) chunks.push_back(compressor.compress(frame));
      return chunks;
    }));
  }
  const auto height = static_cast<hsize_t>(s.frame_height);
  const auto width = static_cast<hsize_t>(s.frame_width);
  std::size_t camera_index = 0;
  for (const auto& [camera, frames] : record.frames) {
    const std::vector<CompressedFrame> chunks = compressed[camera_index++].get();
    const std::string dataset = camera + "_image";
    write_frames(ctx, obs.get(), dataset, chunks, 0, steps, height, width);
    write_frames(ctx, next_obs.get(), dataset, chunks, 1, steps, height, width);
    write_image(ctx, final_obs.get(), dataset, chunks.back(), height, width);
  }
  if (const auto& goal = record.goal_image) {
    write_image(ctx, demo.get(), "goal_image", FrameCompressor(ctx).compress(*goal),
                static_cast<hsize_t>(goal->height), static_cast<hsize_t>(goal->width));
  }
}

void fsync_path(const fs::path& path, int flags, const std::string& what, const FileContext& ctx) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) ctx.fail("cannot open " + what + " to flush it: " + std::strerror(errno));
  const bool synced = ::fsync(fd) == 0;
  const int saved_errno = errno;
  ::close(fd);
  if (!synced) ctx.fail("cannot flush " + what + " to disk: " + std::strerror(saved_errno));
}

// ---- reading ------------------------------------------------------------------------------

Handle open_episode_file(const FileContext& ctx, const fs::path& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) ctx.fail("no such file");
  return ctx.check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
                   "not a readable HDF5 file");
}

Handle open_group(const FileContext& ctx, hid_t loc, const std::string& name) {
  if (H5Lexists(loc, name.c_str(), H5P_DEFAULT) <= 0) ctx.fail("no group '" + name + "'");
  return ctx.check(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), H5Gclose,
                   "cannot open group '" + name + "'");
}

Handle open_attribute(const FileContext& ctx, hid_t loc, const char* name) {
  if (H5Aexists(loc, name) <= 0) ctx.fail(std::string("missing attribute '") + name + "'");
  Handle attribute = ctx.check(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose,
                               std::string("cannot open attribute '") + name + "'");
  const Handle space = ctx.check(H5Aget_space(attribute.get()), H5Sclose,
                                 std::string("cannot read attribute '") + name + "'");
  if (H5Sget_simple_extent_npoints(space.get()) != 1) {
    ctx.fail(std::string("attribute '") + name + "' is not a single value");
  }
  return attribute;
}

template <typename T>
T read_attribute(const FileContext& ctx, hid_t loc, const char* name) {
  const Handle attribute = open_attribute(ctx, loc, name);
  const Handle type = ctx.check(H5Aget_type(attribute.get()), H5Tclose,
                                std::string("cannot read attribute '") + name + "'");
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_INTEGER && type_class != H5T_FLOAT) {
    ctx.fail(std::string("attribute '") + name + "' is not a number");
  }
  T value{};
  ctx.check(H5Aread(attribute.get(), H5Types<T>::memory(), &value),
            std::string("cannot read attribute '") + name + "'");
  return value;
}

std::string read_text_attribute(const FileContext& ctx, hid_t loc, const char* name) {
  const Handle attribute = open_attribute(ctx, loc, name);
  const Handle type = ctx.check(H5Aget_type(attribute.get()), H5Tclose,
                                std::string("cannot read attribute '") + name + "'");
  if (H5Tget_class(type.get()) != H5T_STRING) {
    ctx.fail(std::string("attribute '") + name + "' is not a string");
  }
  if (H5Tis_variable_str(type.get()) > 0) {  // as h5py writes them
    const Handle memory = ctx.check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create a string type");
    ctx.check(H5Tset_size(memory.get(), H5T_VARIABLE), "cannot size a string type");
    char* text = nullptr;
    ctx.check(H5Aread(attribute.get(), memory.get(), &text),
              std::string("cannot read attribute '") + name + "'");
    std::string value = text ? text : "";
    H5free_memory(text);
    return value;
  }
  const std::size_t bytes = H5Tget_size(type.get());
  const Handle memory = text_type(ctx, bytes);
  std::string value(bytes, '\0');
  ctx.check(H5Aread(attribute.get(), memory.get(), value.data()),
            std::string("cannot read attribute '") + name + "'");
  value.resize(std::strlen(value.c_str()));
  return value;
}

std::vector<hsize_t> dataset_dims(const FileContext& ctx, hid_t dataset, const std::string& name) {
  const Handle space =
      ctx.check(H5Dget_space(dataset), H5Sclose, "cannot get the space of '" + name + "'");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) ctx.fail_hdf5("cannot get the shape of '" + name + "'");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

// opens `name` and checks its shape against `expected` (kAnyExtent matches any extent)
Handle open_dataset(const FileContext& ctx, hid_t loc, const std::string& name,
                    const std::vector<hsize_t>& expected,
                    std::vector<hsize_t>* dims_out = nullptr) {
  if (H5Lexists(loc, name.c_str(), H5P_DEFAULT) <= 0) ctx.fail("no dataset '" + name + "'");
  Handle dataset = ctx.check(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose,
                             "cannot open dataset '" + name + "'");
  const std::vector<hsize_t> dims = dataset_dims(ctx, dataset.get(), name);
  bool matches = dims.size() == expected.size();
  for (std::size_t i = 0; matches && i < dims.size(); ++i) {
    matches = expected[i] == kAnyExtent || expected[i] == dims[i];
  }
  if (!matches) {
    ctx.fail("dataset '" + name + "' has shape " + shape_text(dims) + ", expected " +
             shape_text(expected));
  }
  if (dims_out) *dims_out = dims;
  return dataset;
}

template <typename T>
std::vector<T> read_dataset(const FileContext& ctx, hid_t loc, const std::string& name,
                            const std::vector<hsize_t>& expected,
                            std::vector<hsize_t>* dims_out = nullptr) {
  std::vector<hsize_t> dims;
  const Handle dataset = open_dataset(ctx, loc, name, expected, &dims);
  std::size_t count = 1;
  for (const hsize_t d : dims) count *= static_cast<std::size_t>(d);
  std::vector<T> values(count);
  if (count > 0) {
    ctx.check(
        H5Dread(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
        "cannot read dataset '" + name + "'");
  }
  if (dims_out) *dims_out = dims;
  return values;
}

TaskProgress parse_progress(const FileContext& ctx, const std::string& text) {
  try {
    return nlohmann::json::parse(text).get<TaskProgress>();
  } catch (const nlohmann::json::exception& e) {
    ctx.fail(std::string("attribute 'progress': ") + e.what());
  }
}

EpisodeSummary::Start parse_start(const FileContext& ctx, const std::string& text) {
  try {
    return nlohmann::json::parse(text).get<EpisodeSummary::Start>();
  } catch (const nlohmann::json::exception& e) {
    ctx.fail(std::string("attribute 'start': ") + e.what());
  }
}

std::vector<std::string> parse_cameras(const FileContext& ctx, const std::string& text) {
  try {
    return nlohmann::json::parse(text).get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    ctx.fail(std::string("attribute 'cameras': ") + e.what());
  }
}

int read_int_attribute(const FileContext& ctx, hid_t loc, const char* name, int lo, int hi) {
  const auto value = read_attribute<std::int64_t>(ctx, loc, name);
  if (value < lo || value > hi) {
    ctx.fail(std::string("attribute '") + name + "' = " + std::to_string(value) + " is outside [" +
             std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<int>(value);
}

// what EpisodeSummary::conditioning may hold
bool is_valid_conditioning(std::string_view conditioning) {
  return conditioning.empty() || conditioning == "language" || conditioning == "goal";
}

EpisodeSummary read_summary(const FileContext& ctx, hid_t demo) {
  const std::string format = read_text_attribute(ctx, demo, "format");
  if (format != kEpisodeFormat) {
    ctx.fail("format '" + format + "' is not " + std::string(kEpisodeFormat));
  }
  EpisodeSummary s;
  s.id = read_text_attribute(ctx, demo, "id");
  if (!is_valid_episode_id(s.id)) ctx.fail("attribute 'id' = '" + s.id + "' is not a valid id");
  s.scene = read_text_attribute(ctx, demo, "scene");
  s.task = read_text_attribute(ctx, demo, "task");
  s.instruction = read_text_attribute(ctx, demo, "instruction");
  s.driver = read_text_attribute(ctx, demo, "driver");
  s.checkpoint = read_text_attribute(ctx, demo, "checkpoint");
  // files written before episodes recorded their conditioning have no such attribute
  if (H5Aexists(demo, "conditioning") > 0) {
    s.conditioning = read_text_attribute(ctx, demo, "conditioning");
    if (!is_valid_conditioning(s.conditioning)) {
      ctx.fail("attribute 'conditioning' = '" + s.conditioning +
               "' is not 'language', 'goal' or empty");
    }
  }
  s.kind = read_text_attribute(ctx, demo, "kind");
  if (H5Aexists(demo, "suite_run") > 0) {
    s.suite_run = read_text_attribute(ctx, demo, "suite_run");
    if (!is_valid_episode_id(s.suite_run)) {
      ctx.fail("attribute 'suite_run' = '" + s.suite_run + "' is not a valid run id");
    }
  }
  if (H5Aexists(demo, "plan") > 0) {
    s.plan = read_text_attribute(ctx, demo, "plan");
    if (!nlohmann::json::accept(s.plan)) ctx.fail("attribute 'plan' is not JSON");
  }
  s.seed = read_attribute<std::uint64_t>(ctx, demo, "seed");
  s.started_at = read_text_attribute(ctx, demo, "started_at");
  s.wall_s = read_attribute<double>(ctx, demo, "wall_s");
  constexpr int kMaxInt = std::numeric_limits<int>::max();
  s.steps = read_int_attribute(ctx, demo, "steps", 0, kMaxInt);
  if (read_attribute<std::int64_t>(ctx, demo, "num_samples") != s.steps) {
    ctx.fail("attribute 'num_samples' differs from 'steps' = " + std::to_string(s.steps));
  }
  s.progress = parse_progress(ctx, read_text_attribute(ctx, demo, "progress"));
  // files written before unscored episodes existed have no such attribute: all were scored
  if (H5Aexists(demo, "scored") > 0) s.scored = read_attribute<std::uint8_t>(ctx, demo, "scored") != 0;
  // files written before the predicates carried a version were scored by the first
  s.predicate_version = H5Aexists(demo, "predicate_version") > 0
                            ? read_int_attribute(ctx, demo, "predicate_version", 1, kMaxInt)
                            : 1;
  if (H5Aexists(demo, "error") > 0) s.error = read_text_attribute(ctx, demo, "error");
  s.has_goal_image = read_attribute<std::uint8_t>(ctx, demo, "has_goal_image") != 0;
  s.cameras = parse_cameras(ctx, read_text_attribute(ctx, demo, "cameras"));
  s.frame_width = read_int_attribute(ctx, demo, "frame_width", 0, kMaxInt);
  s.frame_height = read_int_attribute(ctx, demo, "frame_height", 0, kMaxInt);
  s.control_hz = read_attribute<double>(ctx, demo, "control_hz");
  if (H5Aexists(demo, "physics") > 0) {
    s.physics = read_text_attribute(ctx, demo, "physics");
    if (!physics_named(s.physics)) {
      ctx.fail("attribute 'physics' = '" + s.physics + "' is neither mujoco nor bullet");
    }
  }
  // files written before episodes recorded their start have no such attribute
  if (H5Aexists(demo, "start") > 0) s.start = parse_start(ctx, read_text_attribute(ctx, demo, "start"));
  return s;
}

Image read_image(const FileContext& ctx, hid_t loc, const std::string& name, hsize_t height,
                 hsize_t width) {
  std::vector<hsize_t> dims;
  Image image;
  image.rgb = read_dataset<std::uint8_t>(ctx, loc, name, {height, width, 3}, &dims);
  image.height = static_cast<int>(dims[0]);
  image.width = static_cast<int>(dims[1]);
  return image;
}

std::vector<Image> read_frames(const FileContext& ctx, hid_t loc, const std::string& name,
                               hsize_t count, hsize_t height, hsize_t width) {
  const std::vector<std::uint8_t> pixels =
      read_dataset<std::uint8_t>(ctx, loc, name, {count, height, width, 3});
  const std::size_t frame_bytes = static_cast<std::size_t>(height * width * 3);
  std::vector<Image> frames(static_cast<std::size_t>(count));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    frames[i].width = static_cast<int>(width);
    frames[i].height = static_cast<int>(height);
    const auto begin = pixels.begin() + static_cast<std::ptrdiff_t>(i * frame_bytes);
    frames[i].rgb.assign(begin, begin + static_cast<std::ptrdiff_t>(frame_bytes));
  }
  return frames;
}

struct OpenEpisode {
  FileContext ctx;
  Handle file;
  Handle demo;
  EpisodeSummary summary;
};

// opens the demo `group` ("data/demo_<n>") of an open file and reads its summary
OpenEpisode open_demo(FileContext ctx, Handle file, const std::string& group) {
  Handle demo = open_group(ctx, file.get(), group);
  EpisodeSummary summary = read_summary(ctx, demo.get());
  return {std::move(ctx), std::move(file), std::move(demo), std::move(summary)};
}

// an episode file is the one demo data/demo_0
OpenEpisode open_episode(const fs::path& path) {
  silence_hdf5_errors();
  FileContext ctx("episode file", path);
  Handle file = open_episode_file(ctx, path);
  return open_demo(std::move(ctx), std::move(file), "data/demo_0");
}

// n for a canonical "demo_<n>" (no sign, no leading zero, fits an int), else nullopt
std::optional<int> demo_index_of(std::string_view name) {
  constexpr std::string_view prefix = "demo_";
  if (!name.starts_with(prefix)) return std::nullopt;
  const std::string_view digits = name.substr(prefix.size());
  if (digits.empty() || digits.size() > 9 || (digits.size() > 1 && digits.front() == '0') ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  int index = 0;
  for (const char c : digits) index = index * 10 + (c - '0');
  return index;
}

// The number of demos under a dataset file's /data: its members demo_0 .. demo_<n-1>, numbered
// without gaps (members not named demo_* are not demos). Reads only link names.
int count_demo_groups(const FileContext& ctx, hid_t data) {
  std::vector<std::string> names;
  ctx.check(H5Literate(
                data, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr,
                [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
                  static_cast<std::vector<std::string>*>(out)->push_back(name);
                  return 0;
                },
                &names),
            "cannot list group 'data'");
  std::vector<int> indices;
  for (const std::string& name : names) {
    if (!name.starts_with("demo_")) continue;
    const std::optional<int> index = demo_index_of(name);
    if (!index) ctx.fail("group 'data/" + name + "' is not named demo_<n>");
    indices.push_back(*index);
  }
  std::sort(indices.begin(), indices.end());
  for (std::size_t i = 0; i < indices.size(); ++i) {
    if (indices[i] != static_cast<int>(i)) {
      ctx.fail("no group 'data/demo_" + std::to_string(i) + "' though there is 'data/demo_" +
               std::to_string(indices.back()) + "': demos are not numbered 0.." +
               std::to_string(indices.size() - 1));
    }
  }
  return static_cast<int>(indices.size());
}

// /data's `total` must be the sum of its demos' num_samples (one attribute read per demo, each
// reading that demo's header from disk: tens of microseconds apiece)
void check_total_samples(const FileContext& ctx, hid_t data, int demos) {
  std::int64_t samples = 0;
  for (int i = 0; i < demos; ++i) {
    const std::string name = "demo_" + std::to_string(i);
    const Handle demo = open_group(ctx, data, name);
    samples += read_attribute<std::int64_t>(ctx.within(name), demo.get(), "num_samples");
  }
  const auto total = read_attribute<std::int64_t>(ctx, data, "total");
  if (total != samples) {
    ctx.fail("attribute 'total' of group 'data' = " + std::to_string(total) + " differs from the " +
             std::to_string(samples) + " samples (num_samples) of its " + std::to_string(demos) +
             " demos");
  }
}

// A dataset file's demo_<index>, its errors naming the demo. Only that demo's link is looked
// up, so that reading every demo in turn stays linear in their number; /data is listed only to
// name the valid range of an index outside it.
OpenEpisode open_dataset_demo(const fs::path& path, int index) {
  silence_hdf5_errors();
  const FileContext ctx("dataset file", path);
  Handle file = open_episode_file(ctx, path);
  const std::string name = "demo_" + std::to_string(index);
  {
    const Handle data = open_group(ctx, file.get(), "data");
    if (index < 0 || H5Lexists(data.get(), name.c_str(), H5P_DEFAULT) <= 0) {
      const int demos = count_demo_groups(ctx, data.get());
      ctx.fail("demo " + std::to_string(index) + " is outside " +
               (demos == 0 ? std::string("the file's demos (it holds none)")
                           : "0.." + std::to_string(demos - 1) + " (the file holds " +
                                 std::to_string(demos) + " demos)"));
    }
  }
  return open_demo(ctx.within(name), std::move(file), "data/" + name);
}

bool is_valid_camera_name(std::string_view name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
}

bool is_id_character(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-';
}

}  // namespace

std::vector<double> episode_rewards(const EpisodeRecord& record) {
  std::vector<double> rewards;
  for (std::size_t t = 1; t < record.sub_goals_met.size(); ++t) {
    const auto& next = record.sub_goals_met[t];
    rewards.push_back(!next.empty() && std::all_of(next.begin(), next.end(), [](auto m) { return m; }));
  }
  return rewards;
}

namespace {
// `time` in UTC: its whole seconds by strftime's `seconds_format`, then its milliseconds by
// printf's `milliseconds_format`
std::string format_utc(std::chrono::system_clock::time_point time, const char* seconds_format,
                       const char* milliseconds_format) {
  const auto whole_seconds = std::chrono::floor<std::chrono::seconds>(time);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(time - whole_seconds);
  const std::time_t seconds = std::chrono::system_clock::to_time_t(whole_seconds);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[48];
  const std::size_t n = std::strftime(text, sizeof text, seconds_format, &utc);
  std::snprintf(text + n, sizeof text - n, milliseconds_format, static_cast<int>(ms.count()));
  return text;
}
}  // namespace

bool is_valid_episode_id(std::string_view id) {
  return !id.empty() && id.size() <= 64 && std::all_of(id.begin(), id.end(), is_id_character);
}

std::string make_episode_id(std::chrono::system_clock::time_point started_at,
                            std::string_view scene, std::string_view task, std::uint64_t seed) {
  const std::string stamp = format_utc(started_at, "%Y%m%dT%H%M%S", "%03d");
  const std::string suffix = "-s" + std::to_string(seed);
  std::string middle = std::string(scene) + "-" + std::string(task);
  std::replace_if(
      middle.begin(), middle.end(), [](char c) { return !is_id_character(c); }, '_');
  // 18 + 1 + 22 at most leaves the scene and task 23 characters or more
  const std::size_t room = 64 - stamp.size() - 1 - suffix.size();
  if (middle.size() > room) middle.resize(room);
  return stamp + "-" + middle + suffix;
}

std::string format_utc_timestamp(std::chrono::system_clock::time_point time) {
  return format_utc(time, "%Y-%m-%dT%H:%M:%S", ".%03dZ");
}

EpisodeSummary summarise_episode(const EpisodeResult& e, std::string kind,
                                 std::chrono::system_clock::time_point started) {
  EpisodeSummary s;
  s.id = make_episode_id(started, e.scene, e.task, e.seed);
  s.scene = e.scene;
  s.task = e.task;
  s.instruction = e.instruction;
  s.driver = e.driver;
  s.kind = std::move(kind);
  s.seed = e.seed;
  s.started_at = format_utc_timestamp(started);
  s.wall_s = e.wall_s;
  s.steps = e.steps;
  s.progress = e.progress;
  s.error = e.error;
  s.start.staged_tasks = e.staged_tasks;
  s.start.staged_by_expert = e.staged_by_expert;
  s.start.arm_started_away = e.arm_started_away;
  return s;
}

void validate_episode_record(const EpisodeRecord& record) {
  const EpisodeSummary& s = record.summary;
  if (!is_valid_episode_id(s.id)) {
    throw InputError("episode id '" + s.id + "': not 1 to 64 characters of [A-Za-z0-9_-]");
  }
  const std::string context = "episode '" + s.id + "': ";
  auto fail = [&](const std::string& problem) { throw InputError(context + problem); };
  if (s.steps < 0) fail("steps = " + std::to_string(s.steps) + " is negative");
  if (!is_valid_conditioning(s.conditioning)) {
    fail("conditioning '" + s.conditioning + "' is not 'language', 'goal' or empty");
  }
  if (!s.suite_run.empty() && !is_valid_episode_id(s.suite_run)) {
    fail("suite run '" + s.suite_run + "' is not 1 to 64 characters of [A-Za-z0-9_-]");
  }
  if (!s.scored && (s.progress.success || s.progress.partial != 0.0 || !s.progress.sub_goals.empty())) {
    fail("an unscored episode keeps no automatic score (its progress must be empty)");
  }
  const auto steps = static_cast<std::size_t>(s.steps);
  auto expect_count = [&](const char* field, std::size_t count, std::size_t expected) {
    if (count != expected) {
      fail(std::string(field) + " has " + std::to_string(count) + " entries, expected " +
           std::to_string(expected) + " for " + std::to_string(steps) + " steps");
    }
  };
  expect_count("states", record.states.size(), steps + 1);
  expect_count("actions", record.actions.size(), steps);
  expect_count("proprio", record.proprio.size(), steps + 1);
  expect_count("step_wall_s", record.step_wall_s.size(), steps);
  expect_count("sub_goals_met", record.sub_goals_met.size(), steps + 1);
  if (record.states.front().values.empty()) fail("states[0] is empty");
  if (!record.object_states.empty()) {
    expect_count("object_states", record.object_states.size(), steps + 1);
    for (std::size_t t = 0; t <= steps; ++t) {
      if (record.object_states[t].size() != record.object_states[0].size()) {
        fail("object_states[" + std::to_string(t) + "] has " +
             std::to_string(record.object_states[t].size()) + " values, object_states[0] " +
             std::to_string(record.object_states[0].size()));
      }
    }
  }
  for (std::size_t t = 1; t <= steps; ++t) {
    if (record.states[t].values.size() != record.states[0].values.size()) {
      fail("states[" + std::to_string(t) + "] has " +
           std::to_string(record.states[t].values.size()) + " values, states[0] " +
           std::to_string(record.states[0].values.size()));
    }
  }
  for (std::size_t t = 0; t < steps; ++t) {
    for (std::size_t i = 0; i < 7; ++i) {
      if (!std::isfinite(record.actions[t][i])) {
        fail("actions[" + std::to_string(t) + "][" + std::to_string(i) + "] is not finite");
      }
    }
  }
  const std::size_t sub_goals = s.progress.sub_goals.size();
  for (std::size_t t = 0; t <= steps; ++t) {
    if (record.sub_goals_met[t].size() != sub_goals) {
      fail("sub_goals_met[" + std::to_string(t) + "] has " +
           std::to_string(record.sub_goals_met[t].size()) + " flags for " +
           std::to_string(sub_goals) + " sub-goals");
    }
  }
  if (!(s.control_hz > 0 && std::isfinite(s.control_hz))) {
    fail("control_hz = " + std::to_string(s.control_hz) + " is not positive");
  }
  if (!physics_named(s.physics)) fail("physics '" + s.physics + "' is neither mujoco nor bullet");

  std::vector<std::string> cameras;
  for (const auto& [camera, frames] : record.frames) cameras.push_back(camera);
  std::vector<std::string> listed = s.cameras;
  std::sort(listed.begin(), listed.end());
  if (listed != cameras) {
    fail("summary cameras [" + join(s.cameras) + "] differ from the cameras with frames [" +
         join(cameras) + "]");
  }
  if (cameras.empty() && (s.frame_width != 0 || s.frame_height != 0)) {
    fail("a frame size " + std::to_string(s.frame_width) + "x" + std::to_string(s.frame_height) +
         " without frames");
  }
  auto check_image = [&](const Image& image, const std::string& what) {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() !=
            3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
      fail(what + " is a malformed " + std::to_string(image.width) + "x" +
           std::to_string(image.height) + " image of " + std::to_string(image.rgb.size()) +
           " bytes");
    }
  };
  for (const auto& [camera, frames] : record.frames) {
    if (!is_valid_camera_name(camera)) fail("camera name '" + camera + "' is not [A-Za-z0-9_]+");
    expect_count(("frames of camera '" + camera + "'").c_str(), frames.size(), steps + 1);
    for (std::size_t t = 0; t <= steps; ++t) {
      const std::string what = "frame " + std::to_string(t) + " of camera '" + camera + "'";
      check_image(frames[t], what);
      if (frames[t].width != s.frame_width || frames[t].height != s.frame_height) {
        fail(what + " is " + std::to_string(frames[t].width) + "x" +
             std::to_string(frames[t].height) + ", the summary says " +
             std::to_string(s.frame_width) + "x" + std::to_string(s.frame_height));
      }
    }
  }
  if (s.has_goal_image != record.goal_image.has_value()) {
    fail(std::string("has_goal_image is ") + (s.has_goal_image ? "true" : "false") +
         " but the record " + (record.goal_image ? "has" : "has no") + " goal image");
  }
  if (record.goal_image) check_image(*record.goal_image, "the goal image");
}

struct DatasetFileWriter::Impl {
  fs::path path;
  fs::path temporary;
  FileContext ctx;
  Handle file;
  Handle data;
  int episodes = 0;
  std::int64_t samples = 0;
  double control_hz = 0.0;
  std::set<std::string> scenes;
  bool committed = false;

  Impl(fs::path target, FileContext context)
      : path(std::move(target)),
        temporary(path.parent_path() / ("." + path.filename().string() + ".tmp")),
        ctx(std::move(context)) {}
  ~Impl() {
    if (committed) return;
    data.close();
    file.close();
    std::error_code ignored;
    fs::remove(temporary, ignored);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
};

DatasetFileWriter::DatasetFileWriter(fs::path path) {
  silence_hdf5_errors();
  FileContext ctx("episode file", path);
  if (path.filename().empty()) ctx.fail("not a file name");
  impl_ = std::make_unique<Impl>(std::move(path), std::move(ctx));
  const FileContext& c = impl_->ctx;
  impl_->file =
      c.check(H5Fcreate(impl_->temporary.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
              H5Fclose, "cannot create " + impl_->temporary.string());
  impl_->data = create_group(c, impl_->file.get(), "data");
}

DatasetFileWriter::~DatasetFileWriter() = default;
DatasetFileWriter::DatasetFileWriter(DatasetFileWriter&&) noexcept = default;
DatasetFileWriter& DatasetFileWriter::operator=(DatasetFileWriter&&) noexcept = default;

void DatasetFileWriter::add(const EpisodeRecord& record) {
  silence_hdf5_errors();
  Impl& w = *impl_;
  if (w.committed) w.ctx.fail("already committed");
  validate_episode_record(record);
  if (w.episodes > 0 && record.summary.control_hz != w.control_hz) {
    throw InputError("episode '" + record.summary.id + "': control_hz " +
                     std::to_string(record.summary.control_hz) + " differs from the first's " +
                     std::to_string(w.control_hz));
  }
  write_demo(w.ctx, w.data.get(), "demo_" + std::to_string(w.episodes), record);
  w.control_hz = record.summary.control_hz;
  w.scenes.insert(record.summary.scene);
  w.samples += record.summary.steps;
  ++w.episodes;
}

int DatasetFileWriter::episodes() const { return impl_->episodes; }

void DatasetFileWriter::commit() {
  silence_hdf5_errors();
  Impl& w = *impl_;
  if (w.committed) w.ctx.fail("already committed");
  const nlohmann::json env_args = {
      {"scene", w.scenes.size() == 1 ? *w.scenes.begin() : std::string()},
      {"scenes", w.scenes},
      {"control_hz", w.control_hz}};
  write_attribute(w.ctx, w.data.get(), "total", w.samples);
  write_text_attribute(w.ctx, w.data.get(), "env_args", env_args.dump());
  w.ctx.check(H5Fflush(w.file.get(), H5F_SCOPE_GLOBAL), "cannot flush the file");
  w.ctx.check(w.data.close(), "cannot close group 'data'");
  w.ctx.check(w.file.close(), "cannot close the file");
  fsync_path(w.temporary, O_RDONLY, "the file", w.ctx);
  std::error_code error;
  fs::rename(w.temporary, w.path, error);
  if (error) w.ctx.fail("cannot rename " + w.temporary.string() + ": " + error.message());
  w.committed = true;
  // the rename is durable only once the directory is
  const fs::path dir = w.path.parent_path().empty() ? fs::path(".") : w.path.parent_path();
  fsync_path(dir, O_RDONLY | O_DIRECTORY, "the directory", w.ctx);
}

void write_episode_file(const EpisodeRecord& record, const fs::path& path) {
  DatasetFileWriter writer(path);
  writer.add(record);
  writer.commit();
}

void write_dataset_file(const std::vector<EpisodeRecord>& records, const fs::path& path) {
  DatasetFileWriter writer(path);
  for (const auto& record : records) writer.add(record);
  writer.commit();
}

EpisodeSummary read_episode_summary(const fs::path& path) { return open_episode(path).summary; }

namespace {
// the trajectory of an opened demo, and its frames unless `content` leaves them out
EpisodeRecord read_demo(OpenEpisode episode, EpisodeContent content) {
  const FileContext& ctx = episode.ctx;
  const hid_t demo = episode.demo.get();
  EpisodeRecord record;
  record.summary = std::move(episode.summary);
  const EpisodeSummary& s = record.summary;
  const auto steps = static_cast<hsize_t>(s.steps);

  std::vector<hsize_t> dims;
  const std::vector<double> states =
      read_dataset<double>(ctx, demo, "states", {steps, kAnyExtent}, &dims);
  const hsize_t state_size = dims[1];
  if (state_size == 0) ctx.fail("dataset 'states' has no values per state");
  for (hsize_t t = 0; t < steps; ++t) {
    const auto begin = states.begin() + static_cast<std::ptrdiff_t>(t * state_size);
    record.states.push_back({{begin, begin + static_cast<std::ptrdiff_t>(state_size)}});
  }
  record.states.push_back({read_dataset<double>(ctx, demo, "final_state", {state_size})});

  const std::vector<double> actions = read_dataset<double>(ctx, demo, "actions", {steps, 7});
  record.actions.resize(static_cast<std::size_t>(steps));
  std::copy(actions.begin(), actions.end(), flat(record.actions));

  const Handle obs = open_group(ctx, demo, "obs");
  const Handle final_obs = open_group(ctx, demo, "final_obs");
  const std::vector<double> proprio = read_dataset<double>(ctx, obs.get(), "proprio", {steps, 7});
  record.proprio.resize(static_cast<std::size_t>(steps) + 1);
  std::copy(proprio.begin(), proprio.end(), flat(record.proprio));
  const std::vector<double> last = read_dataset<double>(ctx, final_obs.get(), "proprio", {7});
  std::copy(last.begin(), last.end(), record.proprio.back().begin());

  if (H5Lexists(obs.get(), "object", H5P_DEFAULT) > 0) {
    const std::vector<double> objects =
        read_dataset<double>(ctx, obs.get(), "object", {steps, kAnyExtent}, &dims);
    const auto width = static_cast<std::ptrdiff_t>(dims[1]);
    for (hsize_t t = 0; t < steps; ++t) {
      const auto begin = objects.begin() + static_cast<std::ptrdiff_t>(t) * width;
      record.object_states.emplace_back(begin, begin + width);
    }
    record.object_states.push_back(read_dataset<double>(
        ctx, final_obs.get(), "object", {static_cast<hsize_t>(width)}));
  }

  record.step_wall_s = read_dataset<double>(ctx, demo, "step_wall_s", {steps});
  const hsize_t sub_goals = s.progress.sub_goals.size();
  const std::vector<std::uint8_t> met =
      read_dataset<std::uint8_t>(ctx, demo, "sub_goals_met", {steps + 1, sub_goals});
  for (hsize_t t = 0; t <= steps; ++t) {
    const auto begin = met.begin() + static_cast<std::ptrdiff_t>(t * sub_goals);
    record.sub_goals_met.emplace_back(begin, begin + static_cast<std::ptrdiff_t>(sub_goals));
  }

  const auto height = static_cast<hsize_t>(s.frame_height);
  const auto width = static_cast<hsize_t>(s.frame_width);
  for (const auto& camera : s.cameras) {
    if (content == EpisodeContent::kWithoutFrames) break;
    const std::string name = camera + "_image";
    std::vector<Image> frames = read_frames(ctx, obs.get(), name, steps, height, width);
    frames.push_back(read_image(ctx, final_obs.get(), name, height, width));
    record.frames[camera] = std::move(frames);
  }
  if (s.has_goal_image) {
    record.goal_image = read_image(ctx, demo, "goal_image", kAnyExtent, kAnyExtent);
  }
  return record;
}
}  // namespace

EpisodeRecord read_episode_file(const fs::path& path, EpisodeContent content) {
  return read_demo(open_episode(path), content);
}

int dataset_file_episodes(const fs::path& path) {
  silence_hdf5_errors();
  const FileContext ctx("dataset file", path);
  const Handle file = open_episode_file(ctx, path);
  const Handle data = open_group(ctx, file.get(), "data");
  const int demos = count_demo_groups(ctx, data.get());
  check_total_samples(ctx, data.get(), demos);
  return demos;
}

EpisodeSummary read_dataset_summary(const fs::path& path, int index) {
  return open_dataset_demo(path, index).summary;
}

EpisodeRecord read_dataset_episode(const fs::path& path, int index, EpisodeContent content) {
  return read_demo(open_dataset_demo(path, index), content);
}

Image read_episode_frame(const fs::path& path, std::string_view camera, int index) {
  const OpenEpisode episode = open_episode(path);
  const FileContext& ctx = episode.ctx;
  const EpisodeSummary& s = episode.summary;
  if (std::find(s.cameras.begin(), s.cameras.end(), camera) == s.cameras.end()) {
    ctx.fail("no camera '" + std::string(camera) +
             "' (stored: " + (s.cameras.empty() ? std::string("none") : join(s.cameras)) + ")");
  }
  if (index < 0 || index > s.steps) {
    ctx.fail("frame " + std::to_string(index) + " of camera '" + std::string(camera) +
             "' is outside 0.." + std::to_string(s.steps));
  }
  const std::string name = std::string(camera) + "_image";
  const auto height = static_cast<hsize_t>(s.frame_height);
  const auto width = static_cast<hsize_t>(s.frame_width);
  if (index == s.steps) {
    const Handle final_obs = open_group(ctx, episode.demo.get(), "final_obs");
    return read_image(ctx, final_obs.get(), name, height, width);
  }
  const Handle obs = open_group(ctx, episode.demo.get(), "obs");
  const Handle dataset =
      open_dataset(ctx, obs.get(), name, {static_cast<hsize_t>(s.steps), height, width, 3});
  const Handle file_space =
      ctx.check(H5Dget_space(dataset.get()), H5Sclose, "cannot get the space of '" + name + "'");
  const hsize_t start[4] = {static_cast<hsize_t>(index), 0, 0, 0};
  const hsize_t extent[4] = {1, height, width, 3};
  ctx.check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, extent, nullptr),
            "cannot select frame " + std::to_string(index) + " of '" + name + "'");
  const Handle memory = simple_space(ctx, {height, width, 3});
  Image image;
  image.width = s.frame_width;
  image.height = s.frame_height;
  image.rgb.resize(static_cast<std::size_t>(height * width * 3));
  ctx.check(H5Dread(dataset.get(), H5T_NATIVE_UINT8, memory.get(), file_space.get(), H5P_DEFAULT,
                    image.rgb.data()),
            "cannot read frame " + std::to_string(index) + " of '" + name + "'");
  return image;
}

}  // namespace tra::sim
