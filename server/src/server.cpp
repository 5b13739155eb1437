// The server object: catalog, version cache, job watcher, listener, io threads, workers.
#include "server.h"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>

#include <malloc.h>

#include <cstring>
#include <iostream>
#include <thread>

#include <nlohmann/json.hpp>

#include "listener.h"
#include "server_context.h"
#include "worker_supervisor.h"

namespace patina::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace fs = std::filesystem;
using protocol::Status;
using protocol::StatusOr;

// ---------------------------------------------------------------------------------------------
// VersionCache

StatusOr<std::shared_ptr<OpenVersion>> VersionCache::get(catalog::Catalog& catalog, const fs::path& data_dir,
                                                         std::int64_t model_id, int number) {
  {
    std::lock_guard lock(mutex_);
    auto it = versions_.find({model_id, number});
    if (it != versions_.end()) return it->second;
  }
  PATINA_ASSIGN_OR_RETURN(catalog::Model model, catalog.model(model_id));
  PATINA_ASSIGN_OR_RETURN(catalog::Version version, catalog.versionByNumber(model_id, number));
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<catalog::ModelFile> file, catalog::ModelFile::open(data_dir / version.path));
  auto open = std::make_shared<OpenVersion>();
  open->model_id = model_id;
  open->number = number;
  open->is_public = model.is_public;
  open->index_etag = strongEtag(catalog::sha256Hex(file->indexJson()));
  open->index_gzip = gzipCompress(file->indexJson());
  open->file = std::move(file);
  std::lock_guard lock(mutex_);
  auto [it, inserted] = versions_.emplace(std::make_pair(model_id, number), open);
  return it->second;
}

StatusOr<catalog::Chunk> VersionCache::chunk(OpenVersion& version, std::int64_t node_id) {
  {
    std::shared_lock lock(version.chunks_mutex);
    auto it = version.chunks.find(node_id);
    if (it != version.chunks.end()) return it->second;
  }
  PATINA_ASSIGN_OR_RETURN(catalog::Chunk chunk, version.file->chunk(node_id));
  // Published versions are immutable: a cached chunk never goes stale. Past the budget, chunks
  // are read from the file each time instead.
  if (cached_bytes_.load() + chunk.bytes->size() <= budget_) {
    std::unique_lock lock(version.chunks_mutex);
    if (version.chunks.emplace(node_id, chunk).second) cached_bytes_ += chunk.bytes->size();
  }
  return chunk;
}

// ---------------------------------------------------------------------------------------------
// ImmutableResponseCache

namespace {
std::string keyOf(std::string_view path, bool gzip) {
  std::string key;
  key.reserve(path.size() + 1);
  key += gzip ? 'g' : 'i';
  key += path;
  return key;
}
}  // namespace

std::shared_ptr<const ImmutableResponseCache::Entry> ImmutableResponseCache::find(std::string_view path,
                                                                                   bool gzip) const {
  char buffer[512];
  if (path.size() + 1 > sizeof buffer) return nullptr;
  buffer[0] = gzip ? 'g' : 'i';
  std::memcpy(buffer + 1, path.data(), path.size());
  std::shared_lock lock(mutex_);
  auto it = entries_.find(std::string_view(buffer, path.size() + 1));
  return it == entries_.end() ? nullptr : it->second;
}

void ImmutableResponseCache::insert(std::string_view path, bool gzip, const Response& response,
                                    std::shared_ptr<const std::string> body) {
  http::response_serializer<http::string_body> serializer{response};
  serializer.split(true);
  auto entry = std::make_shared<Entry>();
  beast::error_code ec;
  while (!serializer.is_header_done()) {
    serializer.next(ec, [&](beast::error_code&, const auto& buffers) {
      for (auto b : beast::buffers_range_ref(buffers)) entry->head.append(static_cast<const char*>(b.data()), b.size());
      serializer.consume(beast::buffer_bytes(buffers));
    });
    if (ec) return;
  }
  entry->body = std::move(body);
  std::size_t bytes = entry->head.size() + entry->body->size() + path.size() + 64;
  std::unique_lock lock(mutex_);
  if (bytes_ + bytes > budget_) return;
  if (entries_.emplace(keyOf(path, gzip), std::move(entry)).second) bytes_ += bytes;
}

