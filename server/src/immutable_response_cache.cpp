// ImmutableResponseCache: serialized heads and shared bodies of immutable GET answers.
#include "immutable_response_cache.h"

#include <chrono>
#include <cstring>

namespace patina::server {

namespace beast = boost::beast;

namespace {
std::int64_t steadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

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
  if (it == entries_.end() || steadyMs() - it->second->made_ms >= max_age_ms_) return nullptr;
  return it->second;
}

std::size_t ImmutableResponseCache::sizeOf(const std::string& key, const Entry& entry) {
  return entry.head.size() + entry.body->size() + key.size() + 64;
}

void ImmutableResponseCache::eraseModel(std::int64_t model_id) {
  const std::string prefix = "/api/models/" + std::to_string(model_id) + "/";
  std::unique_lock lock(mutex_);
  for (auto it = entries_.begin(); it != entries_.end();) {
    if (std::string_view(it->first).substr(1).starts_with(prefix)) {
      bytes_ -= sizeOf(it->first, *it->second);
      it = entries_.erase(it);
    } else {
      ++it;
    }
  }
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
  entry->made_ms = steadyMs();
  std::string key = keyOf(path, gzip);
  const std::size_t bytes = sizeOf(key, *entry);
  std::unique_lock lock(mutex_);
  auto it = entries_.find(key);
  const std::size_t replaced = it == entries_.end() ? 0 : sizeOf(it->first, *it->second);
  if (bytes_ - replaced + bytes > budget_) return;
  bytes_ = bytes_ - replaced + bytes;
  if (it == entries_.end()) {
    entries_.emplace(std::move(key), std::move(entry));
  } else {
    it->second = std::move(entry);
  }
}

}  // namespace patina::server
