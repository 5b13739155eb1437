#include "color/packed_view_store.h"

#include <algorithm>
#include <cmath>
#include <system_error>

namespace patina::bake::color {
namespace {

std::uint64_t keyOf(std::size_t image, std::size_t tile) {
  return (static_cast<std::uint64_t>(image) << 32) | static_cast<std::uint64_t>(tile);
}

}  // namespace

nlohmann::json PackedViewStats::toJson() const {
  return {{"limitBytes", limit_bytes},
          {"tiles", tiles},
          {"emptyTiles", empty_tiles},
          {"hits", hits},
          {"misses", misses},
          {"evictions", evictions},
          {"tilesWritten", tiles_written},
          {"bytesWritten", bytes_written},
          {"bytesRead", bytes_read},
          {"peakResidentBytes", peak_resident_bytes}};
}

PackedViewStore::PackedViewStore(const std::filesystem::path& folder, std::size_t limit_bytes, int tile_size,
                                 std::size_t images)
    : limit_bytes_(limit_bytes), tile_size_(std::max(8, tile_size)), images_(images) {
  stats_.limit_bytes = limit_bytes;
  directory_ = spill::spillFolder(folder);
  std::error_code ec;
  if (!std::filesystem::is_directory(directory_, ec)) {
    status_ = protocol::ioError(directory_.string() + ": cannot hold the packed images (" +
                                (ec ? ec.message() : std::string("not a directory")) + ")");
    directory_.clear();
  }
}

PackedViewStore::~PackedViewStore() = default;

protocol::Status PackedViewStore::addImage(std::size_t index, const ViewMaps& maps, const UndistortedPhoto& photo,
                                           const std::vector<double>& weights, double weight_scale, int threads) {
  Image& image = images_[index];
  const int w = maps.width, h = maps.height, t = tile_size_;
  image.tiles_x = (w + t - 1) / t;
  image.tiles_y = (h + t - 1) / t;
  const std::size_t count = static_cast<std::size_t>(image.tiles_x) * static_cast<std::size_t>(image.tiles_y);
  image.offset.assign(count, -1);
  image.stored.assign(count, 0);
  image.shape.assign(count, {0, 0, 0, 0});
  std::vector<std::shared_ptr<PackedTile>> tiles(count);
  const std::size_t row = static_cast<std::size_t>(w);
  parallelFor(count, threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      const int x0 = static_cast<int>(k % static_cast<std::size_t>(image.tiles_x)) * t;
      const int y0 = static_cast<int>(k / static_cast<std::size_t>(image.tiles_x)) * t;
      const int tw = std::min(t + 1, w - x0), th = std::min(t + 1, h - y0);
      bool surface = false;
      for (int y = y0; y < y0 + th && !surface; ++y) {
        const float* d = &maps.depth[static_cast<std::size_t>(y) * row + static_cast<std::size_t>(x0)];
        for (int x = 0; x < tw; ++x) surface = surface || std::isfinite(d[x]);
      }
      if (!surface) continue;
      auto tile = std::make_shared<PackedTile>();
      tile->x0 = x0;
      tile->y0 = y0;
      tile->width = tw;
      tile->height = th;
      tile->pixels.resize(static_cast<std::size_t>(tw) * static_cast<std::size_t>(th));
      PackedPixel* out = tile->pixels.data();
      for (int y = y0; y < y0 + th; ++y) {
        for (int x = x0; x < x0 + tw; ++x, ++out) {
          const std::size_t i = static_cast<std::size_t>(y) * row + static_cast<std::size_t>(x);
          if (photo.valid[i]) {
            out->rgb[0] = photo.rgb[i * 3];
            out->rgb[1] = photo.rgb[i * 3 + 1];
            out->rgb[2] = photo.rgb[i * 3 + 2];
          } else {
            out->rgb[0] = out->rgb[1] = out->rgb[2] = 0.0f;
          }
          out->depth = maps.depth[i];
          out->scaled_weight = PackedPixel::scaleWeight(weights[i] * weight_scale);
        }
      }
      tiles[k] = std::move(tile);
    }
  });
  std::lock_guard<std::mutex> lock(mutex_);
  for (std::size_t k = 0; k < count; ++k) {
    if (!tiles[k]) {
      ++stats_.empty_tiles;
      continue;
    }
    image.stored[k] = 1;
    image.shape[k] = {tiles[k]->x0, tiles[k]->y0, tiles[k]->width, tiles[k]->height};
    ++stats_.tiles;
    insertLocked(keyOf(index, k), std::move(tiles[k]));
  }
  if (!io_error_.empty()) return protocol::ioError(io_error_);
  return protocol::Status::ok();
}

