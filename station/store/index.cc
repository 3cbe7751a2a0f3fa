#include "store/index.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/episodes/episode_start_json.h"
#include "sim/tasks/progress_json.h"
#include "store/rescore.h"
#include "store/sqlite.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using sqlite::Database;
using sqlite::SqliteError;
using sqlite::Statement;

// bumped whenever the schema changes: an index of another version is rebuilt from the files
constexpr int kSchemaVersion = 7;
// a temporary file touched more recently may be a write in progress in another process
constexpr auto kTemporaryMinAge = std::chrono::seconds(60);
constexpr std::size_t kMaxNoteBytes = 2000;
constexpr std::size_t kMaxScorerBytes = 200;
constexpr int kBusyTimeoutMs = 5000;

constexpr const char* kSchema = R"sql(
CREATE TABLE episodes (
  id TEXT PRIMARY KEY,
  scene TEXT NOT NULL, task TEXT NOT NULL, instruction TEXT NOT NULL, driver TEXT NOT NULL,
  checkpoint TEXT NOT NULL, conditioning TEXT NOT NULL, kind TEXT NOT NULL, seed INTEGER NOT NULL,
  started_at TEXT NOT NULL,
  wall_s REAL NOT NULL, steps INTEGER NOT NULL, success INTEGER NOT NULL, partial REAL NOT NULL,
  sub_goals TEXT NOT NULL, error TEXT, has_goal_image INTEGER NOT NULL, cameras TEXT NOT NULL,
  frame_width INTEGER NOT NULL, frame_height INTEGER NOT NULL, control_hz REAL NOT NULL,
  predicate_version INTEGER NOT NULL, recorded_score TEXT,
  file_inode INTEGER NOT NULL, file_mtime_ns INTEGER NOT NULL, file_bytes INTEGER NOT NULL,
  scores_bytes INTEGER NOT NULL, suite_run TEXT NOT NULL, start TEXT NOT NULL, physics TEXT NOT NULL,
  scored INTEGER NOT NULL
);
CREATE INDEX episodes_by_start ON episodes (started_at DESC, id DESC);
CREATE TABLE human_scores (
  seq INTEGER PRIMARY KEY, episode_id TEXT NOT NULL, label TEXT NOT NULL, note TEXT NOT NULL,
  scorer TEXT NOT NULL, scored_at TEXT NOT NULL
);
CREATE INDEX human_scores_by_episode ON human_scores (episode_id, seq);
)sql";

// the episode columns in the order row_from() reads them, then the latest human score's
constexpr const char* kSelectRows = R"sql(
SELECT e.id, e.scene, e.task, e.instruction, e.driver, e.checkpoint, e.kind, e.seed,
       e.started_at, e.wall_s, e.steps, e.success, e.partial, e.sub_goals, e.error,
       e.has_goal_image, e.cameras, e.frame_width, e.frame_height, e.control_hz,
       e.predicate_version, e.recorded_score, e.conditioning, e.suite_run, e.start, e.physics,
       h.label, h.note, h.scorer, h.scored_at, e.scored
FROM episodes e
LEFT JOIN human_scores h
  ON h.seq = (SELECT MAX(seq) FROM human_scores WHERE episode_id = e.id)
)sql";

// a file's identity for reconciliation: a file replaced by a rename has a new inode
struct FileStamp {
  std::int64_t inode = 0;
  std::int64_t mtime_ns = 0;
  std::int64_t bytes = 0;
  bool operator==(const FileStamp&) const = default;
};

// nullopt when the file is gone (it may vanish between listing and reading a folder)
std::optional<FileStamp> stamp_of(const fs::path& path) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0 || !S_ISREG(info.st_mode)) return std::nullopt;
  return FileStamp{
      static_cast<std::int64_t>(info.st_ino),
      static_cast<std::int64_t>(info.st_mtim.tv_sec) * 1'000'000'000 + info.st_mtim.tv_nsec,
      static_cast<std::int64_t>(info.st_size)};
}

std::int64_t size_or_zero(const fs::path& path) {
  std::error_code error;
  const auto bytes = fs::file_size(path, error);
  return error ? 0 : static_cast<std::int64_t>(bytes);
}

// what EpisodeFilter::human calls the episodes without a human score
constexpr std::string_view kUnscored = "none";

bool is_valid_label(std::string_view label) {
  return label == "success" || label == "partial" || label == "fail";
}

