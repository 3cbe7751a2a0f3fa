#include "sim/episodes/episode_file.h"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sim/base/error.h"

namespace tra::sim {
namespace {

namespace fs = std::filesystem;
using std::chrono::system_clock;

// a small, fully populated record whose every value differs from its neighbours'
EpisodeRecord make_record(const std::string& id, int steps, int width = 16, int height = 12) {
  EpisodeRecord r;
  EpisodeSummary& s = r.summary;
  s.id = id;
  s.scene = "drawer";
  s.task = "open_drawer";
  s.instruction = "öffne die Schublade — 打开抽屉";
  s.driver = "policy:tra-0042";
  s.checkpoint = "tra-0042";
  s.conditioning = "goal";
  s.kind = "eval";
  s.seed = (1ULL << 63) + 5;
  s.started_at = "2026-12-13T06:15:00.123Z";
  s.wall_s = 12.345678901234567;
  s.steps = steps;
  s.progress = {false, 0.5, {{"drawer open", true, ""}, {"mushroom inside drawer", false, "mushroom is moving"}}};
  s.error = "scene 'drawer': step 3: physics diverged";
  s.has_goal_image = true;
  s.cameras = {"wrist", "over_shoulder"};
  s.frame_width = width;
  s.frame_height = height;
  s.control_hz = 5.0;
  s.start = {{"close_drawer", "put_mushroom_in_drawer"}, true, true, true, 0.01};
  for (int t = 0; t <= steps; ++t) {
    // values whose bits a decimal or float32 round trip would change
    r.states.push_back({{-0.0, std::bit_cast<double>(0x7ff8dead0000beefULL),
                         std::numeric_limits<double>::denorm_min() * (t + 1), 0.1 * t,
                         std::bit_cast<double>(std::uint64_t(t)), 1.0 / 3.0 + t}});
    r.proprio.push_back({0.3 + t * 1e-3, -0.1, 0.2, 0.0, 1.5707963267948966, t * 0.1, 0.8});
    r.sub_goals_met.push_back({std::uint8_t(t > 0), std::uint8_t(t == steps)});
    r.object_states.push_back({0.25 + t * 1e-3, -1.0 / 7.0, 0.0, 1.0, -0.0, 0.5 * t});
    for (const auto& camera : s.cameras) {
      Image frame{width, height, std::vector<std::uint8_t>(3 * width * height)};
      for (std::size_t i = 0; i < frame.rgb.size(); ++i) {
        frame.rgb[i] = static_cast<std::uint8_t>(i * 7 + t * 13 + camera.size());
      }
      r.frames[camera].push_back(std::move(frame));
    }
  }
  for (int t = 0; t < steps; ++t) {
    r.actions.push_back({0.01 * t, -0.02, 1e-17, 0.0, 0.1, -0.25, t % 2 ? 1.0 : 0.0});
    r.step_wall_s.push_back(0.2 + 1e-4 * t);
  }
  r.goal_image = Image{5, 4, std::vector<std::uint8_t>(60, 200)};
  r.goal_image->rgb[7] = 3;
  return r;
}

bool same_bits(const std::vector<WorldState>& a, const std::vector<WorldState>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].values.size() != b[i].values.size() ||
        std::memcmp(a[i].values.data(), b[i].values.data(), 8 * a[i].values.size()) != 0) {
      return false;
    }
  }
  return true;
}

template <typename F>
std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

// dims of a dataset, read back through the HDF5 C API as another tool would
std::vector<hsize_t> dims_of(hid_t file, const char* name) {
  const hid_t dataset = H5Dopen2(file, name, H5P_DEFAULT);
  if (dataset < 0) return {};
  const hid_t space = H5Dget_space(dataset);
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  H5Sclose(space);
  H5Dclose(dataset);
  return dims;
}

std::int64_t int_attribute(hid_t file, const char* object, const char* name) {
  std::int64_t value = -1;
  const hid_t attribute = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (attribute < 0) return value;
  H5Aread(attribute, H5T_NATIVE_INT64, &value);
  H5Aclose(attribute);
  return value;
}

std::string text_attribute(hid_t file, const char* object, const char* name) {
  const hid_t attribute = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (attribute < 0) return "";
  const hid_t type = H5Aget_type(attribute);
  std::string value(H5Tget_size(type), '\0');
  H5Aread(attribute, type, value.data());
  H5Tclose(type);
  H5Aclose(attribute);
  return value.c_str();
}

class EpisodeFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_ = fs::temp_directory_path() / ("tra_episode_file_" + std::to_string(::getpid()));
};

