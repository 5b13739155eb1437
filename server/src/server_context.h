// What every session and route shares: options, the catalog, the blob store, the cache of open published
// versions, the cache of immutable answers, the job watcher that feeds WebSocket subscribers,
// the route table, and connection bookkeeping. A plain aggregate: its parts are set up by
// Server::start (server.cpp).
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>

#include "immutable_response_cache.h"
#include "job_watcher.h"
#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog.h"
#include "rate_limiter.h"
#include "router.h"
#include "server.h"
#include "token_guard.h"
#include "version_cache.h"

namespace patina::server {

struct ServerContext {
  ServerOptions options;
  std::unique_ptr<catalog::Catalog> catalog;
  // Every file the server writes (uploads, hot-spot images images/<model>/<name>), under DATA.
  std::unique_ptr<blobstore::BlobStore> blobs;
  std::unique_ptr<VersionCache> versions;
  std::unique_ptr<ImmutableResponseCache> responses;
  // The routes whose GET answers may be kept in `responses` (index.json and chunks).
  const Route* index_route = nullptr;
  const Route* chunk_route = nullptr;
  std::unique_ptr<JobWatcher> jobs;
  std::unique_ptr<TokenGuard> tokens;    // last use, revocations for open sessions
  std::unique_ptr<RateLimiter> limiter;  // the heavy routes' buckets
  Router router;
  std::filesystem::path web_root;  // canonical, may be empty when absent
  std::atomic<int> connections{0};
  std::atomic<bool> shutting_down{false};
  // Sessions register a closer so shutdown can end idle keep-alive connections.
  std::mutex sessions_mutex;
  std::uint64_t next_session = 1;
  std::map<std::uint64_t, std::function<void()>> idle_closers;
};

}  // namespace patina::server
