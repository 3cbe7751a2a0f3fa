#include "trainer/checkpoint_file.h"

#include <algorithm>
#include <fstream>
#include <stdexcept>

namespace tra::policy {
namespace {

namespace fs = std::filesystem;

constexpr const char* kMetaKey = "tra_station_meta";
constexpr const char* kEndStatesKey = "end_state_observations";
constexpr const char* kEndTasksKey = "end_state_tasks";

[[noreturn]] void fail(const fs::path& path, const std::string& why) {
  throw std::invalid_argument("checkpoint '" + path.string() + "': " + why);
}

CheckpointInfo info_from_json(const fs::path& path, const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("its metadata is not JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("format", "") != kCheckpointFormat) {
    fail(path, "format '" + (j.is_object() ? j.value("format", "") : std::string()) +
                   "', expected '" + kCheckpointFormat + "'");
  }
  CheckpointInfo info;
  try {
    info.id = path.stem().string();
    info.path = path;
    from_json(j.at("config"), info.config);
    j.at("scene").get_to(info.scene);
    j.at("observation_size").get_to(info.observation_size);
    j.at("vocabulary").get_to(info.vocabulary);
    j.at("tasks").get_to(info.tasks);
    j.at("data_fingerprint").get_to(info.data_fingerprint);
    j.at("episodes").get_to(info.episodes);
    j.at("data_steps").get_to(info.data_steps);
    j.at("step").get_to(info.step);
    info.created_at = j.value("created_at", "");
    info.frame_size = j.value("frame_size", 0);
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("malformed metadata: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(path, e.what());
  }
  return info;
}

torch::serialize::InputArchive open_archive(const fs::path& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) fail(path, "no such file");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    fail(path, "not a readable checkpoint (truncated, or another kind of file)");
  }
  return archive;
}

CheckpointInfo read_info(const fs::path& path, torch::serialize::InputArchive& archive) {
  c10::IValue meta;
  if (!archive.try_read(kMetaKey, meta) || !meta.isString()) {
    fail(path, "a torch archive without TRA Station metadata");
  }
  return info_from_json(path, meta.toStringRef());
}

}  // namespace

void to_json(nlohmann::json& j, const CheckpointInfo& info) {
  j = {{"format", kCheckpointFormat},         {"id", info.id},
       {"config", info.config},               {"scene", info.scene},
       {"observation_size", info.observation_size}, {"vocabulary", info.vocabulary},
       {"tasks", info.tasks},                 {"data_fingerprint", info.data_fingerprint},
       {"episodes", info.episodes},           {"data_steps", info.data_steps},
       {"step", info.step},                   {"created_at", info.created_at},
       {"frame_size", info.frame_size}};
}

CheckpointInfo read_checkpoint_info(const fs::path& path) {
  torch::serialize::InputArchive archive = open_archive(path);
  return read_info(path, archive);
}

EndStates end_states_of(const Dataset& data, int per_task) {
  EndStates kept;
  if (data.mode() != ObservationMode::kState || per_task < 1) return kept;
  const int size = data.observation_size();
  std::vector<float> rows;
  for (std::size_t t = 0; t < data.tasks().size(); ++t) {
    std::vector<const DatasetEpisode*> of_task;
    for (const auto& e : data.episodes()) {
      if (e.task_index == static_cast<int>(t)) of_task.push_back(&e);
    }
    const std::size_t take = std::min<std::size_t>(of_task.size(), static_cast<std::size_t>(per_task));
    for (std::size_t i = 0; i < take; ++i) {
      const DatasetEpisode& e = *of_task[i * of_task.size() / take];
      const auto last = e.observations.end();
      rows.insert(rows.end(), last - size, last);
      kept.tasks.push_back(e.task);
    }
  }
  if (!kept.tasks.empty()) {
    kept.observations =
        torch::tensor(rows, torch::kFloat).reshape({static_cast<long>(kept.tasks.size()), size});
  }
  return kept;
}

