// Exports of a published version in formats other tools read (issue 16; DESIGN.md "Inspection
// tools"): one GLB of the cut at a geometric error (GET /api/models/{id}/export.glb?error=E) and a
// 3D Tiles 1.1 tileset of the whole patch DAG (GET /api/models/{id}/versions/{v}/tiles/tileset.json).
// Both are written by a worker job (never in the server) into the blob store under
// "exports/<model>/<version>/" and served from there, immutable. This header holds what server
// and worker share: the cut of the DAG at an error (the view-independent form of the client's
// CutSelector), the job's inputs and the blob keys. docs/export.md describes the files.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/protocol/model_index.h"
#include "patina/protocol/status.h"

namespace patina::protocol {

// One drawn patch of a cut: index.nodes[node].patches[patch].
struct CutPatch {
  std::uint32_t node = 0;
  std::uint32_t patch = 0;
};

// The cut of the patch DAG at geometric error `error` (model units), as web-client/src/core/
// CutSelector.js refines with no view and no budget: the roots are selected; a node is selected
// when all its parents are and the largest of their errors exceeds `error`; a selected node draws
// its patches whose child is not selected. Crack-free like every cut of the DAG. `error` is the
// largest error of a node with a drawn patch (what the cut achieves, <= the request unless the
// roots' own error is larger).
struct ModelCut {
  std::vector<CutPatch> patches;  // in index order (node, then patch)
  std::vector<bool> selected;     // by node id
  std::uint64_t triangles = 0;
  double error = 0;
};
ModelCut cutAtError(const ModelIndex& index, double error);

// The error that names the same cut as `error` (>= 0): the largest node error <= `error`, or 0
// when there is none. Two requests with the same canonical error get the same file.
double canonicalCutError(const ModelIndex& index, double error);

// The shortest decimal that reads back as `value` ("0.25", "1e-05"): the cut's name in keys.
std::string shortestDecimal(double value);

enum class ExportFormat { kGlb, kTiles };
const char* exportFormatName(ExportFormat format);  // "glb" | "3dtiles"

// A job's inputs for an export (catalog jobs.inputs_json):
//   {"export": {"format": "glb", "error": E} | {"format": "3dtiles"},
//    "version": {"model": m, "version": v, "file": "models/m/v"}}
// `error` is canonical (canonicalCutError). fromJson names the path in every refusal.
struct ExportJobInputs {
  ExportFormat format = ExportFormat::kGlb;
  double error = 0;
  std::int64_t model = 0;
  int version = 0;
  std::string file;

  nlohmann::json toJson() const;
  static StatusOr<ExportJobInputs> fromJson(const nlohmann::json& document, const std::string& path = "inputs");
  static StatusOr<ExportJobInputs> parse(std::string_view text, const std::string& path = "inputs");
  // True when the job inputs `text` are an export's (a JSON object with an "export" member).
  static bool isExportJob(std::string_view text);
  // The blob key the finished job has written: glb "exports/<m>/<v>/glb/cut-<error>.glb", 3dtiles
  // its tileset "exports/<m>/<v>/tiles/tileset.json" (written last: it names the finished set).
  std::string key() const;
};

// "exports/<m>/<v>/": every file the exports of one version have.
std::string exportPrefix(std::int64_t model, int version);
// "exports/<m>/<v>/tiles/": the 3D Tiles files (tileset.json, tiles/<node>.glb).
std::string tilesPrefix(std::int64_t model, int version);

}  // namespace patina::protocol
