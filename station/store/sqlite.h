#pragma once
// The store's few SQLite pieces: a prepared statement whose errors name the database, and the
// handles that close themselves. Internal to station/store.

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace tra::station::sqlite {

/// An SQLite failure; `code` is SQLite's result code.
class SqliteError final : public std::runtime_error {
 public:
  SqliteError(const std::string& message, int result_code)
      : std::runtime_error(message), code(result_code) {}
  bool corrupt() const { return (code & 0xff) == SQLITE_CORRUPT || (code & 0xff) == SQLITE_NOTADB; }
  int code;
};

struct DatabaseCloser {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using Database = std::unique_ptr<sqlite3, DatabaseCloser>;

struct StatementFinalizer {
  void operator()(sqlite3_stmt* statement) const { sqlite3_finalize(statement); }
};

// one prepared statement; errors name the database file and quote SQLite's message
class Statement final {
 public:
  Statement(sqlite3* db, const std::string& sql, const std::string& context)
      : db_(db), context_(context) {
    sqlite3_stmt* raw = nullptr;
    const int rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, nullptr);
    statement_.reset(raw);
    if (rc != SQLITE_OK) fail(rc);
  }

  Statement& bind_text(int index, std::string_view text) {
    check(sqlite3_bind_text(statement_.get(), index, text.data(), static_cast<int>(text.size()),
                            SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind_int(int index, std::int64_t value) {
    check(sqlite3_bind_int64(statement_.get(), index, value));
    return *this;
  }
  Statement& bind_real(int index, double value) {
    check(sqlite3_bind_double(statement_.get(), index, value));
    return *this;
  }
  Statement& bind_null(int index) {
    check(sqlite3_bind_null(statement_.get(), index));
    return *this;
  }
  template <typename T>
  Statement& bind_optional_text(int index, const std::optional<T>& text) {
    return text ? bind_text(index, *text) : bind_null(index);
  }

  /// Steps once: true when a row is ready.
  bool next() {
    const int rc = sqlite3_step(statement_.get());
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) fail(rc);
    return false;
  }
  void run() {
    while (next()) {
    }
  }

  bool is_null(int column) const {
    return sqlite3_column_type(statement_.get(), column) == SQLITE_NULL;
  }
  std::string text(int column) const {
    const auto* p = sqlite3_column_text(statement_.get(), column);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(statement_.get(), column)))
             : std::string();
  }
  std::int64_t integer(int column) const { return sqlite3_column_int64(statement_.get(), column); }
  double real(int column) const { return sqlite3_column_double(statement_.get(), column); }

 private:
  void check(int rc) const {
    if (rc != SQLITE_OK) fail(rc);
  }
  [[noreturn]] void fail(int rc) const {
    throw SqliteError(context_ + ": " + sqlite3_errmsg(db_), rc);
  }

  sqlite3* db_;
  std::string context_;
  std::unique_ptr<sqlite3_stmt, StatementFinalizer> statement_;
};

/// Runs `sql` (several statements allowed); throws SqliteError prefixed with `context`.
inline void exec(sqlite3* db, const char* sql, const std::string& context) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &message);
  if (rc != SQLITE_OK) {
    const std::string text = message ? message : sqlite3_errstr(rc);
    sqlite3_free(message);
    throw SqliteError(context + ": " + text, rc);
  }
}

}  // namespace tra::station::sqlite
