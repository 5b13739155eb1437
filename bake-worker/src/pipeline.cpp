// runBake(): the bake as a recipe, a flat list of named stages over one BakeState (after
// gltfpack's process()). stages/stage_table.h (kStageTable) is the only place that knows which
// stages exist; everything here is derived from its rows.
//
// Lifetimes: runBake owns the full-resolution mesh and the shared BVH (its RayScene). After each
// stage it frees the BVH when no later planned stage that will run (is not loaded from the
// cache) reads it, and the mesh likewise (the BVH first: it is keyed by the mesh). A stage that
// is the mesh's last reader is told so (StageContext::releasesMesh) and may free it earlier.
//
// Bake cache (BakeInputs::cache_dir; bake_cache.h for the files). The stages know nothing of
// it: runBake()'s StageCache keys each reusable stage, loads its result when the key is in the
// cache, and captures what a stage that ran produced by diffing the state around it.
//   ingest          key: the mesh's content hash + file extension (+ format and code identity);
//                   the entry holds only its report (the mesh itself is never cached).
//   buildHierarchy  key: the mesh key + HierarchyOptions::cacheKey() (not the encode knobs);
//                   the entry holds the whole PatchDag.
//   attribute stage key: the hierarchy key + the stage name + the canonical JSON
//                   (sceneToJson) of each scene effect the stage reads (kStageTable `effects`)
//                   + for a stage that reads the photos (kReadsPhotos) the names and content
//                   hashes of the photos and cameras
//                   + for each named input file it reads (kStageTable `input_files`) its name
//                   and the content hash of its bytes (pathSha256: a folder by its files), or
//                   "absent" when BakeInputs::files has none; a file that cannot be hashed
//                   leaves the stage without a key (it runs, and reports the file itself);
//                   the entry holds the VertexAttributes it appended to every node and the
//                   index_extensions members it added.
// "Code identity" is the running executable's path, size and modification time: a rebuilt
// patina-bake never reuses results of an older one (stage code may have changed).
#include "pipeline.h"

#include <malloc.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <exception>
#include <set>

#include "bake_cache.h"
#include "raycast/shared_ray_scene.h"
#include "stages/stage_table.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// What the cache keeps of a stage, from what it produces (StageProduct).
enum class Reuse { kNever, kIngest, kHierarchy, kAttributes };

constexpr Reuse reuseOf(const StageSpec& s) {
  switch (s.produces) {
    case StageProduct::kMesh: return Reuse::kIngest;
    case StageProduct::kDag: return Reuse::kHierarchy;
    case StageProduct::kAttributes: return Reuse::kAttributes;
    case StageProduct::kModel:
    case StageProduct::kFile: break;
  }
  return Reuse::kNever;
}

// The planned rows for a scene, in table order.
std::vector<const StageSpec*> planFor(const protocol::Scene& scene) {
  std::vector<const StageSpec*> plan;
  for (const StageSpec& s : kStageTable)
    if (s.enabled(scene)) plan.push_back(&s);
  return plan;
}

// The running executable: path, size, mtime (see the header comment).
const std::string& codeIdentity() {
  static const std::string kIdentity = [] {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    struct stat st {};
    if (ec || ::stat(exe.c_str(), &st) != 0) return std::string("unknown");
    return exe.string() + " " + std::to_string(st.st_size) + " " + std::to_string(st.st_mtim.tv_sec) + "." +
           std::to_string(st.st_mtim.tv_nsec);
  }();
  return kIdentity;
}

protocol::StatusOr<std::string> knownOrHashed(const std::optional<std::string>& known, const fs::path& file) {
  if (known && known->size() == 64) return *known;
  return fileSha256(file);
}