void PackedViewStore::insertLocked(std::uint64_t key, std::shared_ptr<const PackedTile> tile) {
  resident_bytes_ += tile->bytes();
  lru_.push_front({key, std::move(tile)});
  index_[key] = lru_.begin();
  evictLocked();
  stats_.peak_resident_bytes = std::max<std::uint64_t>(stats_.peak_resident_bytes, resident_bytes_);
}

void PackedViewStore::evictLocked() {
  // Never the most recent tile: the one just inserted or read is about to be used.
  while (resident_bytes_ > limit_bytes_ && lru_.size() > 1) {
    Entry& victim = lru_.back();
    const std::size_t image = static_cast<std::size_t>(victim.key >> 32);
    const std::size_t k = static_cast<std::size_t>(victim.key & 0xffffffffu);
    if (images_[image].offset[k] < 0 && !spillLocked(victim.key, *victim.tile)) return;  // keep it: no data lost
    resident_bytes_ -= victim.tile->bytes();
    index_.erase(victim.key);
    lru_.pop_back();
    ++stats_.evictions;
  }
}

bool PackedViewStore::spillLocked(std::uint64_t key, const PackedTile& tile) {
  Image& image = images_[static_cast<std::size_t>(key >> 32)];
  const std::size_t k = static_cast<std::size_t>(key & 0xffffffffu);
  if (directory_.empty()) {
    if (io_error_.empty()) io_error_ = status_.message();
    return false;
  }
  try {
    if (!image.file)
      image.file = std::make_unique<spill::File>(directory_, "patina-color-image-" + std::to_string(key >> 32));
    image.offset[k] = static_cast<std::int64_t>(image.file->append(tile.pixels.data(), tile.bytes()).offset);
  } catch (const std::runtime_error& e) {
    if (io_error_.empty()) io_error_ = std::string("packed image ") + std::to_string(key >> 32) + ": " + e.what();
    return false;
  }
  ++stats_.tiles_written;
  stats_.bytes_written += tile.bytes();
  return true;
}

std::shared_ptr<const PackedTile> PackedViewStore::tile(std::size_t index, int tx, int ty) {
  Image& image = images_[index];
  if (tx < 0 || ty < 0 || tx >= image.tiles_x || ty >= image.tiles_y) return nullptr;
  const std::size_t k =
      static_cast<std::size_t>(ty) * static_cast<std::size_t>(image.tiles_x) + static_cast<std::size_t>(tx);
  if (!image.stored[k]) return nullptr;
  const std::uint64_t key = keyOf(index, k);
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = index_.find(key); it != index_.end()) {
    ++stats_.hits;
    lru_.splice(lru_.begin(), lru_, it->second);
    return it->second->tile;
  }
  ++stats_.misses;
  if (image.offset[k] < 0 || !image.file) {
    if (io_error_.empty())
      io_error_ = "packed image " + std::to_string(index) + ": tile " + std::to_string(k) + " was lost";
    return nullptr;
  }
  auto tile = std::make_shared<PackedTile>();
  const auto& shape = image.shape[k];
  tile->x0 = shape[0];
  tile->y0 = shape[1];
  tile->width = shape[2];
  tile->height = shape[3];
  tile->pixels.resize(static_cast<std::size_t>(tile->width) * static_cast<std::size_t>(tile->height));
  try {
    image.file->read({static_cast<std::uint64_t>(image.offset[k]), tile->bytes()}, tile->pixels.data());
  } catch (const std::runtime_error& e) {
    if (io_error_.empty()) io_error_ = "packed image " + std::to_string(index) + ": " + e.what();
    return nullptr;
  }
  stats_.bytes_read += tile->bytes();
  insertLocked(key, tile);
  return tile;
}

protocol::Status PackedViewStore::ioStatus() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!io_error_.empty()) return protocol::ioError(io_error_);
  return protocol::Status::ok();
}

PackedViewStats PackedViewStore::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace patina::bake::color