// ---------------------------------------------------------------------------------------------
// JobWatcher

JobWatcher::JobWatcher(catalog::Catalog& catalog) : catalog_(catalog) {
  thread_ = std::thread([this] { run(); });
}

JobWatcher::~JobWatcher() { stop(); }

void JobWatcher::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::uint64_t JobWatcher::subscribe(std::int64_t job_id, Callback callback) {
  std::lock_guard lock(mutex_);
  std::uint64_t id = next_id_++;
  subscriptions_[id] = Subscription{job_id, std::move(callback), {}};
  wake_.notify_all();
  return id;
}

void JobWatcher::unsubscribe(std::uint64_t subscription) {
  std::lock_guard lock(mutex_);
  subscriptions_.erase(subscription);
}

std::size_t JobWatcher::subscriptionCount() {
  std::lock_guard lock(mutex_);
  return subscriptions_.size();
}

void JobWatcher::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    std::set<std::int64_t> jobs;
    for (const auto& [id, s] : subscriptions_) jobs.insert(s.job_id);
    lock.unlock();
    std::map<std::int64_t, std::string> current;
    for (std::int64_t job : jobs) {
      auto j = catalog_.job(job);
      if (j.isOk()) current[job] = jobJson(*j).dump();
    }
    if (trim_.exchange(false)) ::malloc_trim(0);
    lock.lock();
    for (auto& [id, s] : subscriptions_) {
      auto it = current.find(s.job_id);
      if (it == current.end() || it->second == s.last_sent) continue;
      s.last_sent = it->second;
      s.callback(it->second);
    }
    wake_.wait_for(lock, std::chrono::milliseconds(200), [&] { return stop_; });
  }
}

// ---------------------------------------------------------------------------------------------
// Server

// One io_context per thread (concurrency hint 1): a connection lives on one of them from accept
// to close, so its handlers run where its socket's events arrive. With one shared io_context
// run by every thread, each event woke another thread to run its handler (futex wakeups and
// task switches were most of the time of an index request under load; docs/benchmarks.md).
struct Server::Impl {
  ServerContext context;
  std::vector<std::unique_ptr<net::io_context>> iocs;
  std::vector<net::executor_work_guard<net::io_context::executor_type>> keep_running;
  std::shared_ptr<Listener> listener;
  std::vector<std::thread> threads;
  std::unique_ptr<WorkerSupervisor> supervisor;
  std::mutex stop_mutex;
  bool stopping = false;
  std::unique_ptr<net::steady_timer> grace_timer;
  std::thread drain;

  void stopLoops() {
    for (auto& ioc : iocs) ioc->stop();
  }
  bool loopsStopped() const {
    for (const auto& ioc : iocs) {
      if (!ioc->stopped()) return false;
    }
    return true;
  }
};

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->context.options = std::move(options);
}

Server::~Server() {
  stop(0);
  wait();
  if (impl_->context.jobs) impl_->context.jobs->stop();
  // Sessions (and their sinks) go before the catalog they use.
  impl_->listener.reset();
  impl_->keep_running.clear();
  impl_->iocs.clear();
}

