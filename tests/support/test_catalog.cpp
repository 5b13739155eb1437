// The integration tests' catalog (test_catalog.h).
#include "test_catalog.h"

#include <cstdlib>
#include <map>
#include <mutex>
#include <stdexcept>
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

}  // namespace patina::testsupport