TEST_F(EpisodeFileTest, RoundTripKeepsEveryValueBitForBit) {
  const EpisodeRecord r = make_record("ep-1", 6);
  write_episode_file(r, dir_ / "ep-1.h5");
  const EpisodeRecord back = read_episode_file(dir_ / "ep-1.h5");

  EXPECT_TRUE(same_bits(back.states, r.states));
  EXPECT_EQ(back.actions, r.actions);
  EXPECT_EQ(back.proprio, r.proprio);
  EXPECT_EQ(back.step_wall_s, r.step_wall_s);
  EXPECT_EQ(back.sub_goals_met, r.sub_goals_met);
  EXPECT_EQ(back.object_states, r.object_states);
  ASSERT_EQ(back.frames.size(), 2u);
  for (const auto& [camera, frames] : r.frames) {
    ASSERT_EQ(back.frames.at(camera).size(), frames.size()) << camera;
    for (std::size_t t = 0; t < frames.size(); ++t) {
      EXPECT_EQ(back.frames.at(camera)[t].rgb, frames[t].rgb) << camera << " frame " << t;
      EXPECT_EQ(back.frames.at(camera)[t].width, 16);
      EXPECT_EQ(back.frames.at(camera)[t].height, 12);
    }
  }
  ASSERT_TRUE(back.goal_image.has_value());
  EXPECT_EQ(back.goal_image->width, 5);
  EXPECT_EQ(back.goal_image->height, 4);
  EXPECT_EQ(back.goal_image->rgb, r.goal_image->rgb);

  const EpisodeSummary& s = back.summary;
  EXPECT_EQ(s.id, "ep-1");
  EXPECT_EQ(s.scene, "drawer");
  EXPECT_EQ(s.task, "open_drawer");
  EXPECT_EQ(s.instruction, r.summary.instruction);
  EXPECT_EQ(s.driver, "policy:tra-0042");
  EXPECT_EQ(s.checkpoint, "tra-0042");
  EXPECT_EQ(s.conditioning, "goal");
  EXPECT_EQ(s.kind, "eval");
  EXPECT_EQ(s.seed, (1ULL << 63) + 5);
  EXPECT_EQ(s.started_at, "2026-12-13T06:15:00.123Z");
  EXPECT_EQ(s.wall_s, r.summary.wall_s);
  EXPECT_EQ(s.steps, 6);
  EXPECT_EQ(s.progress.success, false);
  EXPECT_EQ(s.progress.partial, 0.5);
  ASSERT_EQ(s.progress.sub_goals.size(), 2u);
  EXPECT_EQ(s.progress.sub_goals[1].description, "mushroom inside drawer");
  EXPECT_TRUE(s.progress.sub_goals[0].met);
  EXPECT_FALSE(s.progress.sub_goals[1].met);
  EXPECT_EQ(s.error, r.summary.error);
  EXPECT_TRUE(s.has_goal_image);
  EXPECT_EQ(s.cameras, r.summary.cameras);
  EXPECT_EQ(s.frame_width, 16);
  EXPECT_EQ(s.frame_height, 12);
  EXPECT_EQ(s.control_hz, 5.0);
  EXPECT_EQ(s.start, r.summary.start);

  const EpisodeSummary summary = read_episode_summary(dir_ / "ep-1.h5");
  EXPECT_EQ(summary.instruction, r.summary.instruction);
  EXPECT_EQ(summary.conditioning, "goal");
  EXPECT_EQ(summary.steps, 6);
}

TEST_F(EpisodeFileTest, ReadingWithoutFramesKeepsEverythingElse) {
  const EpisodeRecord r = make_record("ep-2", 4);
  write_episode_file(r, dir_ / "ep-2.h5");
  const EpisodeRecord back = read_episode_file(dir_ / "ep-2.h5", EpisodeContent::kWithoutFrames);
  EXPECT_TRUE(back.frames.empty());
  EXPECT_EQ(back.summary.cameras, r.summary.cameras);
  EXPECT_TRUE(same_bits(back.states, r.states));
  EXPECT_EQ(back.actions, r.actions);
  EXPECT_EQ(back.proprio, r.proprio);
  EXPECT_EQ(back.sub_goals_met, r.sub_goals_met);
  ASSERT_TRUE(back.goal_image.has_value());
  EXPECT_EQ(back.goal_image->rgb, r.goal_image->rgb);
}

TEST_F(EpisodeFileTest, AnEpisodeWithoutErrorFramesOrGoalKeepsThemAbsent) {
  EpisodeRecord r = make_record("plain", 3);
  r.summary.error.reset();
  r.summary.has_goal_image = false;
  r.goal_image.reset();
  r.frames.clear();
  r.summary.cameras.clear();
  r.summary.frame_width = r.summary.frame_height = 0;
  write_episode_file(r, dir_ / "plain.h5");
  const EpisodeRecord back = read_episode_file(dir_ / "plain.h5");
  EXPECT_FALSE(back.summary.error.has_value());
  EXPECT_FALSE(back.goal_image.has_value());
  EXPECT_TRUE(back.frames.empty());
  EXPECT_TRUE(same_bits(back.states, r.states));
}

TEST_F(EpisodeFileTest, AFileWithoutObjectStatesReadsBackWithNone) {
  EpisodeRecord r = make_record("older", 3);
  r.object_states.clear();
  write_episode_file(r, dir_ / "older.h5");
  const EpisodeRecord back = read_episode_file(dir_ / "older.h5");
  EXPECT_TRUE(back.object_states.empty());
  EXPECT_EQ(back.proprio, r.proprio);
}

TEST_F(EpisodeFileTest, AnEpisodeOfZeroStepsKeepsItsOneStateFrameAndProprio) {
  const EpisodeRecord r = make_record("empty", 0);
  write_episode_file(r, dir_ / "empty.h5");
  const EpisodeRecord back = read_episode_file(dir_ / "empty.h5");
  EXPECT_EQ(back.summary.steps, 0);
  EXPECT_TRUE(same_bits(back.states, r.states));
  EXPECT_EQ(back.proprio, r.proprio);
  EXPECT_EQ(back.object_states, r.object_states);
  EXPECT_TRUE(back.actions.empty());
  EXPECT_EQ(back.frames.at("wrist").at(0).rgb, r.frames.at("wrist")[0].rgb);
  EXPECT_EQ(read_episode_frame(dir_ / "empty.h5", "wrist", 0).rgb, r.frames.at("wrist")[0].rgb);
}