Status Server::start() {
  ServerContext& ctx = impl_->context;
  const ServerOptions& options = ctx.options;
  if (options.data_dir.empty()) return protocol::invalidArgument("--data DIR is required");
  std::error_code ec;
  for (const char* sub : {"uploads", "uploads/tmp", "uploads/partial", "models", "staging"}) {
    fs::create_directories(options.data_dir / sub, ec);
    if (ec) return protocol::ioError("cannot create " + (options.data_dir / sub).string() + ": " + ec.message());
  }
  // PUT uploads cut off by a previous crash.
  for (const auto& e : fs::directory_iterator(options.data_dir / "uploads" / "tmp", ec)) fs::remove(e.path(), ec);
  PATINA_ASSIGN_OR_RETURN(ctx.catalog, catalog::Catalog::open(options.data_dir / "patina.sqlite"));
  if (const char* admin = std::getenv("PATINA_ADMIN_TOKEN"); admin != nullptr && *admin != 0) {
    auto seeded = ctx.catalog->ensureToken(admin, catalog::Role::kAdmin, "PATINA_ADMIN_TOKEN");
    if (!seeded.isOk()) return seeded.status();
  }
  ctx.versions = std::make_unique<VersionCache>(512u << 20);
  // Bodies here are mostly the version cache's own chunk buffers (shared, not copied).
  ctx.responses = std::make_unique<ImmutableResponseCache>(512u << 20);
  ctx.jobs = std::make_unique<JobWatcher>(*ctx.catalog);
  registerApiRoutes(ctx.router);
  for (const Route& route : ctx.router.routes()) {
    if (route.method != http::verb::get) continue;
    if (route.pattern == "/api/models/{id}/versions/{version}/index.json") ctx.index_route = &route;
    if (route.pattern == "/api/models/{id}/versions/{version}/nodes/{node}") ctx.chunk_route = &route;
  }
  if (!options.web_dir.empty() && fs::is_directory(options.web_dir, ec)) {
    ctx.web_root = fs::canonical(options.web_dir, ec);
  }
  int threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<net::io_context*> session_iocs;
  for (int i = 0; i < threads; ++i) {
    impl_->iocs.push_back(std::make_unique<net::io_context>(1));
    impl_->keep_running.push_back(net::make_work_guard(*impl_->iocs.back()));
    session_iocs.push_back(impl_->iocs.back().get());
  }
  impl_->listener = std::make_shared<Listener>(*impl_->iocs.front(), std::move(session_iocs), ctx);
  boost::system::error_code addr_ec;
  auto address = net::ip::make_address(options.bind, addr_ec);
  if (addr_ec) return protocol::invalidArgument("--bind: '" + options.bind + "' is not an IP address");
  PATINA_RETURN_IF_ERROR(impl_->listener->open({address, options.port}));
  impl_->listener->run();
  if (options.workers > 0) {
    fs::path binary = options.bake_binary;
    if (binary.empty()) binary = fs::read_symlink("/proc/self/exe", ec).parent_path() / "patina-bake";
    impl_->supervisor = std::make_unique<WorkerSupervisor>(binary, options.data_dir, options.workers, options.worker_args);
    impl_->supervisor->start();
  }
  for (int i = 0; i < threads; ++i) {
    impl_->threads.emplace_back([ioc = impl_->iocs[i].get()] { ioc->run(); });
  }
  return Status::ok();
}

unsigned short Server::port() const { return impl_->listener ? impl_->listener->port() : 0; }

void Server::stop(int grace_ms) {
  std::lock_guard lock(impl_->stop_mutex);
  if (impl_->stopping || impl_->iocs.empty()) return;
  impl_->stopping = true;
  ServerContext& ctx = impl_->context;
  ctx.shutting_down = true;
  impl_->listener->stop();
  {
    std::lock_guard sessions(ctx.sessions_mutex);
    for (auto& [id, close] : ctx.idle_closers) close();
  }
  if (impl_->supervisor) impl_->supervisor->stop();
  // In-flight requests finish on their own; past the grace period the loop is stopped.
  impl_->grace_timer = std::make_unique<net::steady_timer>(*impl_->iocs.front(), std::chrono::milliseconds(grace_ms));
  impl_->grace_timer->async_wait([this](boost::system::error_code) { impl_->stopLoops(); });
  // Once no connection is left, stop early.
  impl_->drain = std::thread([this] {
    while (impl_->context.connections.load() > 0 && !impl_->loopsStopped()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    impl_->stopLoops();
  });
}

void Server::wait() {
  for (auto& t : impl_->threads) {
    if (t.joinable()) t.join();
  }
  impl_->threads.clear();
  if (impl_->drain.joinable()) impl_->drain.join();
  if (impl_->supervisor) impl_->supervisor->wait();
}

}  // namespace patina::server