// The cache key of every reusable planned stage (see the header comment).
protocol::StatusOr<std::map<std::string, std::string>> cacheKeys(const BakeInputs& inputs, const BakeSettings& settings,
                                                                 const std::vector<const StageSpec*>& plan) {
  std::map<std::string, std::string> keys;
  PATINA_ASSIGN_OR_RETURN(std::string mesh_sha, knownOrHashed(inputs.mesh_sha256, inputs.mesh));
  std::string ext = inputs.mesh.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  std::string mesh_text = "patina-bake-cache/" + std::to_string(kBakeCacheFormat) + "\ncode " + codeIdentity() +
                          "\nmesh " + mesh_sha + " " + ext;
  // The scan's other files (issue 16: textures and material libraries beside the mesh, read by
  // ingest into vertex colour): their names and bytes join the mesh's key, so a new texture
  // re-runs ingest. A ZIP scan carries them in its own bytes. Only the mesh's own folder,
  // top level, by extension (a photo or camera file is never an asset: they live in photos_dir).
  {
    std::vector<fs::path> assets;
    std::error_code ec;
    const fs::path folder = inputs.mesh.parent_path().empty() ? fs::path(".") : inputs.mesh.parent_path();
    for (const auto& f : fs::directory_iterator(folder, ec)) {
      std::string e = f.path().extension().string();
      for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (f.path() == inputs.mesh || !f.is_regular_file(ec)) continue;
      for (const char* known : {".mtl", ".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr"}) {
        if (e == known) assets.push_back(f.path());
      }
    }
    std::sort(assets.begin(), assets.end());
    for (const fs::path& a : assets) {
      PATINA_ASSIGN_OR_RETURN(std::string sha, fileSha256(a));
      mesh_text.append("\nasset ").append(a.filename().string()).append(" ").append(sha);
    }
  }
  std::string hierarchy_key;
  const nlohmann::json effects = protocol::sceneToJson(inputs.scene)["effects"];
  for (const StageSpec* e : plan) {
    const std::string name(e->name);
    if (reuseOf(*e) == Reuse::kIngest) keys[name] = textSha256(mesh_text + "\ningest");
    if (reuseOf(*e) == Reuse::kHierarchy) {
      std::string text = mesh_text;
      text.append("\nhierarchy ").append(settings.hierarchy.cacheKey());
      hierarchy_key = textSha256(text);
      keys[name] = hierarchy_key;
    }
    if (reuseOf(*e) != Reuse::kAttributes) continue;
    std::string text = hierarchy_key;
    text.append("\nstage ").append(name);
    for (const std::string_view effect : e->effects) {
      if (effect.empty()) continue;
      const auto it = effects.find(effect);
      text.append("\n").append(effect).append(" ").append(it == effects.end() ? std::string("absent") : it->dump());
    }
    if ((e->reads & kTracesByBlocks) && settings.lighting_blocks.block_triangles > 0)
      text.append("\nlighting ").append(settings.lighting_blocks.cacheKey());
    if ((e->reads & kReadsPhotos) && inputs.photos_dir && inputs.cameras) {
      std::vector<fs::path> photos;
      std::error_code ec;
      for (const auto& f : fs::directory_iterator(*inputs.photos_dir, ec)) photos.push_back(f.path());
      if (ec) return protocol::ioError(inputs.photos_dir->string() + ": " + ec.message());
      std::sort(photos.begin(), photos.end());
      for (const fs::path& p : photos) {
        const std::string file = p.filename().string();
        const auto known = inputs.photo_sha256.find(file);
        PATINA_ASSIGN_OR_RETURN(
            std::string sha,
            knownOrHashed(known == inputs.photo_sha256.end() ? std::nullopt : std::optional<std::string>(known->second),
                          p));
        text.append("\nphoto ").append(file).append(" ").append(sha);
      }
      PATINA_ASSIGN_OR_RETURN(std::string cameras, knownOrHashed(inputs.cameras_sha256, *inputs.cameras));
      text.append("\ncameras ").append(cameras);
    }
    bool keyed = true;
    for (const std::string_view file_name : e->input_files) {
      if (file_name.empty()) continue;
      text.append("\nfile ").append(file_name).append(" ");
      const fs::path* file = inputs.file(std::string(file_name));
      if (file == nullptr) {
        text.append("absent");
        continue;
      }
      auto sha = pathSha256(*file);
      if (!sha.isOk()) {
        keyed = false;
        break;
      }
      text.append(*sha);
    }
    if (keyed) keys[name] = textSha256(text);
  }
  return keys;
}

// What an attribute stage added: attributes appended to each node, index members added/changed.
struct StateMark {
  std::vector<std::size_t> attributes;
  nlohmann::json index_extensions;
};

StateMark markState(const BakeState& state) {
  StateMark mark;
  for (const PatchNode& n : state.dag.nodes) mark.attributes.push_back(n.attributes.size());
  mark.index_extensions = state.index_extensions;
  return mark;
}