TEST_F(EpisodeFileTest, FileFollowsRobomimicLayout) {
  const EpisodeRecord r = make_record("layout", 4);
  write_episode_file(r, dir_ / "layout.h5");
  const hid_t file = H5Fopen((dir_ / "layout.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  using Dims = std::vector<hsize_t>;
  EXPECT_EQ(int_attribute(file, "/data", "total"), 4);
  const auto env_args = nlohmann::json::parse(text_attribute(file, "/data", "env_args"));
  EXPECT_EQ(env_args.at("scene"), "drawer");
  EXPECT_EQ(env_args.at("control_hz"), 5.0);
  EXPECT_EQ(int_attribute(file, "/data/demo_0", "num_samples"), 4);
  EXPECT_EQ(text_attribute(file, "/data/demo_0", "format"), kEpisodeFormat);
  EXPECT_EQ(dims_of(file, "/data/demo_0/actions"), (Dims{4, 7}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/states"), (Dims{4, 6}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/final_state"), (Dims{6}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/rewards"), (Dims{4}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/dones"), (Dims{4}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/sub_goals_met"), (Dims{5, 2}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/step_wall_s"), (Dims{4}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/obs/proprio"), (Dims{4, 7}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/next_obs/proprio"), (Dims{4, 7}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/obs/object"), (Dims{4, 6}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/next_obs/object"), (Dims{4, 6}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/final_obs/object"), (Dims{6}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/obs/wrist_image"), (Dims{4, 12, 16, 3}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/next_obs/over_shoulder_image"), (Dims{4, 12, 16, 3}));
  EXPECT_EQ(dims_of(file, "/data/demo_0/goal_image"), (Dims{4, 5, 3}));

  // the last step is done, and only the final state meets every sub-goal
  std::vector<double> rewards(4);
  std::vector<std::uint8_t> dones(4);
  const hid_t rewards_set = H5Dopen2(file, "/data/demo_0/rewards", H5P_DEFAULT);
  H5Dread(rewards_set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rewards.data());
  H5Dclose(rewards_set);
  const hid_t dones_set = H5Dopen2(file, "/data/demo_0/dones", H5P_DEFAULT);
  H5Dread(dones_set, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, dones.data());
  H5Dclose(dones_set);
  EXPECT_EQ(rewards, (std::vector<double>{0, 0, 0, 1}));
  EXPECT_EQ(dones, (std::vector<std::uint8_t>{0, 0, 0, 1}));

  // next_obs is obs shifted by one: its first frame is frame 1
  const hid_t next = H5Dopen2(file, "/data/demo_0/next_obs/wrist_image", H5P_DEFAULT);
  const hid_t properties = H5Dget_create_plist(next);
  EXPECT_EQ(H5Pget_layout(properties), H5D_CHUNKED);
  hsize_t chunk[4] = {};
  H5Pget_chunk(properties, 4, chunk);
  EXPECT_EQ((Dims{chunk[0], chunk[1], chunk[2], chunk[3]}), (Dims{1, 12, 16, 3}));
  unsigned flags = 0, filter_config = 0;
  std::size_t n_values = 0;
  EXPECT_EQ(H5Pget_filter2(properties, 0, &flags, &n_values, nullptr, 0, nullptr, &filter_config),
            H5Z_FILTER_DEFLATE);
  std::vector<std::uint8_t> all(4 * 12 * 16 * 3);
  H5Dread(next, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, all.data());
  EXPECT_TRUE(std::equal(r.frames.at("wrist")[1].rgb.begin(), r.frames.at("wrist")[1].rgb.end(),
                         all.begin()));
  H5Pclose(properties);
  H5Dclose(next);
  H5Fclose(file);
}

TEST_F(EpisodeFileTest, ReadsOneFrameByIndexAndNamesTheValidRange) {
  const EpisodeRecord r = make_record("frames", 5);
  const fs::path path = dir_ / "frames.h5";
  write_episode_file(r, path);
  for (int i : {0, 3, 5}) {
    const Image frame = read_episode_frame(path, "over_shoulder", i);
    EXPECT_EQ(frame.width, 16);
    EXPECT_EQ(frame.height, 12);
    EXPECT_EQ(frame.rgb, r.frames.at("over_shoulder")[static_cast<std::size_t>(i)].rgb) << i;
  }
  const std::string beyond = input_error_of([&] { read_episode_frame(path, "wrist", 6); });
  EXPECT_NE(beyond.find("frames.h5"), std::string::npos) << beyond;
  EXPECT_NE(beyond.find("frame 6 of camera 'wrist' is outside 0..5"), std::string::npos) << beyond;
  EXPECT_NE(input_error_of([&] { read_episode_frame(path, "wrist", -1); }).find("outside 0..5"),
            std::string::npos);
  const std::string camera = input_error_of([&] { read_episode_frame(path, "top", 0); });
  EXPECT_NE(camera.find("no camera 'top' (stored: wrist, over_shoulder)"), std::string::npos)
      << camera;
}

TEST_F(EpisodeFileTest, InvalidIdsAreRejectedBeforeAnyFileIsWritten) {
  for (const std::string& id : std::vector<std::string>{"", "../../etc/passwd", "a.b", "a/b",
                                                        "sp ace", std::string(65, 'x')}) {
    EXPECT_FALSE(is_valid_episode_id(id)) << id;
    EpisodeRecord r = make_record(id, 2);
    const std::string error = input_error_of([&] { write_episode_file(r, dir_ / "bad.h5"); });
    EXPECT_NE(error.find("episode id '" + id + "'"), std::string::npos) << error;
  }
  EXPECT_TRUE(is_valid_episode_id(std::string(64, 'x')));
  EXPECT_TRUE(is_valid_episode_id("20261213T061500123-drawer-open_drawer-s7"));
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(EpisodeFileTest, InconsistentRecordsAreRejectedNamingTheField) {
  const EpisodeRecord good = make_record("ep", 4);
  auto error_of = [&](auto&& change) {
    EpisodeRecord r = good;
    change(r);
    return input_error_of([&] { validate_episode_record(r); });
  };
  EXPECT_EQ(error_of([](EpisodeRecord&) {}), "(no InputError)");
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.states.pop_back();
            }).find("episode 'ep': states has 4 entries, expected 5 for 4 steps"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) { r.actions.push_back({}); }).find("actions has 5"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) { r.proprio.pop_back(); }).find("proprio has 4"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) { r.step_wall_s.clear(); }).find("step_wall_s has 0"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.object_states.pop_back();
            }).find("object_states has 4 entries"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.object_states[3].push_back(1.0);
            }).find("object_states[3] has 7 values, object_states[0] 6"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.sub_goals_met[2].pop_back();
            }).find("sub_goals_met[2] has 1 flags for 2 sub-goals"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.states[3].values.pop_back();
            }).find("states[3] has 5 values"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.actions[1][3] = std::nan("");
            }).find("actions[1][3] is not finite"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.frames["wrist"].pop_back();
            }).find("frames of camera 'wrist' has 4 entries"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.frames["wrist"][2] = Image{8, 8, std::vector<std::uint8_t>(192)};
            }).find("frame 2 of camera 'wrist' is 8x8"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) {
              r.summary.cameras.pop_back();
            }).find("summary cameras [wrist] differ"),
            std::string::npos);
  EXPECT_NE(error_of([](EpisodeRecord& r) { r.goal_image.reset(); }).find("has_goal_image"),
            std::string::npos);
  EXPECT_EQ(error_of([](EpisodeRecord& r) { r.summary.conditioning = "Goal"; }),
            "episode 'ep': conditioning 'Goal' is not 'language', 'goal' or empty");
}

