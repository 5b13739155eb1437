// The bake pipeline (DESIGN.md "The walk of one scan", step 2): a flat list of named stages
// planned from the scene,
//   ingest -> buildHierarchy -> [bakeColor] -> [bakeAmbientOcclusion] -> [bakeShOcclusion]
//          -> [bakeSunShadows] -> [bakeDeviation] -> [encodeSky] -> encodePatches -> publish,
// run in that order over one shared BakeState. A stage in brackets runs only when the scene asks
// for its effect. The same runBake() serves `patina-bake bake` (offline) and the worker loop.
//
// Each stage is one function in bake-worker/src/stages/<stage>.cpp with the StageFunction
// signature, declared in stages/stages.h and described by one row of kStageTable
// (stages/stage_table.h: when the scene enables it, what it reads, what it produces). Stages
// may throw (StageError carries a Status; any other std::exception, from any of its threads
// (parallel_for.h), becomes kInternal); runBake() catches in one place and returns the Status,
// naming the stage. Stages never decide what a later stage needs: runBake() frees the mesh and
// the BVH after their last reader.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "lighting/block_tracing.h"
#include "mesh/mesh.h"
#include "patina/protocol/model_index.h"
#include "patina/protocol/scene.h"
#include "patina/protocol/status.h"

namespace patina::blobstore {
class BlobStore;
}  // namespace patina::blobstore

namespace patina::bake {

class StreamedMesh;  // ingest/streamed_ply.h

struct BakeInputs {
  std::filesystem::path mesh;
  std::optional<std::filesystem::path> photos_dir, cameras;
  // Named input files the stages read besides the mesh and the photos (kStageTable
  // `input_files`), e.g. "reference": the published version (a patina-model/2 folder or a
  // patina-model/1 file) a deviation map measures against. The bake cache keys a stage on the
  // bytes of the files it reads (a folder: its files' names and bytes), not on their names.
  std::map<std::string, std::filesystem::path> files;
  protocol::Scene scene;
  std::filesystem::path out;  // the published model file (patina-model/1)
  // The bake cache (bake_cache.h): this model's folder of stage results from its last
  // successful bake. When set, runBake() loads every stage whose key is there instead of running
  // it, and after a successful bake leaves exactly this bake's entries in it. Absent: no cache.
  std::optional<std::filesystem::path> cache_dir;
  // The same cache as the entries under `cache_prefix` of a blob store (the worker's:
  // "cache/model<id>/" of its store, docs/blob_store.md); takes the place of cache_dir.
  blobstore::BlobStore* cache_store = nullptr;
  std::string cache_prefix;
  // Content hashes (lowercase hex SHA-256) the caller already knows (the catalog's upload
  // hashes), so the cache key does not re-hash the files. Empty / absent: runBake hashes them.
  std::optional<std::string> mesh_sha256, cameras_sha256;
  std::map<std::string, std::string> photo_sha256;  // file name in photos_dir -> hash, all of them

