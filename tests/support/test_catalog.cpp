// The integration tests' catalog (test_catalog.h).
#include "test_catalog.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "postgres_fixture.h"

namespace patina::testsupport {

bool catalogIsPostgres() {
  const char* value = std::getenv("PATINA_TEST_CATALOG");
  std::string name = value != nullptr ? value : "";
  if (name.empty() || name == "sqlite") return false;
  if (name == "postgresql") return true;
  throw std::runtime_error("PATINA_TEST_CATALOG=" + name + " is neither sqlite nor postgresql");
}

std::string catalogUrlFor(const std::filesystem::path& data_dir) {
  if (!catalogIsPostgres()) return catalog::defaultCatalogUrl(data_dir);
  static std::mutex mutex;
  static std::map<std::string, std::string> urls;  // absolute data directory -> database URL
  std::lock_guard lock(mutex);
  std::string& url = urls[std::filesystem::absolute(data_dir).lexically_normal().string()];
  if (url.empty()) {
    url = freshDatabase("it");
    if (url.empty()) throw std::runtime_error("no PostgreSQL database for the test: " + sharedPostgres().error());
  }
  return url;
}

std::vector<std::string> catalogArgsFor(const std::filesystem::path& data_dir) {
  if (!catalogIsPostgres()) return {};
  return {"--catalog", catalogUrlFor(data_dir)};
}

protocol::StatusOr<std::unique_ptr<catalog::Catalog>> openCatalogFor(const std::filesystem::path& data_dir) {
  return catalog::openCatalog(catalogUrlFor(data_dir));
}

int runWorkerOnce(const std::filesystem::path& bake, const std::filesystem::path& data_dir,
                  const std::string& failpoint, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {bake.string(), "--data", data_dir.string(), "--exit-when-idle",
                                   "--lease-ms",  "1000",   "--heartbeat-ms",  "200",
                                   "--poll-ms",   "50"};
  const std::vector<std::string> catalog = catalogArgsFor(data_dir);
  args.insert(args.end(), catalog.begin(), catalog.end());
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    if (!std::string_view(*e).starts_with("PATINA_FAILPOINT=")) env_strings.emplace_back(*e);
  }
  if (!failpoint.empty()) env_strings.push_back("PATINA_FAILPOINT=" + failpoint);
  std::vector<char*> envp;
  envp.reserve(env_strings.size() + 1);
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()) != 0) {
    throw std::runtime_error("cannot start " + bake.string());
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

}  // namespace patina::testsupport
