// The router: path patterns split into segments once, matched segment by segment.
#include "router.h"

namespace patina::server {

namespace {

// Splits "/a/b/c" into {"a","b","c"} (the raw, still percent-encoded segments).
std::vector<std::string_view> segmentsOf(std::string_view path) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') {
      ++i;
      continue;
    }
    std::size_t j = path.find('/', i);
    if (j == std::string_view::npos) j = path.size();
    out.push_back(path.substr(i, j - i));
    i = j;
  }
  return out;
}

}  // namespace

void Router::add(Route route) {
  for (std::string_view segment : segmentsOf(route.pattern)) route.segments.emplace_back(segment);
  routes_.push_back(std::move(route));
}

const Route* Router::match(http::verb method, const std::string& path, std::vector<std::string>& params,
                           bool& path_exists) const {
  path_exists = false;
  auto want = segmentsOf(path);
  for (const Route& r : routes_) {
    const auto& have = r.segments;
    if (have.size() != want.size()) continue;
    bool ok = true;
    for (std::size_t i = 0; i < have.size() && ok; ++i) {
      ok = have[i].starts_with("{") || have[i] == want[i];
    }
    if (!ok) continue;
    path_exists = true;
    if (r.method == method || (method == http::verb::head && r.method == http::verb::get)) {
      params.clear();
      for (std::size_t i = 0; i < have.size(); ++i) {
        if (have[i].starts_with("{")) params.emplace_back(want[i]);
      }
      return &r;
    }
  }
  return nullptr;
}

Route* Router::find(http::verb method, const std::string& pattern) {
  for (Route& r : routes_) {
    if (r.method == method && r.pattern == pattern) return &r;
  }
  return nullptr;
}

namespace {
Route handledRoute(http::verb method, std::string pattern, BodyPolicy body, Handler handle) {
  Route r;
  r.method = method;
  r.pattern = std::move(pattern);
  r.body = body;
  r.handle = std::move(handle);
  return r;
}
}  // namespace

Route buffered(http::verb method, std::string pattern, Handler handle) {
  return handledRoute(method, std::move(pattern), BodyPolicy::kBuffered, std::move(handle));
}

Route bodiless(http::verb method, std::string pattern, Handler handle) {
  return handledRoute(method, std::move(pattern), BodyPolicy::kNone, std::move(handle));
}

Route streamed(http::verb method, std::string pattern,
               std::function<std::variant<Response, std::unique_ptr<BodySink>>(RequestContext&)> open) {
  Route r;
  r.method = method;
  r.pattern = std::move(pattern);
  r.body = BodyPolicy::kStreamed;
  r.open = std::move(open);
  return r;
}

}  // namespace patina::server