void require_valid_id(std::string_view id) {
  if (!sim::is_valid_episode_id(id)) {
    throw sim::InputError("episode id '" + std::string(id) +
                          "': not 1 to 64 characters of [A-Za-z0-9_-]");
  }
}

sim::EpisodeSummary summary_from(const Statement& row) {
  sim::EpisodeSummary s;
  s.id = row.text(0);
  s.scene = row.text(1);
  s.task = row.text(2);
  s.instruction = row.text(3);
  s.driver = row.text(4);
  s.checkpoint = row.text(5);
  s.kind = row.text(6);
  s.seed = static_cast<std::uint64_t>(row.integer(7));
  s.started_at = row.text(8);
  s.wall_s = row.real(9);
  s.steps = static_cast<int>(row.integer(10));
  s.progress.success = row.integer(11) != 0;
  s.progress.partial = row.real(12);
  s.progress.sub_goals = nlohmann::json::parse(row.text(13)).get<std::vector<sim::SubGoal>>();
  if (!row.is_null(14)) s.error = row.text(14);
  s.has_goal_image = row.integer(15) != 0;
  s.cameras = nlohmann::json::parse(row.text(16)).get<std::vector<std::string>>();
  s.frame_width = static_cast<int>(row.integer(17));
  s.frame_height = static_cast<int>(row.integer(18));
  s.control_hz = row.real(19);
  s.predicate_version = static_cast<int>(row.integer(20));
  if (!row.is_null(21)) {
    const auto recorded = nlohmann::json::parse(row.text(21));
    s.recorded_score = sim::EpisodeSummary::RecordedScore{
        recorded.at("predicate_version").get<int>(), recorded.at("progress").get<sim::TaskProgress>()};
  }
  s.conditioning = row.text(22);
  s.suite_run = row.text(23);
  s.start = nlohmann::json::parse(row.text(24)).get<sim::EpisodeSummary::Start>();
  s.physics = row.text(25);
  s.scored = row.integer(30) != 0;
  return s;
}

// one row of kSelectRows in the store `dir`: the episode and its latest human score
EpisodeRow row_from(const Statement& row, const fs::path& dir) {
  EpisodeRow out;
  out.summary = summary_from(row);
  if (!row.is_null(26)) {
    out.human = HumanScore{out.summary.id, row.text(26), row.text(27), row.text(28), row.text(29)};
  }
  out.file = dir / (out.summary.id + ".h5");
  return out;
}

}  // namespace

struct EpisodeIndex::Impl {
  fs::path dir;
  fs::path database_path;
  std::string context;  // "episode index '<dir>/index.sqlite'"
  mutable std::mutex mutex;
  Database db;
  ReconcileReport opened;

  explicit Impl(fs::path folder)
      : dir(std::move(folder)),
        database_path(dir / "index.sqlite"),
        context("episode index '" + database_path.string() + "'") {}

  Statement statement(const std::string& sql) const { return Statement(db.get(), sql, context); }

  void exec(const char* sql) const { sqlite::exec(db.get(), sql, context); }

  std::int64_t schema_version() const {
    Statement version = statement("PRAGMA user_version");
    return version.next() ? version.integer(0) : 0;
  }

  // opens index.sqlite, checks it and brings its schema to kSchemaVersion (emptying it if needed)
  void open_database() {
    sqlite3* raw = nullptr;
    const int rc = sqlite3_open_v2(database_path.c_str(), &raw,
                                   SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
    db.reset(raw);
    if (rc != SQLITE_OK) {
      throw SqliteError(
          context + ": cannot open: " + (raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc)), rc);
    }
    sqlite3_busy_timeout(db.get(), kBusyTimeoutMs);
    exec("PRAGMA journal_mode = WAL");
    exec("PRAGMA synchronous = NORMAL");
    {
      // finished before the schema may be dropped: an open statement locks its tables
      Statement check = statement("PRAGMA quick_check(1)");
      if (!check.next() || check.text(0) != "ok") {
        throw SqliteError(context + ": integrity check failed: " + check.text(0), SQLITE_CORRUPT);
      }
    }
    if (schema_version() == kSchemaVersion) return;
    exec("BEGIN IMMEDIATE");
    if (schema_version() == kSchemaVersion) {  // another process made it meanwhile
      exec("COMMIT");
      return;
    }
    exec("DROP TABLE IF EXISTS episodes; DROP TABLE IF EXISTS human_scores");
    exec(kSchema);
    exec(("PRAGMA user_version = " + std::to_string(kSchemaVersion)).c_str());
    exec("COMMIT");
  }