StageOutputs outputsSince(const BakeState& state, const StateMark& mark) {
  StageOutputs out;
  out.node_attributes.resize(state.dag.nodes.size());
  for (std::size_t i = 0; i < state.dag.nodes.size(); ++i) {
    const auto& list = state.dag.nodes[i].attributes;
    const std::size_t from = i < mark.attributes.size() ? std::min(mark.attributes[i], list.size()) : 0;
    out.node_attributes[i].assign(list.begin() + std::ptrdiff_t(from), list.end());
  }
  for (const auto& [key, value] : state.index_extensions.items()) {
    const auto before = mark.index_extensions.find(key);
    if (before == mark.index_extensions.end() || *before != value) out.index_extensions[key] = value;
  }
  return out;
}

// Loads a stage's cached result into the state; the Status says why not (a miss). The hierarchy
// comes back streamed, one node at a time into a new spill (never the whole entry in memory).
protocol::Status loadStage(const StageSpec& e, const BakeCache& cache, const std::string& key, BakeState& state,
                           nlohmann::json& metrics) {
  if (reuseOf(e) == Reuse::kHierarchy) {
    PATINA_ASSIGN_OR_RETURN(std::unique_ptr<PayloadSource> source, cache.openPayload(e.name, key));
    const fs::path spill = spillFolderOf(state);
    return readHierarchyEntry(*source, metrics, state.dag, &spill);
  }
  PATINA_ASSIGN_OR_RETURN(std::vector<std::uint8_t> payload, cache.read(e.name, key));
  switch (reuseOf(e)) {
    case Reuse::kIngest: {
      PATINA_RETURN_IF_ERROR(decodeMetricsEntry(payload, metrics));
      if (metrics.is_object()) metrics["file"] = state.inputs->mesh.string();  // this bake's name for it
      state.ingest_report = metrics;
      return protocol::Status::ok();
    }
    case Reuse::kHierarchy: break;  // streamed: loadHierarchy
    case Reuse::kAttributes: {
      StageOutputs outputs;
      PATINA_RETURN_IF_ERROR(decodeStageEntry(payload, state.dag, metrics, outputs));
      for (std::size_t i = 0; i < state.dag.nodes.size(); ++i) {
        auto& list = state.dag.nodes[i].attributes;
        for (VertexAttribute& a : outputs.node_attributes[i]) list.push_back(std::move(a));
      }
      for (auto& [k, v] : outputs.index_extensions.items()) state.index_extensions[k] = std::move(v);
      return protocol::Status::ok();
    }
    case Reuse::kNever: break;
  }
  return protocol::notFound("not cacheable");
}

std::vector<std::uint8_t> encodeStage(const StageSpec& e, const BakeState& state, const nlohmann::json& metrics,
                                      const StateMark& mark) {
  switch (reuseOf(e)) {
    case Reuse::kIngest: return encodeMetricsEntry(metrics);
    case Reuse::kHierarchy: break;  // streamed: StageCache::keep
    case Reuse::kAttributes: return encodeStageEntry(metrics, outputsSince(state, mark));
    case Reuse::kNever: break;
  }
  return {};
}

// The bake cache as runBake uses it: the keys of this bake's reusable stages, which entries look
// loadable (a cheap header check), why an entry was not used; it loads and keeps stage results.
class StageCache {
 public:
  // No cache without inputs.cache_dir, or when a key cannot be computed (e.g. the mesh is
  // missing: ingest then reports the real problem).
  StageCache(const BakeInputs& inputs, const BakeSettings& settings, const std::vector<const StageSpec*>& plan) {
    if (!inputs.cache_dir && inputs.cache_store == nullptr) return;
    auto computed = cacheKeys(inputs, settings, plan);
    if (!computed.isOk()) return;
    if (inputs.cache_store != nullptr) {
      cache_.emplace(*inputs.cache_store, inputs.cache_prefix);
    } else {
      cache_.emplace(*inputs.cache_dir);
    }
    keys_ = std::move(computed).value();
    for (const auto& [name, key] : keys_) {
      std::string why;
      if (cache_->probe(name, key, &why)) {
        loadable_.insert(name);
      } else if (why != "absent") {
        misses_[name] = why;
      }
    }
  }