TEST_F(EpisodeFileTest, TruncatedGarbageOrMissingFilesAreInputErrorsNamingTheFile) {
  write_episode_file(make_record("whole", 8, 64, 48), dir_ / "whole.h5");
  const auto size = fs::file_size(dir_ / "whole.h5");
  fs::copy_file(dir_ / "whole.h5", dir_ / "half.h5");
  fs::resize_file(dir_ / "half.h5", size / 2);
  std::ofstream(dir_ / "garbage.h5") << std::string(5000, 'g');
  std::ofstream(dir_ / "empty.h5");

  for (const char* name : {"half.h5", "garbage.h5", "empty.h5", "missing.h5"}) {
    const fs::path path = dir_ / name;
    const std::string read = input_error_of([&] { read_episode_file(path); });
    EXPECT_NE(read.find("episode file '" + path.string() + "'"), std::string::npos) << read;
    EXPECT_NE(input_error_of([&] { read_episode_summary(path); }).find(name), std::string::npos);
    EXPECT_NE(input_error_of([&] { read_episode_frame(path, "wrist", 0); }).find(name),
              std::string::npos);
  }
  EXPECT_NE(input_error_of([&] { read_episode_file(dir_ / "half.h5"); }).find("truncated"),
            std::string::npos);
  EXPECT_NE(input_error_of([&] { read_episode_file(dir_ / "missing.h5"); }).find("no such file"),
            std::string::npos);
}

TEST_F(EpisodeFileTest, AFileOfAnotherFormatIsRejected) {
  const hid_t file =
      H5Fcreate((dir_ / "other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(H5Gcreate2(file, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  H5Fclose(file);
  const std::string error = input_error_of([&] { read_episode_file(dir_ / "other.h5"); });
  EXPECT_NE(error.find("no group 'data/demo_0'"), std::string::npos) << error;
}

TEST_F(EpisodeFileTest, WritesReplaceAtomicallyAndLeaveNoTemporaryFile) {
  const fs::path path = dir_ / "ep.h5";
  write_episode_file(make_record("ep", 3), path);
  write_episode_file(make_record("ep", 7), path);
  EXPECT_EQ(read_episode_summary(path).steps, 7);

  // a record that fails validation leaves the complete file as it was
  EpisodeRecord broken = make_record("ep", 2);
  broken.states.pop_back();
  EXPECT_THROW(write_episode_file(broken, path), InputError);
  EXPECT_EQ(read_episode_summary(path).steps, 7);

  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir_)) names.push_back(entry.path().filename());
  EXPECT_EQ(names, std::vector<std::string>{"ep.h5"});
}