  // moves a corrupt index.sqlite (and its WAL files) aside; returns what it did
  std::string move_database_aside(const std::string& reason) {
    db.reset();
    std::string stamp = sim::format_utc_timestamp(std::chrono::system_clock::now());
    std::replace(stamp.begin(), stamp.end(), ':', '-');
    const fs::path aside = fs::path(database_path.string() + ".corrupt-" + stamp);
    for (const char* extra : {"", "-wal", "-shm"}) {
      const fs::path from = database_path.string() + extra;
      std::error_code error;
      if (fs::exists(from, error)) fs::rename(from, aside.string() + extra, error);
      if (error) {
        throw std::runtime_error(context + ": corrupt (" + reason +
                                 ") and cannot be moved aside: " + error.message());
      }
    }
    return reason + "; moved to " + aside.filename().string() + " and rebuilt";
  }

  fs::path scores_path(std::string_view id) const {
    return dir / (std::string(id) + ".scores.jsonl");
  }

  void upsert(const sim::EpisodeSummary& s, const FileStamp& stamp) {
    const nlohmann::json sub_goals = s.progress.sub_goals;
    std::optional<std::string> recorded_score;
    if (s.recorded_score) {
      recorded_score = nlohmann::json{{"predicate_version", s.recorded_score->predicate_version},
                                      {"progress", s.recorded_score->progress}}
                           .dump();
    }
    statement(
        "INSERT OR REPLACE INTO episodes VALUES "
        "(?1, ?2, ?3, ?4, ?5, ?6, ?26, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, "
        "?19, ?20, ?24, ?25, ?21, ?22, ?23, 0, ?27, ?28, ?29, ?30)")
        .bind_text(1, s.id)
        .bind_text(2, s.scene)
        .bind_text(3, s.task)
        .bind_text(4, s.instruction)
        .bind_text(5, s.driver)
        .bind_text(6, s.checkpoint)
        .bind_text(7, s.kind)
        .bind_int(8, static_cast<std::int64_t>(s.seed))
        .bind_text(9, s.started_at)
        .bind_real(10, s.wall_s)
        .bind_int(11, s.steps)
        .bind_int(12, s.progress.success)
        .bind_real(13, s.progress.partial)
        .bind_text(14, sub_goals.dump())
        .bind_optional_text(15, s.error)
        .bind_int(16, s.has_goal_image)
        .bind_text(17, nlohmann::json(s.cameras).dump())
        .bind_int(18, s.frame_width)
        .bind_int(19, s.frame_height)
        .bind_real(20, s.control_hz)
        .bind_int(21, stamp.inode)
        .bind_int(22, stamp.mtime_ns)
        .bind_int(23, stamp.bytes)
        .bind_int(24, s.predicate_version)
        .bind_optional_text(25, recorded_score)
        .bind_text(26, s.conditioning)
        .bind_text(27, s.suite_run)
        .bind_text(28, nlohmann::json(s.start).dump())
        .bind_text(29, s.physics)
        .bind_int(30, s.scored)
        .run();
  }

  void insert_score(const HumanScore& h) {
    statement(
        "INSERT INTO human_scores (episode_id, label, note, scorer, scored_at) "
        "VALUES (?1, ?2, ?3, ?4, ?5)")
        .bind_text(1, h.episode_id)
        .bind_text(2, h.label)
        .bind_text(3, h.note)
        .bind_text(4, h.scorer)
        .bind_text(5, h.scored_at)
        .run();
  }

  void set_scores_bytes(std::string_view id, std::int64_t bytes) {
    statement("UPDATE episodes SET scores_bytes = ?2 WHERE id = ?1")
        .bind_text(1, id)
        .bind_int(2, bytes)
        .run();
  }

