// What every catalog implementation shares (catalog.h): names, hashes, the clock, tokens, and
// openCatalog(), which picks the implementation from a URL.
#include "patina/catalog/catalog.h"

#include <openssl/evp.h>
#include <openssl/rand.h>

#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <utility>

#include "catalog_util.h"
#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog_errors.h"
#include "patina/catalog/postgres_catalog.h"
#include "patina/catalog/sqlite_catalog.h"

namespace patina::catalog {

using protocol::Status;
using protocol::StatusOr;

protocol::Status unavailableError(const std::string& detail) {
  std::string message(kUnavailablePrefix);
  message.append(detail);
  return protocol::ioError(std::move(message));
}

bool isUnavailable(const protocol::Status& status) {
  return status.code() == protocol::StatusCode::kIoError && status.message().starts_with(kUnavailablePrefix);
}

std::string hexOf(const unsigned char* bytes, std::size_t n) {
  static const char kHex[] = "0123456789abcdef";
  std::string out(n * 2, '0');
  for (std::size_t i = 0; i < n; ++i) {
    out[2 * i] = kHex[bytes[i] >> 4];
    out[2 * i + 1] = kHex[bytes[i] & 15];
  }
  return out;
}

std::string randomHex(std::size_t bytes) {
  std::vector<unsigned char> buffer(bytes);
  if (RAND_bytes(buffer.data(), static_cast<int>(bytes)) != 1) return {};
  return hexOf(buffer.data(), bytes);
}

JobState parseJobState(std::string_view s) {
  if (s == "running") return JobState::kRunning;
  if (s == "done") return JobState::kDone;
  if (s == "failed") return JobState::kFailed;
  if (s == "cancelled") return JobState::kCancelled;
  return JobState::kQueued;
}

const char* roleName(Role role) {
  switch (role) {
    case Role::kViewer: return "viewer";
    case Role::kStaff: return "staff";
    case Role::kAdmin: return "admin";
  }
  return "viewer";
}

std::optional<Role> parseRole(std::string_view name) {
  if (name == "viewer") return Role::kViewer;
  if (name == "staff") return Role::kStaff;
  if (name == "admin") return Role::kAdmin;
  return std::nullopt;
}

const char* jobStateName(JobState state) {
  switch (state) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kDone: return "done";
    case JobState::kFailed: return "failed";
    case JobState::kCancelled: return "cancelled";
  }
  return "queued";
}

std::string sha256Hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &n, EVP_sha256(), nullptr);
  return hexOf(digest, n);
}

Catalog::Catalog() {
  now_ms_ = [] {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  };
}

void Catalog::setClock(std::function<std::int64_t()> now_ms) { now_ms_ = std::move(now_ms); }

std::int64_t Catalog::nowMs() const { return now_ms_(); }

StatusOr<int> JobQueue::sweepOrphanFiles(const std::filesystem::path& data_dir, std::int64_t grace_ms) {
  blobstore::LocalBlobStore blobs(data_dir);
  return sweepOrphanFiles(blobs, data_dir / "staging", grace_ms);
}

std::optional<std::string> Token::refusalAt(std::int64_t now_ms) const {
  if (revoked_ms) return std::string("token revoked");
  if (expires_ms && now_ms >= *expires_ms) return std::string("token expired");
  return std::nullopt;
}

StatusOr<std::pair<std::string, Token>> Catalog::createToken(Role role, const std::string& label,
                                                             std::optional<std::int64_t> expires_ms) {
  std::string secret = "pt_" + randomHex(24);
  if (secret.size() != 51) return protocol::internalError("catalog: no random bytes for a token");
  PATINA_ASSIGN_OR_RETURN(Token token, ensureToken(secret, role, label, expires_ms));
  return std::make_pair(secret, token);
}

