// Small RAII wrappers over the SQLite C API used by the catalog and the model-file reader:
// a prepared Statement with bound parameters only, and an IMMEDIATE Transaction that rolls
// back unless committed.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "patina/protocol/status.h"

namespace patina::catalog {

class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) : db_(db) {
    rc_ = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &stmt_, nullptr);
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  bool ok() const { return stmt_ != nullptr && rc_ == SQLITE_OK; }

  Statement& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, int v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, double v) { return check(sqlite3_bind_double(stmt_, i, v)); }
  Statement& bind(int i, std::string_view v) {
    return check(sqlite3_bind_text64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bindNull(int i) { return check(sqlite3_bind_null(stmt_, i)); }
  Statement& bind(int i, std::optional<std::int64_t> v) { return v ? bind(i, *v) : bindNull(i); }

  // Steps once: true when a row is available. failed() tells an error from the end of rows.
  bool step() {
    if (!ok()) return false;
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) {
      rc_ = rc;
      message_ = sqlite3_errmsg(db_);
    }
    return false;
  }
  bool failed() const { return rc_ != SQLITE_OK; }
  void reset() { sqlite3_reset(stmt_); }

  std::int64_t int64(int col) { return sqlite3_column_int64(stmt_, col); }
  double real(int col) { return sqlite3_column_double(stmt_, col); }
  bool boolean(int col) { return sqlite3_column_int64(stmt_, col) != 0; }
  bool isNull(int col) { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::string text(int col) {
    const unsigned char* p = sqlite3_column_text(stmt_, col);
    if (p == nullptr) return {};
    return std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col)));
  }
  std::string_view blob(int col) {
    const void* p = sqlite3_column_blob(stmt_, col);
    if (p == nullptr) return {};
    return {static_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))};
  }

  // The failure as a Status: constraint violations are the caller's input (invalidArgument).
  protocol::Status error(const std::string& what) const {
    std::string message = message_.empty() ? std::string(sqlite3_errmsg(db_)) : message_;
    if ((rc_ & 0xff) == SQLITE_CONSTRAINT) {
      return protocol::invalidArgument("catalog: " + what + ": " + message);
    }
    return protocol::ioError("catalog: " + what + ": " + message);
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK && rc_ == SQLITE_OK) {
      rc_ = rc;
      message_ = sqlite3_errmsg(db_);
    }
    return *this;
  }

  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
  std::string message_;
};

// BEGIN IMMEDIATE ... COMMIT; rolls back in the destructor unless commit() succeeded.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) {}
  ~Transaction() {
    if (open_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  protocol::Status begin() {
    if (sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
      return protocol::ioError(std::string("catalog: cannot begin transaction: ") + sqlite3_errmsg(db_));
    }
    open_ = true;
    return protocol::Status::ok();
  }
  protocol::Status commit() {
    if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
      return protocol::ioError(std::string("catalog: cannot commit: ") + sqlite3_errmsg(db_));
    }
    open_ = false;
    return protocol::Status::ok();
  }

 private:
  sqlite3* db_;
  bool open_ = false;
};

}  // namespace patina::catalog