  // replaces the indexed human scores of `id` with its scores file's; bad lines are reported
  void load_scores(std::string_view id, std::vector<std::string>& unreadable) {
    statement("DELETE FROM human_scores WHERE episode_id = ?1").bind_text(1, id).run();
    const fs::path path = scores_path(id);
    std::ifstream in(path);
    std::string line;
    for (int number = 1; std::getline(in, line); ++number) {
      if (line.empty()) continue;
      HumanScore h{std::string(id), "", "", "", ""};
      try {
        const auto j = nlohmann::json::parse(line);
        h.label = j.at("label").get<std::string>();
        h.note = j.at("note").get<std::string>();
        h.scorer = j.at("scorer").get<std::string>();
        h.scored_at = j.at("scored_at").get<std::string>();
        if (!is_valid_label(h.label)) throw std::invalid_argument("label '" + h.label + "'");
      } catch (const std::exception& e) {
        // a line cut short by a crash is the usual cause; the others still count
        unreadable.push_back(path.string() + ": line " + std::to_string(number) +
                             " skipped: " + e.what());
        continue;
      }
      insert_score(h);
    }
    set_scores_bytes(id, size_or_zero(path));
  }

  // brings the index in line with the folder; with `from_scratch`, every file is read again
  ReconcileReport reconcile(bool from_scratch) {
    ReconcileReport report;
    std::map<std::string, FileStamp> files;
    const auto now = fs::file_time_type::clock::now();
    for (const auto& entry : fs::directory_iterator(dir)) {
      std::error_code error;
      if (!entry.is_regular_file(error)) continue;
      const std::string name = entry.path().filename().string();
      if (name.starts_with(".") && name.ends_with(".tmp")) {
        const bool old = now - entry.last_write_time(error) >= kTemporaryMinAge;
        if (!error && old && fs::remove(entry.path(), error)) {
          ++report.temporaries_deleted;
        }
      } else if (entry.path().extension() == ".h5") {
        const std::string id = entry.path().stem().string();
        if (!sim::is_valid_episode_id(id)) {
          report.unreadable.push_back(entry.path().string() + ": the name is not an episode id");
        } else if (const auto stamp = stamp_of(entry.path())) {
          files[id] = *stamp;
        }
      }
    }

    struct Indexed {
      FileStamp stamp;
      std::int64_t scores_bytes;
    };
    std::map<std::string, Indexed> indexed;
    {
      Statement rows =
          statement("SELECT id, file_inode, file_mtime_ns, file_bytes, scores_bytes FROM episodes");
      while (rows.next()) {
        indexed[rows.text(0)] = {{rows.integer(1), rows.integer(2), rows.integer(3)},
                                 rows.integer(4)};
      }
    }

    exec("BEGIN IMMEDIATE");
    try {
      if (from_scratch) exec("DELETE FROM episodes; DELETE FROM human_scores");
      for (const auto& [id, row] : indexed) {
        if (files.count(id)) continue;
        ++report.removed;
        if (from_scratch) continue;
        statement("DELETE FROM episodes WHERE id = ?1").bind_text(1, id).run();
        statement("DELETE FROM human_scores WHERE episode_id = ?1").bind_text(1, id).run();
      }
      for (const auto& [id, stamp] : files) {
        const auto known = indexed.find(id);
        if (!from_scratch && known != indexed.end() && known->second.stamp == stamp) {
          if (size_or_zero(scores_path(id)) != known->second.scores_bytes) {
            load_scores(id, report.unreadable);
          }
          continue;
        }
        const fs::path path = dir / (id + ".h5");
        try {
          sim::EpisodeSummary summary = sim::read_episode_summary(path);
          if (summary.id != id) {
            throw sim::InputError(path.string() + ": holds episode '" + summary.id + "'");
          }
          try {
            if (const auto rescore = read_rescore(dir, id)) apply_rescore(summary, *rescore);
          } catch (const sim::InputError& e) {
            report.unreadable.push_back(e.what());  // the recorded score stands
          }
          upsert(summary, stamp);
          load_scores(id, report.unreadable);
          ++report.indexed;
        } catch (const sim::InputError& e) {
          report.unreadable.push_back(e.what());
          statement("DELETE FROM episodes WHERE id = ?1").bind_text(1, id).run();
        }
      }
      exec("COMMIT");
    } catch (...) {
      exec("ROLLBACK");
      throw;
    }
    return report;
  }
};

