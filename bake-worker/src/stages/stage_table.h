// kStageTable: the only place that knows which stages exist, in which order they run, when the
// scene asks for them, what each reads and what each produces. planStages() filters it by
// `enabled`; runBake() derives from it the lifetimes of the full-resolution mesh and the shared
// BVH (freed after the last planned stage that reads them) and what the bake cache keeps of each
// stage (from `produces`) and keys it on (`effects`, the photos when it reads them, the bytes of
// the named input files it reads). No stage
// knows another: adding one is its file in this folder, its declaration in stages.h and its row
// here (bake-worker/README.md "Adding a stage").
#pragma once

#include <array>
#include <span>
#include <string_view>

#include "patina/protocol/scene.h"
#include "pipeline.h"
#include "stages/stages.h"

namespace patina::bake {

// What a stage reads besides the DAG and the inputs every stage may read (bit set).
enum StageReads : unsigned {
  kReadsNothing = 0,
  kReadsMesh = 1u << 0,    // state.mesh, the full-resolution mesh ingest produces
  kReadsBvh = 1u << 1,     // sharedRayScene(state.mesh), built by the first stage that asks
  kReadsPhotos = 1u << 2,  // inputs->photos_dir + inputs->cameras (their hashes join its cache key)
  // Traces by blocks of the DAG when BakeSettings::lighting_blocks.block_triangles > 0: then it
  // reads neither the mesh nor the BVH (stageReads), and the block settings join its cache key
  // (AO / SH / sun, and the photo colour mapping: color/color_mapping.h mapPhotoColorsByBlocks).
  kTracesByBlocks = 1u << 3,
};

// What a stage produces into the BakeState; it also says what the bake cache keeps of it.
enum class StageProduct {
  kMesh,        // state.mesh + state.ingest_report (the cache keeps only the report)
  kDag,         // state.dag (the cache keeps the whole DAG)
  kAttributes,  // vertex attributes appended to every node and/or state.index_extensions members
                // (the cache keeps exactly those)
  kModel,       // state.chunks + state.index (never cached: always rebuilt from the DAG)
  kFile,        // the published model file (never cached)
};

struct StageSpec {
  std::string_view name;
  StageFunction run;
  bool (*enabled)(const protocol::Scene& scene);  // whether the scene asks for this stage
  unsigned reads;                                 // StageReads bits
  StageProduct produces;
  // The scene effects it reads (sceneToJson names): their canonical JSON is part of its key.
  std::array<std::string_view, 2> effects;
  // The named input files it reads (BakeInputs::files, e.g. "reference"): the job runner resolves
  // each from the job's inputs (protocol::JobInputs::files()), `patina-bake bake` takes it as
  // `--<name> F`, and the content hash of its bytes is part of the stage's cache key.
  std::array<std::string_view, 2> input_files = {};
};

namespace stage_table_detail {
constexpr bool always(const protocol::Scene&) { return true; }
}  // namespace stage_table_detail

// Every stage built into patina-bake, in run order.
inline constexpr StageSpec kStageTable[] = {
    {"ingest", ingestStage, stage_table_detail::always, kReadsNothing, StageProduct::kMesh, {}},
    {"buildHierarchy", buildHierarchy, stage_table_detail::always, kReadsMesh, StageProduct::kDag, {}},
    {"bakeColor",
     bakeColor,
     [](const protocol::Scene& s) { return s.color.has_value(); },
     kReadsMesh | kReadsBvh | kReadsPhotos | kTracesByBlocks,
     StageProduct::kAttributes,
     {"color"}},
    {"bakeAmbientOcclusion",
     bakeAmbientOcclusion,
     [](const protocol::Scene& s) { return s.ambient_occlusion.has_value(); },
     kReadsMesh | kReadsBvh | kTracesByBlocks,
     StageProduct::kAttributes,
     {"ambientOcclusion"}},
    {"bakeShOcclusion",
     bakeShOcclusion,
     [](const protocol::Scene& s) { return s.sh_occlusion.has_value(); },
     kReadsMesh | kReadsBvh | kTracesByBlocks,
     StageProduct::kAttributes,
     {"shOcclusion"}},
    {"bakeSunShadows",
     bakeSunShadows,
     [](const protocol::Scene& s) { return s.sun.has_value(); },
     kReadsMesh | kReadsBvh | kTracesByBlocks,
     StageProduct::kAttributes,
     {"sun"}},
    {"bakeDeviation",
     bakeDeviation,
     [](const protocol::Scene& s) { return s.deviation.has_value(); },
     kReadsMesh,
     StageProduct::kAttributes,
     {"deviation"},
     {"reference"}},
    {"encodeSky",
     encodeSky,
     [](const protocol::Scene& s) { return s.sky.has_value(); },
     kReadsNothing,
     StageProduct::kAttributes,
     {"sky", "sun"},
     {"probes"}},
    {"encodePatches", encodePatches, stage_table_detail::always, kReadsNothing, StageProduct::kModel, {}},
    {"publish", publish, stage_table_detail::always, kReadsNothing, StageProduct::kFile, {}},
};

// What `spec` reads under `settings` (kTracesByBlocks drops the mesh and the BVH when blocked).
constexpr unsigned stageReads(const StageSpec& spec, const BakeSettings& settings) {
  if ((spec.reads & kTracesByBlocks) && settings.lighting_blocks.block_triangles > 0)
    return spec.reads & ~unsigned(kReadsMesh | kReadsBvh);
  return spec.reads;
}

// The row named `name`, or nullptr.
constexpr const StageSpec* findStage(std::string_view name) {
  for (const StageSpec& s : kStageTable)
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace patina::bake
