// Whole answers to GET requests for immutable URLs (ImmutableResponseCache).
#pragma once

#include <functional>
#include <memory>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <unordered_map>

#include "http_util.h"

namespace patina::server {

// Whole answers to GET requests for immutable URLs (a published version's index and its chunks),
// ready to write: the serialized status line and header fields, and the body, shared with the
// version cache where it is a chunk. An entry is made from what the route itself answered
// (finalized, keep-alive), so the bytes are exactly the route's; only 200 answers to requests
// without a token, Range or conditional header are kept, looked up by decoded path and by
// whether the client accepts gzip (the only request header those answers depend on). Published
// versions never change (a version published later has other URLs), but a model can be made
// private or deleted: through this server, eraseModel drops its entries at once; through another
// server sharing the catalog, an entry older than `max_age_ms` is not answered (the route, which
// checks the model, answers and the entry is made again), so no anonymous answer outlives such a
// change by more than that. Past the byte budget nothing more is kept (those requests take the
// route as before). Thread-safe.
class ImmutableResponseCache {
 public:
  struct Entry {
    std::string head;                         // status line, header fields, empty line
    std::shared_ptr<const std::string> body;  // the whole body
    std::int64_t made_ms = 0;                 // steady-clock ms when it was kept
  };
  explicit ImmutableResponseCache(std::size_t budget_bytes, std::int64_t max_age_ms = 1000)
      : budget_(budget_bytes), max_age_ms_(max_age_ms) {}
  std::shared_ptr<const Entry> find(std::string_view path, bool gzip) const;
  // Keeps `response` (already finalized) under (path, gzip); `body` holds its body bytes.
  // Replaces an entry that is there (one too old to be answered).
  void insert(std::string_view path, bool gzip, const Response& response, std::shared_ptr<const std::string> body);
  // Drops every entry under /api/models/<id>/ (the model became private or was deleted).
  void eraseModel(std::int64_t model_id);

 private:
  struct KeyHash {
    using is_transparent = void;
    std::size_t operator()(std::string_view key) const { return std::hash<std::string_view>{}(key); }
  };
  mutable std::shared_mutex mutex_;
  std::unordered_map<std::string, std::shared_ptr<const Entry>, KeyHash, std::equal_to<>> entries_;
  static std::size_t sizeOf(const std::string& key, const Entry& entry);
  std::size_t budget_;
  std::int64_t max_age_ms_;
  std::size_t bytes_ = 0;
};

}  // namespace patina::server
