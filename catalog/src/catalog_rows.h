// The row readers every catalog implementation shares (sqlite_catalog.cpp, postgres_catalog.cpp):
// for each row struct of catalog.h, the list of its columns in the order SELECT and RETURNING
// name them, and `fields()`, its members in that same order. `readRow<Model>(cursor)` reads one
// row from a cursor over the current result row; a cursor is any type with
//   std::int64_t int64(int col); double real(int col); std::string text(int col);
//   bool boolean(int col); bool isNull(int col);
// (SQLite's Statement, PostgreSQL's PgRow). The column lists are plain SQL both dialects accept
// (`"offset"` is a quoted identifier in both).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <tuple>

#include "catalog_util.h"
#include "patina/catalog/catalog.h"

namespace patina::catalog {

inline constexpr const char* kModelColumns =
    "id, name, scene, is_public, inputs, current_version, created_ms, updated_ms";
inline auto fields(Model& m) {
  return std::tie(m.id, m.name, m.scene_json, m.is_public, m.inputs_json, m.current_version, m.created_ms,
                  m.updated_ms);
}

inline constexpr const char* kVersionColumns = "id, model_id, number, path, state, job_id, created_ms";
inline auto fields(Version& v) { return std::tie(v.id, v.model_id, v.number, v.path, v.state, v.job_id, v.created_ms); }

inline constexpr const char* kUploadColumns =
    "id, state, length, \"offset\", sha256, filename, metadata, created_ms, updated_ms";
inline auto fields(Upload& u) {
  return std::tie(u.id, u.state, u.length, u.offset, u.sha256, u.filename, u.metadata_json, u.created_ms, u.updated_ms);
}

inline constexpr const char* kJobColumns =
    "id, model_id, state, inputs, stage, progress, stages, error, attempts, max_attempts, worker, "
    "lease_until_ms, heartbeat_ms, version_id, created_ms, updated_ms";
inline auto fields(Job& j) {
  return std::tie(j.id, j.model_id, j.state, j.inputs_json, j.stage, j.progress, j.stages_json, j.error, j.attempts,
                  j.max_attempts, j.worker, j.lease_until_ms, j.heartbeat_ms, j.version_id, j.created_ms, j.updated_ms);
}

inline constexpr const char* kTokenColumns = "id, role, label, created_ms, expires_ms, last_used_ms, revoked_ms";
inline auto fields(Token& t) {
  return std::tie(t.id, t.role, t.label, t.created_ms, t.expires_ms, t.last_used_ms, t.revoked_ms);
}

inline constexpr const char* kSessionColumns = "id, token_id, csrf_sha256, created_ms, expires_ms";
inline auto fields(Session& s) { return std::tie(s.id, s.token_id, s.csrf_sha256, s.created_ms, s.expires_ms); }

inline constexpr const char* kAuditColumns = "id, at_ms, token_id, token_label, method, route, target, status, client";
inline auto fields(AuditEntry& a) {
  return std::tie(a.id, a.at_ms, a.token_id, a.token_label, a.method, a.route, a.target, a.status, a.client);
}

inline constexpr const char* kHotspotColumns =
    "id, model_id, ordinal, px, py, pz, nx, ny, nz, title, body, kind, target, revision, updated_ms";
inline auto fields(Hotspot& h) {
  return std::tie(h.id, h.model_id, h.ordinal, h.position, h.normal, h.title, h.body, h.kind, h.target, h.revision,
                  h.updated_ms);
}

inline constexpr const char* kPrintColumns = "id, model_id, version_id, job_id, request, files, created_ms";
inline auto fields(Print& p) {
  return std::tie(p.id, p.model_id, p.version_id, p.job_id, p.request_json, p.files_json, p.created_ms);
}

// A layout row without its key (the caller knows the model).
inline constexpr const char* kLayoutColumns = "document, revision, updated_ms";
inline auto fields(Layout& l) { return std::tie(l.document_json, l.revision, l.updated_ms); }

// Takes consecutive columns of a cursor's row into members, converting by the member's type.
template <typename Cursor>
class ColumnReader {
 public:
  explicit ColumnReader(Cursor& cursor) : cursor_(cursor) {}

  void take(std::int64_t& v) { v = cursor_.int64(next_++); }
  void take(int& v) { v = static_cast<int>(cursor_.int64(next_++)); }
  void take(double& v) { v = cursor_.real(next_++); }
  void take(bool& v) { v = cursor_.boolean(next_++); }
  void take(std::string& v) { v = cursor_.text(next_++); }
  void take(JobState& v) { v = parseJobState(cursor_.text(next_++)); }
  void take(Role& v) { v = parseRole(cursor_.text(next_++)).value_or(Role::kViewer); }
  void take(std::array<double, 3>& v) {
    for (double& x : v) take(x);
  }
  void take(std::optional<std::int64_t>& v) {
    v.reset();
    if (!cursor_.isNull(next_)) v = cursor_.int64(next_);
    ++next_;
  }

 private:
  Cursor& cursor_;
  int next_ = 0;
};

// One row of type Row (Model, Version, ...) from the cursor's current row.
template <typename Row, typename Cursor>
Row readRow(Cursor& cursor) {
  Row row;
  ColumnReader<Cursor> reader(cursor);
  std::apply([&](auto&... member) { (reader.take(member), ...); }, fields(row));
  return row;
}

}  // namespace patina::catalog