EpisodeIndex::EpisodeIndex(fs::path dir) : impl_(std::make_unique<Impl>(std::move(dir))) {
  Impl& x = *impl_;
  std::error_code error;
  fs::create_directories(x.dir, error);
  if (error || !fs::is_directory(x.dir)) {
    throw std::runtime_error("episode store '" + x.dir.string() + "': cannot create the folder" +
                             (error ? ": " + error.message() : std::string()));
  }
  try {
    try {
      x.open_database();
    } catch (const SqliteError& e) {
      if (!e.corrupt()) throw;
      const std::string recovered = x.move_database_aside(e.what());
      x.open_database();
      x.opened.database_recovered = recovered;
    }
    const std::string recovered = x.opened.database_recovered;
    x.opened = x.reconcile(false);
    x.opened.database_recovered = recovered;
  } catch (const SqliteError& e) {
    throw std::runtime_error("episode store '" + x.dir.string() + "': " + e.what());
  }
}

EpisodeIndex::~EpisodeIndex() = default;

const fs::path& EpisodeIndex::dir() const { return impl_->dir; }

const ReconcileReport& EpisodeIndex::opened_report() const { return impl_->opened; }

fs::path EpisodeIndex::episode_path(std::string_view id) const {
  require_valid_id(id);
  return impl_->dir / (std::string(id) + ".h5");
}

fs::path EpisodeIndex::video_path(std::string_view id) const {
  require_valid_id(id);
  return impl_->dir / (std::string(id) + ".mp4");
}

void EpisodeIndex::add(const sim::EpisodeSummary& summary) {
  const fs::path path = episode_path(summary.id);
  const auto stamp = stamp_of(path);
  if (!stamp) throw sim::InputError("episode '" + summary.id + "': no file " + path.string());
  Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  std::vector<std::string> unreadable;  // a scores file cut short is reported on the next open
  x.exec("BEGIN IMMEDIATE");
  try {
    x.upsert(summary, *stamp);
    x.load_scores(summary.id, unreadable);
    x.exec("COMMIT");
  } catch (...) {
    x.exec("ROLLBACK");
    throw;
  }
}

std::vector<EpisodeRow> EpisodeIndex::list(const EpisodeFilter& filter) const {
  if (filter.limit < 0 || filter.offset < 0) {
    throw sim::InputError("limit " + std::to_string(filter.limit) + ", offset " +
                          std::to_string(filter.offset) + ": must not be negative");
  }
  if (filter.human && *filter.human != kUnscored && !is_valid_label(*filter.human)) {
    throw sim::InputError("human label '" + *filter.human +
                          "': expected success, partial, fail or " + std::string(kUnscored));
  }
  const Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  Statement rows = x.statement(std::string(kSelectRows) + R"sql(
WHERE (?1 IS NULL OR e.scene = ?1) AND (?2 IS NULL OR e.task = ?2)
  AND (?3 IS NULL OR e.driver = ?3 OR (?3 = 'policy' AND e.driver LIKE 'policy:%'))
  AND (?4 IS NULL OR e.kind = ?4) AND (?5 IS NULL OR (e.scored = 1 AND e.success = ?5))
  AND (?8 IS NULL OR h.label = ?8 OR (?8 = 'none' AND h.label IS NULL))
  AND (?9 IS NULL OR e.suite_run = ?9) AND (?10 IS NULL OR e.physics = ?10)
  AND (?11 IS NULL OR instr(lower(e.instruction), lower(?11)) > 0)
ORDER BY e.started_at DESC, e.id DESC LIMIT ?6 OFFSET ?7)sql");
  rows.bind_optional_text(1, filter.scene)
      .bind_optional_text(2, filter.task)
      .bind_optional_text(3, filter.driver)
      .bind_optional_text(4, filter.kind)
      .bind_optional_text(8, filter.human)
      .bind_optional_text(9, filter.suite_run)
      .bind_optional_text(10, filter.physics)
      .bind_optional_text(11, filter.instruction);
  if (filter.success) {
    rows.bind_int(5, *filter.success);
  } else {
    rows.bind_null(5);
  }
  rows.bind_int(6, filter.limit).bind_int(7, filter.offset);
  std::vector<EpisodeRow> out;
  while (rows.next()) out.push_back(row_from(rows, x.dir));
  return out;
}

std::optional<EpisodeRow> EpisodeIndex::find(std::string_view id) const {
  if (!sim::is_valid_episode_id(id)) return std::nullopt;
  const Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  Statement rows = x.statement(std::string(kSelectRows) + "WHERE e.id = ?1");
  rows.bind_text(1, id);
  if (!rows.next()) return std::nullopt;
  return row_from(rows, x.dir);
}

