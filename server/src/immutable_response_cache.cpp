// ImmutableResponseCache: serialized heads and shared bodies of immutable GET answers.
#include "immutable_response_cache.h"

#include <cstring>

namespace patina::server {

namespace beast = boost::beast;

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

}  // namespace patina::server