  // Whether the stage's entry looks loadable (it may still fail to load).
  bool loadable(const StageSpec& e) const { return loadable_.count(std::string(e.name)) > 0; }

  // Loads the stage's entry into the state (metrics: the cached run's, plus "reused") and keeps
  // it; false, the miss recorded, when it cannot.
  bool load(const StageSpec& e, BakeState& state, nlohmann::json& metrics) {
    const std::string name(e.name);
    if (!cache_ || !loadable(e)) return false;
    protocol::Status loaded = loadStage(e, *cache_, keys_[name], state, metrics);
    if (!loaded.isOk()) {
      misses_[name] = loaded.message();
      metrics = nlohmann::json::object();
      return false;
    }
    cache_->keep(name, keys_[name]);
    metrics["reused"] = true;
    return true;
  }

  // Keeps what a stage that ran produced (a pending entry, committed by commit()); its metrics
  // get "cacheMiss" (why its entry was not used) and "cacheWriteError".
  void keep(const StageSpec& e, const BakeState& state, const StateMark& mark, nlohmann::json& metrics) {
    const std::string name(e.name);
    if (cache_ && reuseOf(e) != Reuse::kNever && keys_.count(name)) {
      // The hierarchy is written node by node from its spill (writeHierarchyEntry), twice: to
      // checksum it, then to store it.
      protocol::Status written = reuseOf(e) == Reuse::kHierarchy
                                     ? cache_->stageStream(e.name, keys_[name],
                                                           [&](const PayloadSink& sink) {
                                                             return writeHierarchyEntry(metrics, state.dag, sink);
                                                           })
                                     : cache_->stage(e.name, keys_[name], encodeStage(e, state, metrics, mark));
      if (!written.isOk()) metrics["cacheWriteError"] = written.message();
    }
    if (misses_.count(name)) metrics["cacheMiss"] = misses_[name];
  }

  // A successful bake: its entries become the cache's whole content.
  void commit() {
    if (cache_) cache_->commit();
  }

 private:
  std::optional<BakeCache> cache_;
  std::map<std::string, std::string> keys_;
  std::map<std::string, std::string> misses_;  // stage -> why its entry was not used
  std::set<std::string> loadable_;
};

// Drops the bake's shared BVH on every way out of runBake (a failed or cancelled bake included).
struct RaySceneRelease {
  const Mesh& mesh;
  ~RaySceneRelease() { releaseSharedRayScene(mesh); }
};

}  // namespace

fs::path spillFolderOf(const BakeState& state) {
  if (!state.settings.hierarchy.temp_dir.empty()) return state.settings.hierarchy.temp_dir;
  std::error_code ec;
  if (state.inputs && state.inputs->out.has_parent_path() && fs::is_directory(state.inputs->out.parent_path(), ec))
    return state.inputs->out.parent_path();
  return {};
}

std::vector<std::string> planStages(const protocol::Scene& scene) {
  std::vector<std::string> names;
  for (const StageSpec* s : planFor(scene)) names.emplace_back(s->name);
  return names;
}

std::vector<std::string> plannedInputFiles(const protocol::Scene& scene) {
  std::set<std::string> names;
  for (const StageSpec* s : planFor(scene))
    for (const std::string_view file : s->input_files)
      if (!file.empty()) names.emplace(file);
  return {names.begin(), names.end()};
}

std::vector<std::string> stageInputFileNames() {
  std::set<std::string> names;
  for (const StageSpec& s : kStageTable)
    for (const std::string_view file : s.input_files)
      if (!file.empty()) names.emplace(file);
  return {names.begin(), names.end()};
}

protocol::StatusOr<std::vector<StageReport>> runBake(const BakeInputs& inputs, const BakeObserver& observer) {
  return runBake(inputs, observer, BakeSettings{});
}