  // files[name], or nullptr when the caller gave none.
  const std::filesystem::path* file(const std::string& name) const {
    const auto it = files.find(name);
    return it == files.end() ? nullptr : &it->second;
  }
};

struct StageReport {
  std::string name;
  double seconds = 0;  // for a reused stage: the time to load its cached result
  nlohmann::json metrics = nlohmann::json::object();
  // Loaded from the bake cache instead of run; metrics are then the cached run's, plus
  // "reused": true.
  bool reused = false;
};

struct BakeObserver {
  // fraction in [0, 1] of the named stage; called from the thread running the stage.
  std::function<void(std::string_view stage, double fraction)> on_progress;
  // Polled between stages and inside long stages; true stops the bake (no file is published).
  std::function<bool()> cancelled;
};

// Tuning knobs of the geometry stages (defaults chosen in docs/benchmarks.md).
struct BakeSettings {
  HierarchyOptions hierarchy;
  int position_bits = 16;  // global quantization grid, 10..30
  int normal_bits = 10;    // octahedral, 4..30
  int draco_level = 7;     // 0 (fastest) .. 10 (smallest); Draco speed = 10 - level
  int threads = 0;         // 0 = all cores
  // AO, SH occlusion, sun shadows and the photo colour mapping by spatial blocks of the DAG
  // (lighting/block_tracing.h, color/color_mapping.h mapPhotoColorsByBlocks);
  // block_triangles 0 = one BVH over state.mesh.
  lighting::BlockSettings lighting_blocks;
};

// What the stages share. Every field is filled by the stage named in its comment.
struct BakeState {
  const BakeInputs* inputs = nullptr;
  BakeSettings settings;
  // ingest: the full-resolution mesh, with area-weighted normals when the file had none;
  // freed by runBake after the last stage that reads it (kStageTable `reads`).
  Mesh mesh;
  // ingest, instead of `mesh` when buildHierarchy is the mesh's only reader and the file is a
  // binary PLY (ingest/streamed_ply.h): the mesh in anonymous memory-mapped files, which
  // buildHierarchy routes into its finest level and frees (issue 20: no whole Mesh in memory).
  std::shared_ptr<StreamedMesh> streamed_mesh;
  nlohmann::json ingest_report;  // ingest: IngestReport::toJson()
  // buildHierarchy: streamed (PatchDag::geometry: the nodes' geometry in a spill, read back one
  // node at a time); bake stages attach attributes with forEachNode.
  PatchDag dag;
  // Extra top-level members of the index (e.g. "sky"), added by bake stages; encodePatches
  // merges them into the index it builds.
  nlohmann::json index_extensions = nlohmann::json::object();
  // encodePatches: one chunk per node (concatenated standalone Draco bitstreams) and the index
  // (read back from what the encoder wrote, so a bake never publishes an index that does not read).
  // The chunks are streamed to `chunk_store` (by node id) as they are encoded; `chunks` holds
  // them only when a caller encodes in memory itself.
  std::vector<std::vector<std::uint8_t>> chunks;
  std::shared_ptr<RecordStore> chunk_store;
  protocol::ModelIndex index;
  std::vector<StageReport> reports;  // runBake: the stages run so far
};

// The folder of a bake's anonymous spill files (the hierarchy's levels, the streamed DAG, the
// chunks): settings.hierarchy.temp_dir when set, else the output's folder (the disk that will
// hold the model) when it exists, else "" ($TMPDIR, else /tmp).
std::filesystem::path spillFolderOf(const BakeState& state);

// What a stage sees besides the state: its name, progress and cancellation.
class StageContext {
 public:
  StageContext(std::string_view name, const BakeObserver& observer, bool releases_mesh = false)
      : name_(name), observer_(observer), releases_mesh_(releases_mesh) {}
  std::string_view name() const { return name_; }
  // True when no later stage of this bake reads state.mesh: the stage may free it as soon as it
  // has read all it needs (runBake frees it after the stage either way). False outside runBake.
  bool releasesMesh() const { return releases_mesh_; }
  void progress(double fraction) const {
    if (observer_.on_progress) observer_.on_progress(name_, fraction);
  }
  bool cancelled() const { return observer_.cancelled && observer_.cancelled(); }
  // Reports progress and says whether to go on: the callback long-running kernels take.
  bool progressAndContinue(double fraction) const {
    progress(fraction);
    return !cancelled();
  }

 private:
  std::string_view name_;
  const BakeObserver& observer_;
  bool releases_mesh_ = false;
};

// Thrown by a stage to fail the bake with a specific Status.
class StageError : public std::runtime_error {
 public:
  explicit StageError(protocol::Status status) : std::runtime_error(status.message()), status_(std::move(status)) {}
  const protocol::Status& status() const { return status_; }

 private:
  protocol::Status status_;
};

// A stage: reads and updates the state, returns its quality metrics (JSON object).
using StageFunction = nlohmann::json (*)(BakeState& state, const StageContext& context);

// The stage names for a scene, in run order: the rows of kStageTable the scene enables.
std::vector<std::string> planStages(const protocol::Scene& scene);
// The names of the input files (BakeInputs::files) the planned stages of `scene` read, sorted and
// distinct: what a caller resolves before runBake.
std::vector<std::string> plannedInputFiles(const protocol::Scene& scene);
// Every input file name some stage of kStageTable may read, sorted and distinct.
std::vector<std::string> stageInputFileNames();

// Runs the planned stages and writes inputs.out (temporary name + atomic rename; nothing is left
// behind on failure). With inputs.cache_dir, reusable stages come from the cache (see
// pipeline.cpp "Bake cache" for the keys): buildHierarchy and the attribute stages are loaded
// when their key is there, ingest runs only when a stage that is not reused needs the
// full-resolution mesh, encodePatches and publish always run; a cache entry that is absent,
// truncated or corrupt means the stage runs (its metrics then carry "cacheMiss": reason), and a
// cache write failure never fails the bake ("cacheWriteError"). A failed bake leaves the cache
// folder as it was. Returns one report per planned stage, or the failure: the stage's Status with
// its message prefixed by "<stage>: ", kFailedPrecondition("bake cancelled") on cancellation.
protocol::StatusOr<std::vector<StageReport>> runBake(const BakeInputs& inputs, const BakeObserver& observer);
protocol::StatusOr<std::vector<StageReport>> runBake(const BakeInputs& inputs, const BakeObserver& observer,
                                                     const BakeSettings& settings);

}  // namespace patina::bake
