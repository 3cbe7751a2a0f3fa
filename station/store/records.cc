#include "store/records.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>

#include "sim/episodes/episode_file.h"
#include "store/sqlite.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
constexpr int kBusyTimeoutMs = 5000;

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS records (
  kind TEXT NOT NULL, id TEXT NOT NULL, body TEXT NOT NULL, PRIMARY KEY (kind, id)
);
)sql";

bool is_plain_name(std::string_view name) {
  if (name.empty() || name.size() > 32) return false;
  for (const char c : name) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

std::string id_of(const nlohmann::json& record) {
  if (!record.is_object()) throw std::invalid_argument("a record must be a JSON object");
  const auto id = record.find("id");
  if (id == record.end() || !id->is_string() || !sim::is_valid_episode_id(id->get<std::string>())) {
    throw std::invalid_argument("a record's \"id\" must be 1 to 64 characters of [A-Za-z0-9_-]");
  }
  return id->get<std::string>();
}

}  // namespace

void write_file_atomically(const fs::path& path, std::string_view text) {
  std::string name = ".";  // built in steps: GCC 12 warns falsely on "." + string
  name += path.filename().string();
  name += ".tmp";
  const fs::path temporary = path.parent_path() / name;
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(path.string() + ": cannot write");
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n <= 0) break;
    written += static_cast<std::size_t>(n);
  }
  const bool ok = written == text.size() && ::fsync(fd) == 0;
  ::close(fd);
  std::error_code error;
  if (ok) fs::rename(temporary, path, error);
  if (!ok || error) {
    fs::remove(temporary, error);
    throw std::runtime_error(path.string() + ": cannot write" + (ok ? ": " + error.message() : ""));
  }
}

struct RecordStore::Impl {
  fs::path folder;
  std::string kind;
  std::string context;  // "records 'jobs' of '<store>/index.sqlite'"
  mutable std::mutex mutex;
  sqlite::Database db;
  std::vector<std::string> unreadable;

  sqlite::Statement statement(const std::string& sql) const {
    return sqlite::Statement(db.get(), sql, context);
  }

  void upsert(const std::string& id, const std::string& body) const {
    statement("INSERT OR REPLACE INTO records (kind, id, body) VALUES (?, ?, ?)")
        .bind_text(1, kind)
        .bind_text(2, id)
        .bind_text(3, body)
        .run();
  }

  // the table made to match the files
  void reconcile() {
    std::map<std::string, std::string> on_disk;
    unreadable.clear();
    for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
      const fs::path& path = entry.path();
      if (!entry.is_regular_file() || path.extension() != ".json" || path.filename().string()[0] == '.') continue;
      try {
        std::ifstream in(path);
        const nlohmann::json record = nlohmann::json::parse(in);
        const std::string id = id_of(record);
        if (id != path.stem().string()) throw std::invalid_argument("its id is '" + id + "'");
        on_disk[id] = record.dump();
      } catch (const std::exception& e) {
        unreadable.push_back(path.string() + ": " + e.what());
      }
    }
    sqlite::exec(db.get(), "BEGIN IMMEDIATE", context);
    try {
      std::map<std::string, std::string> indexed;
      sqlite::Statement rows = statement("SELECT id, body FROM records WHERE kind = ?");
      rows.bind_text(1, kind);
      while (rows.next()) indexed[rows.text(0)] = rows.text(1);
      for (const auto& [id, body] : on_disk) {
        const auto it = indexed.find(id);
        if (it == indexed.end() || it->second != body) upsert(id, body);
      }
      for (const auto& [id, body] : indexed) {
        if (!on_disk.count(id)) {
          statement("DELETE FROM records WHERE kind = ? AND id = ?").bind_text(1, kind).bind_text(2, id).run();
        }
      }
      sqlite::exec(db.get(), "COMMIT", context);
    } catch (...) {
      sqlite::exec(db.get(), "ROLLBACK", context);
      throw;
    }
  }
};

RecordStore::RecordStore(const fs::path& store, std::string kind) : impl_(std::make_unique<Impl>()) {
  if (!is_plain_name(kind)) throw std::invalid_argument("record kind '" + kind + "': not a plain name");
  impl_->folder = store / kind;
  impl_->kind = std::move(kind);
  const fs::path database = store / "index.sqlite";
  impl_->context = "records '" + impl_->kind + "' of '" + database.string() + "'";
  std::error_code error;
  fs::create_directories(impl_->folder, error);
  if (error) throw std::runtime_error(impl_->folder.string() + ": cannot create: " + error.message());
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(database.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  impl_->db.reset(raw);
  if (rc != SQLITE_OK) {
    throw std::runtime_error(impl_->context + ": cannot open: " + (raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc)));
  }
  sqlite3_busy_timeout(raw, kBusyTimeoutMs);
  sqlite::exec(raw, "PRAGMA journal_mode = WAL", impl_->context);
  sqlite::exec(raw, kSchema, impl_->context);
  impl_->reconcile();
}

RecordStore::~RecordStore() = default;

void RecordStore::put(const nlohmann::json& record) {
  const std::string id = id_of(record);
  const std::string body = record.dump();
  std::lock_guard lock(impl_->mutex);
  write_file_atomically(impl_->folder / (id + ".json"), record.dump(1) + "\n");
  impl_->upsert(id, body);
}

std::optional<nlohmann::json> RecordStore::get(std::string_view id) const {
  std::lock_guard lock(impl_->mutex);
  sqlite::Statement row = impl_->statement("SELECT body FROM records WHERE kind = ? AND id = ?");
  row.bind_text(1, impl_->kind).bind_text(2, id);
  if (!row.next()) return std::nullopt;
  return nlohmann::json::parse(row.text(0));
}

std::vector<nlohmann::json> RecordStore::all() const {
  std::lock_guard lock(impl_->mutex);
  sqlite::Statement rows = impl_->statement("SELECT body FROM records WHERE kind = ? ORDER BY id");
  rows.bind_text(1, impl_->kind);
  std::vector<nlohmann::json> out;
  while (rows.next()) out.push_back(nlohmann::json::parse(rows.text(0)));
  return out;
}

std::string RecordStore::next_id(std::string_view prefix) const {
  long largest = 0;
  for (const nlohmann::json& record : all()) {
    const std::string id = record.at("id").get<std::string>();
    if (id.size() != prefix.size() + 6 || id.compare(0, prefix.size(), prefix) != 0) continue;
    largest = std::max(largest, std::strtol(id.c_str() + prefix.size(), nullptr, 10));
  }
  char digits[32];
  std::snprintf(digits, sizeof digits, "%06ld", largest + 1);
  return std::string(prefix) + digits;
}

const std::vector<std::string>& RecordStore::unreadable() const { return impl_->unreadable; }
const fs::path& RecordStore::folder() const { return impl_->folder; }

}  // namespace tra::station