HumanScore EpisodeIndex::add_human_score(std::string_view id, std::string_view label,
                                         std::string_view note, std::string_view scorer) {
  require_valid_id(id);
  if (!is_valid_label(label)) {
    throw sim::InputError("label '" + std::string(label) + "': expected success, partial or fail");
  }
  if (note.size() > kMaxNoteBytes) {
    throw sim::InputError("note of " + std::to_string(note.size()) + " bytes: at most " +
                          std::to_string(kMaxNoteBytes));
  }
  if (scorer.size() > kMaxScorerBytes) {
    throw sim::InputError("scorer of " + std::to_string(scorer.size()) + " bytes: at most " +
                          std::to_string(kMaxScorerBytes));
  }
  const HumanScore score{std::string(id), std::string(label), std::string(note),
                         std::string(scorer),
                         sim::format_utc_timestamp(std::chrono::system_clock::now())};
  std::string line;
  try {
    line = nlohmann::json{{"label", score.label},
                          {"note", score.note},
                          {"scorer", score.scorer},
                          {"scored_at", score.scored_at}}
               .dump() +
           "\n";
  } catch (const nlohmann::json::type_error&) {
    throw sim::InputError("episode '" + score.episode_id + "': the note or scorer is not UTF-8");
  }

  Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  {
    Statement known = x.statement("SELECT 1 FROM episodes WHERE id = ?1");
    known.bind_text(1, id);
    if (!known.next()) {
      throw sim::InputError("episode '" + score.episode_id + "': not in the index");
    }
  }

  // the scores file is the record: it is on disk before the index hears of the score
  const fs::path path = x.scores_path(id);
  const bool created = !fs::exists(path);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw std::runtime_error("cannot open " + path.string() + ": " + std::strerror(errno));
  }
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) &&
                       ::fsync(fd) == 0;
  const int saved_errno = errno;
  ::close(fd);
  if (!written) {
    throw std::runtime_error("cannot append to " + path.string() + ": " +
                             std::strerror(saved_errno));
  }
  if (created) {
    const int dir_fd = ::open(x.dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir_fd >= 0) {
      ::fsync(dir_fd);
      ::close(dir_fd);
    }
  }
  x.exec("BEGIN IMMEDIATE");
  try {
    x.insert_score(score);
    x.set_scores_bytes(id, size_or_zero(path));
    x.exec("COMMIT");
  } catch (...) {
    x.exec("ROLLBACK");
    throw;
  }
  return score;
}

std::vector<HumanScore> EpisodeIndex::human_scores(std::string_view id) const {
  require_valid_id(id);
  const Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  Statement rows = x.statement(
      "SELECT label, note, scorer, scored_at FROM human_scores WHERE episode_id = ?1 "
      "ORDER BY seq");
  rows.bind_text(1, id);
  std::vector<HumanScore> out;
  while (rows.next()) {
    out.push_back({std::string(id), rows.text(0), rows.text(1), rows.text(2), rows.text(3)});
  }
  return out;
}

std::vector<TaskDriverStats> EpisodeIndex::stats() const {
  const Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  Statement rows = x.statement(R"sql(
SELECT e.scene, e.task, e.driver, COUNT(*), TOTAL(e.success), AVG(e.partial), COUNT(h.seq),
       TOTAL(h.label = 'success')
FROM episodes e
LEFT JOIN human_scores h
  ON h.seq = (SELECT MAX(seq) FROM human_scores WHERE episode_id = e.id)
WHERE e.scored = 1
GROUP BY e.scene, e.task, e.driver ORDER BY e.scene, e.task, e.driver)sql");
  std::vector<TaskDriverStats> out;
  while (rows.next()) {
    out.push_back({rows.text(0), rows.text(1), rows.text(2), static_cast<int>(rows.integer(3)),
                   static_cast<int>(rows.real(4)), rows.real(5), static_cast<int>(rows.integer(6)),
                   static_cast<int>(rows.real(7))});
  }
  return out;
}

ReconcileReport EpisodeIndex::reconcile() {
  Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  return x.reconcile(false);
}

ReconcileReport EpisodeIndex::rebuild() {
  Impl& x = *impl_;
  const std::lock_guard lock(x.mutex);
  return x.reconcile(true);
}

}  // namespace tra::station