TEST_F(EpisodeFileTest, ADatasetFileHoldsEveryEpisodeInOrder) {
  const std::vector<EpisodeRecord> records = {make_record("a", 3), make_record("b", 5),
                                              make_record("c", 2)};
  write_dataset_file(records, dir_ / "dataset.h5");
  const hid_t file = H5Fopen((dir_ / "dataset.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  EXPECT_EQ(int_attribute(file, "/data", "total"), 10);
  EXPECT_EQ(text_attribute(file, "/data/demo_0", "id"), "a");
  EXPECT_EQ(text_attribute(file, "/data/demo_1", "id"), "b");
  EXPECT_EQ(text_attribute(file, "/data/demo_2", "id"), "c");
  EXPECT_EQ(int_attribute(file, "/data/demo_1", "num_samples"), 5);
  EXPECT_EQ(dims_of(file, "/data/demo_2/actions"), (std::vector<hsize_t>{2, 7}));
  EXPECT_LT(H5Lexists(file, "/data/demo_3", H5P_DEFAULT), 1);
  H5Fclose(file);
  EXPECT_EQ(read_episode_summary(dir_ / "dataset.h5").id, "a");
  EXPECT_FALSE(fs::exists(dir_ / ".dataset.h5.tmp"));
}

TEST_F(EpisodeFileTest, ADatasetRejectsMixedControlRatesAndLeavesNoFile) {
  EpisodeRecord fast = make_record("fast", 2);
  fast.summary.control_hz = 10.0;
  const std::string error = input_error_of([&] {
    write_dataset_file({make_record("slow", 2), fast}, dir_ / "dataset.h5");
  });
  EXPECT_NE(error.find("episode 'fast': control_hz 10"), std::string::npos) << error;
  EXPECT_TRUE(fs::is_empty(dir_));
}

// three records that differ in every summary field a reader could mix up, in their lengths, and
// in what they hold: frames, goal image, error and object states, or none of them
std::vector<EpisodeRecord> three_different_records() {
  std::vector<EpisodeRecord> records = {make_record("first", 3), make_record("second", 5, 8, 6),
                                        make_record("third", 0, 4, 2)};
  EpisodeSummary& second = records[1].summary;
  second.scene = "kitchen";
  second.task = "stack_cups";
  second.instruction = "stack the cups";
  second.driver = "teleop";
  second.checkpoint = "";
  second.conditioning = "";
  second.kind = "demo";
  second.seed = 7;
  second.started_at = "2026-12-14T01:02:03.004Z";
  second.wall_s = 0.5;
  second.progress = {true, 1.0, {{"cups stacked", true, ""}, {"gripper clear", true, ""}}};
  second.predicate_version = kPredicateVersion + 1;
  second.error.reset();
  second.has_goal_image = false;
  second.cameras = {"wrist"};
  records[1].goal_image.reset();
  records[1].frames.erase("over_shoulder");
  records[1].object_states.clear();
  for (auto& row : records[1].sub_goals_met) row = {1, 1};
  records[2].summary.conditioning = "language";
  records[2].summary.seed = 0;
  records[2].summary.error = "scene 'drawer': step 0: physics diverged";
  return records;
}

// every field write_dataset_file keeps, compared one by one so that a failure names the field
void expect_same_record(const EpisodeRecord& back, const EpisodeRecord& r,
                        EpisodeContent content = EpisodeContent::kEverything) {
  const EpisodeSummary& a = back.summary;
  const EpisodeSummary& e = r.summary;
  SCOPED_TRACE("episode '" + e.id + "'");
  EXPECT_EQ(a.id, e.id);
  EXPECT_EQ(a.scene, e.scene);
  EXPECT_EQ(a.task, e.task);
  EXPECT_EQ(a.instruction, e.instruction);
  EXPECT_EQ(a.driver, e.driver);
  EXPECT_EQ(a.checkpoint, e.checkpoint);
  EXPECT_EQ(a.conditioning, e.conditioning);
  EXPECT_EQ(a.kind, e.kind);
  EXPECT_EQ(a.seed, e.seed);
  EXPECT_EQ(a.started_at, e.started_at);
  EXPECT_EQ(a.wall_s, e.wall_s);
  EXPECT_EQ(a.steps, e.steps);
  EXPECT_EQ(a.progress.success, e.progress.success);
  EXPECT_EQ(a.progress.partial, e.progress.partial);
  ASSERT_EQ(a.progress.sub_goals.size(), e.progress.sub_goals.size());
  for (std::size_t i = 0; i < e.progress.sub_goals.size(); ++i) {
    EXPECT_EQ(a.progress.sub_goals[i].description, e.progress.sub_goals[i].description) << i;
    EXPECT_EQ(a.progress.sub_goals[i].met, e.progress.sub_goals[i].met) << i;
    EXPECT_EQ(a.progress.sub_goals[i].why_not, e.progress.sub_goals[i].why_not) << i;
  }
  EXPECT_EQ(a.predicate_version, e.predicate_version);
  EXPECT_FALSE(a.recorded_score.has_value());  // a file keeps only the score it was written with
  EXPECT_EQ(a.error, e.error);
  EXPECT_EQ(a.has_goal_image, e.has_goal_image);
  EXPECT_EQ(a.cameras, e.cameras);
  EXPECT_EQ(a.frame_width, e.frame_width);
  EXPECT_EQ(a.frame_height, e.frame_height);
  EXPECT_EQ(a.control_hz, e.control_hz);

  EXPECT_TRUE(same_bits(back.states, r.states));
  EXPECT_EQ(back.actions, r.actions);
  EXPECT_EQ(back.proprio, r.proprio);
  EXPECT_EQ(back.step_wall_s, r.step_wall_s);
  EXPECT_EQ(back.sub_goals_met, r.sub_goals_met);
  EXPECT_EQ(back.object_states, r.object_states);
  if (content == EpisodeContent::kWithoutFrames) {
    EXPECT_TRUE(back.frames.empty());
  } else {
    ASSERT_EQ(back.frames.size(), r.frames.size());
    for (const auto& [camera, frames] : r.frames) {
      ASSERT_EQ(back.frames.count(camera), 1u) << camera;
      ASSERT_EQ(back.frames.at(camera).size(), frames.size()) << camera;
      for (std::size_t t = 0; t < frames.size(); ++t) {
        const Image& frame = back.frames.at(camera)[t];
        EXPECT_EQ(frame.width, frames[t].width) << camera << " frame " << t;
        EXPECT_EQ(frame.height, frames[t].height) << camera << " frame " << t;
        EXPECT_EQ(frame.rgb, frames[t].rgb) << camera << " frame " << t;
      }
    }
  }
  ASSERT_EQ(back.goal_image.has_value(), r.goal_image.has_value());
  if (r.goal_image) {
    EXPECT_EQ(back.goal_image->width, r.goal_image->width);
    EXPECT_EQ(back.goal_image->height, r.goal_image->height);
    EXPECT_EQ(back.goal_image->rgb, r.goal_image->rgb);
  }
}

// runs `change` on the open HDF5 file at `path` (read-write), as another tool would
template <typename F>
void edit_hdf5(const fs::path& path, F&& change) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0) << path;
  change(file);
  ASSERT_GE(H5Fclose(file), 0) << path;
}

