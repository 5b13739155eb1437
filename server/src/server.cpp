// The server object: catalog, version cache, job watcher, listener, io threads, workers.
#include "server.h"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>

#include <cstring>
#include <iostream>
#include <thread>

#include <nlohmann/json.hpp>

#include "listener.h"
#include "routes.h"
#include "server_context.h"
#include "worker_supervisor.h"

namespace patina::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace fs = std::filesystem;
using protocol::Status;
using protocol::StatusOr;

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

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>()) { impl_->context.options = std::move(options); }

namespace {

// Each supervised worker's arguments: the server's catalog (when not the default) and --worker-arg.
std::vector<std::string> workerArgs(const ServerOptions& options) {
  std::vector<std::string> args;
  if (!options.catalog_url.empty()) args = {"--catalog", options.catalog_url};
  args.insert(args.end(), options.worker_args.begin(), options.worker_args.end());
  return args;
}

}  // namespace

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
  fs::create_directories(options.data_dir, ec);
  if (ec) return protocol::ioError("cannot create " + options.data_dir.string() + ": " + ec.message());
  // Uploads cut off by a crash are pending blobs that a sweep removes (docs/blob_store.md), not
  // files this server may delete at start: another server sharing the store may be writing them.
  ctx.blobs = std::make_unique<blobstore::LocalBlobStore>(options.data_dir);
  PATINA_ASSIGN_OR_RETURN(
      ctx.catalog, catalog::openCatalog(options.catalog_url.empty() ? catalog::defaultCatalogUrl(options.data_dir)
                                                                    : options.catalog_url));
  if (const char* admin = std::getenv("PATINA_ADMIN_TOKEN"); admin != nullptr && *admin != 0) {
    auto seeded = ctx.catalog->ensureToken(admin, catalog::Role::kAdmin, "PATINA_ADMIN_TOKEN");
    if (!seeded.isOk()) return seeded.status();
  }
  ctx.versions = std::make_unique<VersionCache>(512u << 20, ctx.options.open_versions);
  // Bodies here are mostly the version cache's own chunk buffers (shared, not copied).
  ctx.responses = std::make_unique<ImmutableResponseCache>(512u << 20);
  ctx.jobs = std::make_unique<JobWatcher>(*ctx.catalog);
  // Last use written at most once a minute per token; other servers' revocations read twice a second.
  ctx.tokens = std::make_unique<TokenGuard>(*ctx.catalog, 60000, 500);
  ctx.limiter = std::make_unique<RateLimiter>(options.rate_per_minute, options.rate_burst);
  registerApiRoutes(ctx.router);
  for (const Route& route : ctx.router.routes()) {
    if (route.method != http::verb::get) continue;
    if (route.pattern == "/api/models/{id}/versions/{version}/index.json") ctx.index_route = &route;
    if (route.pattern == "/api/models/{id}/versions/{version}/nodes/{node}") ctx.chunk_route = &route;
  }
  if (!options.web_dir.empty() && fs::is_directory(options.web_dir, ec)) {
    ctx.web_root = fs::canonical(options.web_dir, ec);
  }
  int threads =
      options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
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
    impl_->supervisor =
        std::make_unique<WorkerSupervisor>(binary, options.data_dir, options.workers, workerArgs(options));
    impl_->supervisor->start();
  }
  for (int i = 0; i < threads; ++i) {
    impl_->threads.emplace_back([ioc = impl_->iocs[i].get()] {
      // The last line of the error boundary: an exception escaping an I/O handler (the
      // sessions catch what their routes throw) is logged and the loop goes on, instead of
      // ending the thread and with it the process.
      for (;;) {
        try {
          ioc->run();
          return;
        } catch (const std::exception& e) {
          std::cerr << "patina-server: internal error in an I/O handler: " << e.what() << "\n";
        } catch (...) {
          std::cerr << "patina-server: internal error in an I/O handler: a non-standard exception\n";
        }
      }
    });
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
