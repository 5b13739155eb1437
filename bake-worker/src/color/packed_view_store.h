// Out-of-core storage of the per-image data of the colour bake (thesis §3.7): after its masks
// are computed, each photo's undistorted colour, depth and weight are packed pixel by pixel
// ("tight packing", §3.7) into square tiles, and the blend reads them back tile by tile through
// one LRU cache with a byte limit shared by all images. Tiles that hold no surface (every depth
// infinite) are not stored at all.
//
// The cache writes back: a tile goes to its image's packed file (one file per image) only when
// it is evicted, and is read back from there on a later miss. So a photo set whose packed data
// fits under the limit never touches the disk, and a larger one keeps at most `limit_bytes` of
// tiles resident (plus one tile per thread in use): peak memory does not depend on the number or
// size of the photos. The files are anonymous from the start (spill::File: O_TMPFILE in the
// folder, else a unique name unlinked at once), so nothing is left on disk on success, error or
// cancellation, nor when the process is killed at any point.
//
// Each tile carries a one-pixel apron on its right and bottom edges (a tile of size T stores
// (T+1) x (T+1) pixels), so the 2x2 bilinear footprint of any point whose top-left pixel lies
// in the tile is inside that one tile.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "color/view_maps.h"
#include "hierarchy/cell_spill.h"
#include "patina/protocol/status.h"

namespace patina::bake::color {

// One pixel of a packed image: 20 bytes. The weight is kept as a float scaled by 2^100 (exact
// power-of-two scaling) so that products of small masks down to ~1e-68 stay normal floats and
// survive flush-to-zero; weight() undoes the scaling in double.
struct PackedPixel {
  float rgb[3];
  float depth;          // camera z, +inf where the ray missed
  float scaled_weight;  // weight * 2^100
  double weight() const { return static_cast<double>(scaled_weight) * 0x1p-100; }
  static float scaleWeight(double w) { return static_cast<float>(w * 0x1p100); }
};
static_assert(sizeof(PackedPixel) == 20, "packed pixels are written to disk as they are");

struct PackedTile {
  int x0 = 0, y0 = 0;         // image pixel of the tile's first pixel
  int width = 0, height = 0;  // stored pixels, apron included
  std::vector<PackedPixel> pixels;
  const PackedPixel& at(int x, int y) const {  // image coordinates
    return pixels[static_cast<std::size_t>(y - y0) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x - x0)];
  }
  std::size_t bytes() const { return pixels.size() * sizeof(PackedPixel); }
};

struct PackedViewStats {
  std::uint64_t limit_bytes = 0;
  std::uint64_t tiles = 0;        // tiles packed (with surface)
  std::uint64_t empty_tiles = 0;  // tiles without surface, never stored
  std::uint64_t hits = 0, misses = 0, evictions = 0;
  std::uint64_t tiles_written = 0;  // spilled to the packed files on eviction
  std::uint64_t bytes_written = 0, bytes_read = 0;
  std::uint64_t peak_resident_bytes = 0;
  nlohmann::json toJson() const;
};

class PackedViewStore {
 public:
  // Packed files go to `folder` (empty: $TMPDIR, else /tmp). `limit_bytes` bounds the resident
  // tiles; `tile_size` >= 8.
  PackedViewStore(const std::filesystem::path& folder, std::size_t limit_bytes, int tile_size, std::size_t images);
  ~PackedViewStore();  // closes every packed file (they have no name: nothing to remove)
  PackedViewStore(const PackedViewStore&) = delete;
  PackedViewStore& operator=(const PackedViewStore&) = delete;

  // kIoError naming the folder when it is not a directory (nothing could be spilled there).
  const protocol::Status& status() const { return status_; }
  const std::filesystem::path& directory() const { return directory_; }
  int tileSize() const { return tile_size_; }

  // Packs image `image`: colour from `photo` (0 where it has no data), depth from `maps`,
  // weight = weights[i] * weight_scale. Replaces nothing: each image is added once.
  protocol::Status addImage(std::size_t image, const ViewMaps& maps, const UndistortedPhoto& photo,
                            const std::vector<double>& weights, double weight_scale, int threads);

  // The tile (tx, ty) of `image`; nullptr when it holds no surface — or when reading it back
  // failed, which ioStatus() then reports. Thread-safe.
  std::shared_ptr<const PackedTile> tile(std::size_t image, int tx, int ty);
  int tilesX(std::size_t image) const { return images_[image].tiles_x; }

  protocol::Status ioStatus() const;
  PackedViewStats stats() const;

 private:
  struct Entry {
    std::uint64_t key;
    std::shared_ptr<const PackedTile> tile;
  };
  struct Image {
    int tiles_x = 0, tiles_y = 0;
    std::vector<std::int64_t> offset;       // file offset of each tile, -1 = not on disk
    std::vector<std::uint8_t> stored;       // 1 = the tile has surface (in cache or on disk)
    std::vector<std::array<int, 4>> shape;  // x0, y0, width, height of each stored tile
    std::unique_ptr<spill::File> file;      // created at the image's first spilled tile
  };
  void insertLocked(std::uint64_t key, std::shared_ptr<const PackedTile> tile);
  void evictLocked();
  bool spillLocked(std::uint64_t key, const PackedTile& tile);

  std::filesystem::path directory_;
  protocol::Status status_ = protocol::Status::ok();
  std::size_t limit_bytes_;
  int tile_size_;
  std::vector<Image> images_;
  mutable std::mutex mutex_;
  std::list<Entry> lru_;  // front = most recently used
  std::unordered_map<std::uint64_t, std::list<Entry>::iterator> index_;
  std::size_t resident_bytes_ = 0;
  PackedViewStats stats_;
  std::string io_error_;
};

}  // namespace patina::bake::color