protocol::StatusOr<std::vector<StageReport>> runBake(const BakeInputs& inputs, const BakeObserver& observer,
                                                     const BakeSettings& settings) {
  const std::vector<const StageSpec*> plan = planFor(inputs.scene);
  BakeState state;
  state.inputs = &inputs;
  state.settings = settings;
  const RaySceneRelease release{state.mesh};
  auto cancelled = [&] { return observer.cancelled && observer.cancelled(); };

  // runBake owns the cache; which entries look loadable decides whether the mesh is needed.
  StageCache cache(inputs, settings, plan);
  // Whether a planned stage from position `from` on that will run (not be loaded) reads `what`.
  auto readFrom = [&](std::size_t from, unsigned what) {
    for (std::size_t j = from; j < plan.size(); ++j)
      if ((stageReads(*plan[j], settings) & what) && !cache.loadable(*plan[j])) return true;
    return false;
  };
  auto readLater = [&](std::size_t i, unsigned what) { return readFrom(i + 1, what); };
  const bool needs_mesh = readFrom(0, kReadsMesh);
  bool mesh_loaded = false;
  // Frees what no later stage reads (see the header comment).
  auto releaseAfter = [&](std::size_t i) {
    if (!readLater(i, kReadsBvh)) releaseSharedRayScene(state.mesh);
    if (mesh_loaded && !readLater(i, kReadsMesh)) {
      releaseSharedRayScene(state.mesh);
      state.mesh = Mesh{};
      state.streamed_mesh.reset();
      malloc_trim(0);
      mesh_loaded = false;
    }
  };

  // Runs one stage's function: its metrics, or the bake's failure Status.
  auto runStage = [&](const StageSpec& e, const StageContext& context) -> protocol::StatusOr<nlohmann::json> {
    try {
      return e.run(state, context);
    } catch (const StageError& ex) {
      if (cancelled()) return protocol::failedPrecondition("bake cancelled");
      return protocol::Status(ex.status().code(), std::string(e.name) + ": " + ex.status().message());
    } catch (const std::exception& ex) {
      if (cancelled()) return protocol::failedPrecondition("bake cancelled");
      return protocol::internalError(std::string(e.name) + ": " + ex.what());
    }
  };
  // Runs a stage that was not loaded, and keeps its result in the cache (as a pending entry).
  auto runAndKeep = [&](const StageSpec& e, std::size_t position, StageReport& report) -> protocol::Status {
    StageContext context(e.name, observer, (stageReads(e, settings) & kReadsMesh) && !readLater(position, kReadsMesh));
    const StateMark mark = reuseOf(e) == Reuse::kAttributes ? markState(state) : StateMark{};
    PATINA_ASSIGN_OR_RETURN(report.metrics, runStage(e, context));
    if (e.produces == StageProduct::kMesh) mesh_loaded = true;
    cache.keep(e, state, mark, report.metrics);
    return protocol::Status::ok();
  };

  for (std::size_t i = 0; i < plan.size(); ++i) {
    if (cancelled()) return protocol::failedPrecondition("bake cancelled");
    const StageSpec& e = *plan[i];
    const std::string name(e.name);
    StageContext context(e.name, observer);
    context.progress(0.0);
    const auto start = Clock::now();
    StageReport report;
    report.name = name;
    // The mesh producer's entry holds only its report: it runs when a later stage reads the mesh.
    if (!(e.produces == StageProduct::kMesh && needs_mesh)) report.reused = cache.load(e, state, report.metrics);
    if (!report.reused) {
      // A stage that needs the mesh after all (its entry failed to load, or the mesh was freed
      // when it was expected to load): produce it now and replace the mesh stage's report.
      if ((stageReads(e, settings) & kReadsMesh) && !mesh_loaded) {
        for (std::size_t m = 0; m < i; ++m) {
          const StageSpec& producer = *plan[m];
          if (producer.produces != StageProduct::kMesh) continue;
          StageReport mesh_report;
          mesh_report.name = std::string(producer.name);
          const auto mesh_start = Clock::now();
          PATINA_RETURN_IF_ERROR(runAndKeep(producer, m, mesh_report));
          mesh_report.seconds = std::chrono::duration<double>(Clock::now() - mesh_start).count();
          const auto replaced = std::find_if(state.reports.begin(), state.reports.end(),
                                             [&](const StageReport& r) { return r.name == mesh_report.name; });
          if (replaced != state.reports.end()) *replaced = std::move(mesh_report);
        }
      }
      PATINA_RETURN_IF_ERROR(runAndKeep(e, i, report));
    }
    releaseAfter(i);
    report.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    context.progress(1.0);
    state.reports.push_back(std::move(report));
  }
  // Success: this bake's entries become the cache's whole content.
  cache.commit();
  return std::move(state.reports);
}

}  // namespace patina::bake