TEST_F(EpisodeFileTest, EveryEpisodeOfADatasetFileReadsBackFieldForField) {
  const std::vector<EpisodeRecord> records = three_different_records();
  const fs::path whole = dir_ / "whole.h5";
  write_dataset_file(records, whole);
  const fs::path streamed = dir_ / "streamed.h5";
  DatasetFileWriter writer(streamed);
  for (const EpisodeRecord& r : records) writer.add(r);
  writer.commit();

  for (const fs::path& path : {whole, streamed}) {
    SCOPED_TRACE(path.filename().string());
    ASSERT_EQ(dataset_file_episodes(path), 3);
    for (int i = 0; i < 3; ++i) {
      const EpisodeRecord& r = records[static_cast<std::size_t>(i)];
      expect_same_record(read_dataset_episode(path, i), r);
      expect_same_record(read_dataset_episode(path, i, EpisodeContent::kWithoutFrames), r,
                         EpisodeContent::kWithoutFrames);
      const EpisodeSummary summary = read_dataset_summary(path, i);
      EXPECT_EQ(summary.id, r.summary.id);
      EXPECT_EQ(summary.steps, r.summary.steps);
      EXPECT_EQ(summary.cameras, r.summary.cameras);
      EXPECT_EQ(summary.has_goal_image, r.summary.has_goal_image);
    }
  }
}

TEST_F(EpisodeFileTest, AnEpisodeFileIsTheDatasetFileOfItsOneEpisode) {
  const EpisodeRecord r = three_different_records()[1];
  const fs::path path = dir_ / "one.h5";
  write_episode_file(r, path);
  EXPECT_EQ(dataset_file_episodes(path), 1);
  expect_same_record(read_dataset_episode(path, 0), r);
  expect_same_record(read_episode_file(path), r);
  EXPECT_EQ(read_dataset_summary(path, 0).id, read_episode_summary(path).id);
}

TEST_F(EpisodeFileTest, ADatasetIndexOutsideItsDemosNamesTheFileTheIndexAndTheRange) {
  const fs::path path = dir_ / "three.h5";
  write_dataset_file(three_different_records(), path);
  for (int index : {3, -1, 1000}) {
    const std::string expected = "dataset file '" + path.string() + "': demo " +
                                 std::to_string(index) +
                                 " is outside 0..2 (the file holds 3 demos)";
    EXPECT_EQ(input_error_of([&] { read_dataset_episode(path, index); }), expected);
    EXPECT_EQ(input_error_of([&] { read_dataset_summary(path, index); }), expected);
  }

  const fs::path empty = dir_ / "empty.h5";
  DatasetFileWriter(empty).commit();
  EXPECT_EQ(dataset_file_episodes(empty), 0);
  EXPECT_EQ(
      input_error_of([&] { read_dataset_summary(empty, 0); }),
      "dataset file '" + empty.string() + "': demo 0 is outside the file's demos (it holds none)");
}