StatusOr<Catalog::NewSession> Catalog::createSession(std::int64_t token_id, std::int64_t expires_ms) {
  NewSession created;
  created.secret = randomHex(32);
  created.csrf = randomHex(24);
  if (created.secret.size() != 64 || created.csrf.size() != 48) {
    return protocol::internalError("catalog: no random bytes for a session");
  }
  PATINA_ASSIGN_OR_RETURN(created.session,
                          insertSession(sha256Hex(created.secret), sha256Hex(created.csrf), token_id, expires_ms));
  return created;
}

StatusOr<std::unique_ptr<Catalog>> Catalog::open(const std::filesystem::path& file) {
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<SqliteCatalog> opened, SqliteCatalog::open(file));
  return std::unique_ptr<Catalog>(std::move(opened));
}

StatusOr<std::unique_ptr<Catalog>> openCatalog(const std::string& url) {
  if (url.starts_with("sqlite:")) {
    std::string file = url.substr(7);
    if (file.empty()) return protocol::invalidArgument("catalog: sqlite: URL names no file");
    return Catalog::open(file);
  }
  if (url.starts_with("postgresql://") || url.starts_with("postgres://")) {
    PATINA_ASSIGN_OR_RETURN(std::unique_ptr<PostgresCatalog> opened, PostgresCatalog::open(url));
    return std::unique_ptr<Catalog>(std::move(opened));
  }
  return protocol::invalidArgument("catalog: unsupported URL " + url + " (want sqlite:PATH or postgresql://...)");
}

std::vector<std::string> contentHashesIn(std::string_view inputs_json) {
  std::vector<std::string> out;
  auto hex = [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); };
  for (std::size_t at = inputs_json.find('"'); at != std::string_view::npos; at = inputs_json.find('"', at + 1)) {
    if (at + 65 >= inputs_json.size() || inputs_json[at + 65] != '"') continue;
    std::string_view candidate = inputs_json.substr(at + 1, 64);
    if (std::all_of(candidate.begin(), candidate.end(), hex)) {
      out.emplace_back(candidate);
      at += 65;  // the closing quote is not the next string's opening one
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::string defaultCatalogUrl(const std::filesystem::path& data_dir) {
  return "sqlite:" + (data_dir / "patina.sqlite").string();
}

StatusOr<Version> publishStagedVersion(Catalog& catalog, std::int64_t job_id, const std::string& worker,
                                       const std::filesystem::path& data_dir, const std::filesystem::path& staged_file,
                                       const std::string& stages_json) {
  namespace fs = std::filesystem;
  PATINA_ASSIGN_OR_RETURN(Job job, catalog.job(job_id));
  PATINA_ASSIGN_OR_RETURN(std::vector<Version> versions, catalog.listVersions(job.model_id));
  int number = 1;
  for (const Version& v : versions) number = std::max(number, v.number + 1);
  std::error_code ec;
  const bool folder = fs::is_directory(staged_file, ec);
  const fs::path model_folder = data_dir / "models" / std::to_string(job.model_id);
  fs::create_directories(model_folder, ec);
  fs::path placed;
  for (;; ++number) {  // past any number an unswept orphan holds
    placed = model_folder / (std::to_string(number) + (folder ? "" : ".sqlite"));
    if (::renameat2(AT_FDCWD, staged_file.c_str(), AT_FDCWD, placed.c_str(), RENAME_NOREPLACE) == 0) break;
    const int err = errno;
    if (err != EEXIST && err != ENOTEMPTY) {
      return protocol::ioError("catalog: cannot move " + staged_file.string() + " to " + placed.string() + ": " +
                               std::generic_category().message(err));
    }
  }
  ::utimensat(AT_FDCWD, placed.c_str(), nullptr, 0);  // now: inside the sweep's grace
  StatusOr<Version> published = catalog.publishVersion(job_id, worker, data_dir, placed, stages_json);
  if (!published.isOk() && !isUnavailable(published.status())) {
    // Certainly not published (a catalog that could not be reached may have committed: then the
    // file stays where its row says, or the next sweep removes it).
    ::renameat2(AT_FDCWD, placed.c_str(), AT_FDCWD, staged_file.c_str(), RENAME_NOREPLACE);
  }
  return published;
}

}  // namespace patina::catalog