void save_checkpoint(const fs::path& path, PolicyModel& model, const CheckpointInfo& info,
                     torch::optim::Optimizer* optimizer, const EndStates& end_states) {
  torch::serialize::OutputArchive archive;
  model->save(archive);
  archive.write(kMetaKey, c10::IValue(nlohmann::json(info).dump()));
  if (!end_states.empty()) {
    archive.write(kEndStatesKey, end_states.observations);
    archive.write(kEndTasksKey, c10::IValue(nlohmann::json(end_states.tasks).dump()));
  }
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path());
  auto write = [&](torch::serialize::OutputArchive& a, const fs::path& to) {
    fs::path temporary = to;
    temporary.replace_filename(to.filename().string().insert(0, 1, '.') += ".tmp");
    try {
      a.save_to(temporary.string());
    } catch (const c10::Error& e) {
      fail(to, std::string("cannot write: ") + e.what_without_backtrace());
    }
    fs::rename(temporary, to);
  };
  // the optimiser's state (twice the weights, for Adam) only matters to a resumed run: beside
  // the checkpoint, so that the checkpoint itself stays small
  if (optimizer) {
    torch::serialize::OutputArchive state;
    optimizer->save(state);
    write(state, optimizer_state_path(path));
  }
  write(archive, path);
}

fs::path optimizer_state_path(const fs::path& checkpoint) {
  fs::path p = checkpoint;
  return p.replace_filename(checkpoint.filename().string() + ".optimizer");
}

void load_weights(const fs::path& path, PolicyModel& model, torch::optim::Optimizer* optimizer) {
  torch::serialize::InputArchive archive = open_archive(path);
  // torch's load takes whatever shapes the file holds; the network must keep the ones it has
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> expected;
  for (const auto& p : model->named_parameters()) expected.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : model->named_buffers()) expected.emplace_back(b.key(), b.value().sizes().vec());
  try {
    model->load(archive);
    std::size_t i = 0;
    for (const auto& p : model->named_parameters()) {
      if (p.value().sizes().vec() != expected[i++].second) {
        fail(path, "its weights do not fit the network its metadata describes ('" + p.key() +
                       "' has shape " + c10::str(p.value().sizes()) + ")");
      }
    }
    for (const auto& b : model->named_buffers()) {
      if (b.value().sizes().vec() != expected[i++].second) {
        fail(path, "its weights do not fit the network its metadata describes ('" + b.key() +
                       "' has shape " + c10::str(b.value().sizes()) + ")");
      }
    }
    std::error_code error;
    if (optimizer && fs::exists(optimizer_state_path(path), error)) {
      torch::serialize::InputArchive state;
      state.load_from(optimizer_state_path(path).string());
      optimizer->load(state);
    }
  } catch (const c10::Error& e) {
    fail(path, "its weights do not fit the network its metadata describes");
  }
}

LoadedCheckpoint load_checkpoint(const fs::path& path) {
  LoadedCheckpoint loaded;
  {
    torch::serialize::InputArchive archive = open_archive(path);
    loaded.info = read_info(path, archive);
    c10::IValue tasks;
    torch::Tensor observations;
    if (archive.try_read(kEndTasksKey, tasks) && tasks.isString() &&
        archive.try_read(kEndStatesKey, observations)) {
      try {
        loaded.end_states.tasks = nlohmann::json::parse(tasks.toStringRef()).get<std::vector<std::string>>();
      } catch (const nlohmann::json::exception& e) {
        fail(path, std::string("its end states' tasks are not a JSON list of names: ") + e.what());
      }
      if (observations.dim() != 2 ||
          observations.size(0) != static_cast<long>(loaded.end_states.tasks.size()) ||
          observations.size(1) != loaded.info.observation_size) {
        fail(path, "its end states are " + c10::str(observations.sizes()) + " for " +
                       std::to_string(loaded.end_states.tasks.size()) + " tasks of " +
                       std::to_string(loaded.info.observation_size) + " values");
      }
      loaded.end_states.observations = observations.to(torch::kFloat);
    }
  }
  const CheckpointInfo& info = loaded.info;
  loaded.model = PolicyModel(info.config, info.observation_size,
                             static_cast<std::int64_t>(info.vocabulary.size()) + 2);
  load_weights(path, loaded.model, nullptr);
  loaded.model->eval();
  return loaded;
}

}  // namespace tra::policy