TEST_F(EpisodeFileTest, TruncatedGarbageMissingOrOtherFilesAreNotDatasetFiles) {
  write_dataset_file(three_different_records(), dir_ / "whole.h5");
  const auto size = fs::file_size(dir_ / "whole.h5");
  fs::copy_file(dir_ / "whole.h5", dir_ / "half.h5");
  fs::resize_file(dir_ / "half.h5", size / 2);
  std::ofstream(dir_ / "garbage.h5") << std::string(5000, 'g');
  const hid_t other =
      H5Fcreate((dir_ / "other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(H5Gcreate2(other, "observations", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  H5Fclose(other);

  const std::vector<std::pair<std::string, std::string>> cases = {
      {"half.h5", "not a readable HDF5 file (truncated file"},
      {"garbage.h5", "not a readable HDF5 file"},
      {"missing.h5", "no such file"},
      {"other.h5", "no group 'data'"}};
  for (const auto& [name, problem] : cases) {
    const fs::path path = dir_ / name;
    const std::string prefix = "dataset file '" + path.string() + "': " + problem;
    const std::string count = input_error_of([&] { dataset_file_episodes(path); });
    EXPECT_EQ(count.substr(0, prefix.size()), prefix) << count;
    const std::string episode = input_error_of([&] { read_dataset_episode(path, 0); });
    EXPECT_EQ(episode.substr(0, prefix.size()), prefix) << episode;
    const std::string summary = input_error_of([&] { read_dataset_summary(path, 0); });
    EXPECT_EQ(summary.substr(0, prefix.size()), prefix) << summary;
  }
}

TEST_F(EpisodeFileTest, ADatasetWhoseTotalDisagreesWithItsDemosIsRejected) {
  const fs::path path = dir_ / "dataset.h5";
  write_dataset_file(three_different_records(), path);  // 3 + 5 + 0 samples
  edit_hdf5(path, [](hid_t file) {
    const hid_t data = H5Gopen2(file, "data", H5P_DEFAULT);
    const hid_t total = H5Aopen(data, "total", H5P_DEFAULT);
    const std::int64_t wrong = 3;  // the number of demos, not of samples
    EXPECT_GE(H5Awrite(total, H5T_NATIVE_INT64, &wrong), 0);
    H5Aclose(total);
    H5Gclose(data);
  });
  const std::string expected =
      "dataset file '" + path.string() +
      "': attribute 'total' of group 'data' = 3 differs from the 8 samples "
      "(num_samples) of its 3 demos";
  EXPECT_EQ(input_error_of([&] { dataset_file_episodes(path); }), expected);
  // a demo read by index does not depend on the total
  EXPECT_EQ(read_dataset_summary(path, 1).id, "second");
}

TEST_F(EpisodeFileTest, DatasetDemosAreCountedFromTheirGroupsNumberedWithoutGaps) {
  const fs::path path = dir_ / "dataset.h5";
  write_dataset_file(three_different_records(), path);
  // a member that is no demo is not counted
  edit_hdf5(path, [](hid_t file) {
    H5Gclose(H5Gcreate2(file, "data/mask", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  });
  EXPECT_EQ(dataset_file_episodes(path), 3);

  const fs::path gap = dir_ / "gap.h5";
  fs::copy_file(path, gap);
  edit_hdf5(gap, [](hid_t file) { H5Ldelete(file, "data/demo_1", H5P_DEFAULT); });
  EXPECT_EQ(input_error_of([&] { dataset_file_episodes(gap); }),
            "dataset file '" + gap.string() +
                "': no group 'data/demo_1' though there is 'data/demo_2': demos are not "
                "numbered 0..1");
  const std::string missing = input_error_of([&] { read_dataset_episode(gap, 1); });
  EXPECT_NE(missing.find("no group 'data/demo_1' though there is 'data/demo_2'"), std::string::npos)
      << missing;

  const fs::path odd = dir_ / "odd.h5";
  fs::copy_file(path, odd);
  edit_hdf5(odd, [](hid_t file) {
    H5Lmove(file, "data/demo_2", file, "data/demo_02", H5P_DEFAULT, H5P_DEFAULT);
  });
  EXPECT_EQ(input_error_of([&] { dataset_file_episodes(odd); }),
            "dataset file '" + odd.string() + "': group 'data/demo_02' is not named demo_<n>");
}

TEST_F(EpisodeFileTest, AMalformedDemoOfADatasetIsNamedInTheError) {
  const fs::path path = dir_ / "dataset.h5";
  const std::vector<EpisodeRecord> records = three_different_records();
  write_dataset_file(records, path);
  edit_hdf5(path, [](hid_t file) { H5Ldelete(file, "data/demo_1/actions", H5P_DEFAULT); });
  EXPECT_EQ(input_error_of([&] { read_dataset_episode(path, 1); }),
            "dataset file '" + path.string() + "': demo_1: no dataset 'actions'");
  // the summary and the other demos are untouched
  EXPECT_EQ(read_dataset_summary(path, 1).id, "second");
  expect_same_record(read_dataset_episode(path, 2), records[2]);
}

// replaces the text attribute `name` of demo_0 with `value` (UTF-8, as the writer's own)
void set_demo_text_attribute(const fs::path& path, const char* name, const std::string& value) {
  edit_hdf5(path, [&](hid_t file) {
    const hid_t demo = H5Gopen2(file, "data/demo_0", H5P_DEFAULT);
    ASSERT_GE(demo, 0);
    if (H5Aexists(demo, name) > 0) H5Adelete(demo, name);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, std::max<std::size_t>(1, value.size()));
    H5Tset_cset(type, H5T_CSET_UTF8);
    H5Tset_strpad(type, H5T_STR_NULLPAD);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attribute = H5Acreate2(demo, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    std::string padded = value;
    padded.resize(std::max<std::size_t>(1, value.size()), '\0');
    EXPECT_GE(H5Awrite(attribute, type, padded.data()), 0);
    H5Aclose(attribute);
    H5Sclose(space);
    H5Tclose(type);
    H5Gclose(demo);
  });
}

TEST_F(EpisodeFileTest, EachConditioningIsWrittenAsAnAttributeAndReadBack) {
  for (const std::string conditioning : {"language", "goal", ""}) {
    EpisodeRecord r = make_record("cond", 2);
    r.summary.conditioning = conditioning;
    const fs::path path = dir_ / "cond.h5";
    write_episode_file(r, path);
    EXPECT_EQ(read_episode_summary(path).conditioning, conditioning);
    EXPECT_EQ(read_episode_file(path).summary.conditioning, conditioning);
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    EXPECT_EQ(text_attribute(file, "/data/demo_0", "conditioning"), conditioning);
    H5Fclose(file);
  }
}

TEST_F(EpisodeFileTest, AFileRecordedBeforeConditioningWasStoredReadsBackWithNone) {
  const fs::path path = dir_ / "older.h5";
  write_episode_file(make_record("older", 2), path);
  edit_hdf5(path, [](hid_t file) {
    EXPECT_GE(H5Adelete_by_name(file, "data/demo_0", "conditioning", H5P_DEFAULT), 0);
  });
  EXPECT_EQ(read_episode_summary(path).conditioning, "");
  EXPECT_EQ(read_episode_file(path).summary.conditioning, "");
}

TEST_F(EpisodeFileTest, AnUnknownConditioningInAFileIsRejectedNamingTheFileAndTheValue) {
  const fs::path path = dir_ / "smell.h5";
  write_episode_file(make_record("smell", 2), path);
  set_demo_text_attribute(path, "conditioning", "smell");
  const std::string expected = "episode file '" + path.string() +
                               "': attribute 'conditioning' = 'smell' is not 'language', 'goal' "
                               "or empty";
  EXPECT_EQ(input_error_of([&] { read_episode_summary(path); }), expected);
  EXPECT_EQ(input_error_of([&] { read_episode_file(path); }), expected);
}

TEST_F(EpisodeFileTest, AnUnscoredEpisodeFromHereReadsBackSoAndMayKeepNoScore) {
  EpisodeRecord r = make_record("unscored", 2);
  r.summary.scored = false;
  r.summary.progress = {};
  for (auto& row : r.sub_goals_met) row.clear();
  r.summary.start.from_here = true;
  const fs::path path = dir_ / "unscored.h5";
  write_episode_file(r, path);
  const EpisodeSummary back = read_episode_summary(path);
  EXPECT_FALSE(back.scored);
  EXPECT_TRUE(back.start.from_here);
  EXPECT_TRUE(back.progress.sub_goals.empty());
  // a scored one writes no attribute, and reads back scored
  write_episode_file(make_record("scored", 2), dir_ / "scored.h5");
  EXPECT_TRUE(read_episode_summary(dir_ / "scored.h5").scored);
  EXPECT_FALSE(read_episode_summary(dir_ / "scored.h5").start.from_here);
  EpisodeRecord claims = make_record("claims", 2);
  claims.summary.scored = false;
  claims.summary.progress.success = true;
  EXPECT_EQ(input_error_of([&] { write_episode_file(claims, dir_ / "claims.h5"); }),
            "episode 'claims': an unscored episode keeps no automatic score (its progress must "
            "be empty)");
}

TEST_F(EpisodeFileTest, AFileRecordedBeforeItsStartWasStoredReadsBackAsAnOrdinaryStart) {
  const fs::path path = dir_ / "older.h5";
  write_episode_file(make_record("older", 2), path);
  edit_hdf5(path, [](hid_t file) {
    EXPECT_GE(H5Adelete_by_name(file, "data/demo_0", "start", H5P_DEFAULT), 0);
  });
  EXPECT_EQ(read_episode_summary(path).start, EpisodeSummary::Start{});
  EXPECT_EQ(read_episode_file(path).summary.start, EpisodeSummary::Start{});
}

TEST_F(EpisodeFileTest, AMalformedStartInAFileIsRejectedNamingTheFileAndTheAttribute) {
  const fs::path path = dir_ / "start.h5";
  write_episode_file(make_record("start", 2), path);
  const std::string prefix = "episode file '" + path.string() + "': attribute 'start': ";
  for (const std::string bad :
       {"{", R"({"staged_tasks": [], "staged_by_expert": false, "random_placement": false, "arm_started_away": false})",
        R"({"staged_tasks": "corn", "staged_by_expert": false, "random_placement": false, "arm_started_away": false, "action_noise_m": 0})",
        R"({"staged_tasks": [], "staged_by_expert": false, "random_placement": false, "arm_started_away": false, "action_noise_m": -1})"}) {
    set_demo_text_attribute(path, "start", bad);
    const std::string error = input_error_of([&] { read_episode_summary(path); });
    EXPECT_TRUE(error.starts_with(prefix)) << bad << ": " << error;
  }
}

TEST_F(EpisodeFileTest, ThePhysicsEngineIsWrittenAsAnAttributeAndReadBack) {
  for (const std::string physics : {"mujoco", "bullet"}) {
    EpisodeRecord r = make_record("engine", 2);
    r.summary.physics = physics;
    const fs::path path = dir_ / "engine.h5";
    write_episode_file(r, path);
    EXPECT_EQ(read_episode_summary(path).physics, physics);
    EXPECT_EQ(read_episode_file(path).summary.physics, physics);
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    EXPECT_EQ(text_attribute(file, "/data/demo_0", "physics"), physics);
    H5Fclose(file);
  }
  EpisodeRecord unknown = make_record("physx", 2);
  unknown.summary.physics = "physx";
  EXPECT_THROW(write_episode_file(unknown, dir_ / "physx.h5"), InputError);
  EXPECT_FALSE(fs::exists(dir_ / "physx.h5"));
}

TEST_F(EpisodeFileTest, AFileRecordedBeforeThePhysicsWasStoredReadsBackAsMuJoCo) {
  const fs::path path = dir_ / "older.h5";
  EpisodeRecord r = make_record("older", 2);
  r.summary.physics = "bullet";
  write_episode_file(r, path);
  edit_hdf5(path, [](hid_t file) {
    EXPECT_GE(H5Adelete_by_name(file, "data/demo_0", "physics", H5P_DEFAULT), 0);
  });
  EXPECT_EQ(read_episode_summary(path).physics, "mujoco");
  set_demo_text_attribute(path, "physics", "havok");
  EXPECT_EQ(input_error_of([&] { read_episode_summary(path); }),
            "episode file '" + path.string() + "': attribute 'physics' = 'havok' is neither mujoco nor bullet");
}

TEST(EpisodeId, NamesTheUtcMillisecondSceneTaskAndSeed) {
  // 2026-12-13T06:15:00.123Z
  const system_clock::time_point t =
      system_clock::time_point(std::chrono::seconds(1797142500)) + std::chrono::milliseconds(123);
  EXPECT_EQ(make_episode_id(t, "drawer", "open_drawer", 7),
            "20261213T061500123-drawer-open_drawer-s7");
  EXPECT_EQ(format_utc_timestamp(t), "2026-12-13T06:15:00.123Z");
  // a millisecond later is another episode
  EXPECT_EQ(make_episode_id(t + std::chrono::milliseconds(1), "drawer", "open_drawer", 7),
            "20261213T061500124-drawer-open_drawer-s7");

  const std::string odd = make_episode_id(t, "my scene", "put/the.cup", 3);
  EXPECT_EQ(odd, "20261213T061500123-my_scene-put_the_cup-s3");
  const std::string long_id =
      make_episode_id(t, std::string(50, 'a'), std::string(50, 'b'), 18446744073709551615ULL);
  EXPECT_EQ(long_id.size(), 64u);
  EXPECT_TRUE(is_valid_episode_id(long_id)) << long_id;
  EXPECT_EQ(long_id.substr(0, 19), "20261213T061500123-");
  EXPECT_EQ(long_id.substr(long_id.size() - 22), "-s18446744073709551615");
}

}  // namespace
}  // namespace tra::sim
