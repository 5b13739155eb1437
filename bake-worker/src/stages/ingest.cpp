// ingest: the first stage. Reads and validates the uploaded mesh (ingest/ingest.h) into the
// full-resolution Mesh every later stage works on. A mesh without normals gets the area-weighted
// ones (computeVertexNormals): buildHierarchy stores them in the chunks, and the colour and
// lighting stages shade with the same normals.
//
// A scan of several files arrives as one ZIP (protocol/scan_archive.h): it is unpacked, with the
// archive rules (traversal names, symlinks, zip-bomb limits), into a private temporary folder,
// its one mesh is ingested with that folder as the place its textures and material libraries
// resolve in, and the folder is removed: after ingest the texture lives on as vertex colour.
#include <unistd.h>

#include <fstream>

#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "ingest/streamed_ply.h"
#include "patina/protocol/scan_archive.h"
#include "stages/stage_table.h"
#include "stages/stages.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

bool isZip(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[4] = {0, 0, 0, 0};
  in.read(head, 4);
  return in.gcount() == 4 && protocol::looksLikeZip(std::string_view(head, 4));
}

// A folder removed when the stage ends, however it ends.
class TempFolder {
 public:
  explicit TempFolder(const std::string& tag) {
    std::error_code ec;
    path_ = fs::temp_directory_path(ec) / ("patina-scan-" + std::to_string(::getpid()) + "-" + tag + "-" +
                                           std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    fs::remove_all(path_, ec);
  }
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

protocol::StatusOr<IngestResult> ingestInput(const fs::path& mesh) {
  if (!isZip(mesh)) return ingestMesh(mesh);
  const std::string name = mesh.filename().string();
  TempFolder folder("unzip");
  PATINA_ASSIGN_OR_RETURN(std::vector<protocol::ScanArchiveEntry> entries,
                          protocol::unpackScanArchive(mesh, name, folder.path()));
  PATINA_ASSIGN_OR_RETURN(std::string entry, protocol::scanArchiveMesh(entries, name));
  IngestOptions options;
  options.asset_dir = folder.path();
  auto result = ingestMesh(folder.path() / entry, options);
  if (!result.isOk()) {
    // Messages name the archive and the entry, not the private folder.
    std::string message = result.status().message();
    const std::string root = folder.path().string() + "/";
    for (std::size_t at = message.find(root); at != std::string::npos; at = message.find(root)) {
      message.replace(at, root.size(), "");
    }
    return protocol::Status(result.status().code(), name + ": " + message);
  }
  result->report.file = name + ": " + entry;
  return result;
}

// Whether buildHierarchy is the only stage of this bake's scene that reads the full-resolution
// mesh: then it needs no in-memory Mesh, only arrays it can route from (a geometry-only bake, or
// one whose AO / SH / sun trace by blocks from the node store: stageReads).
bool onlyTheHierarchyReadsTheMesh(const BakeState& state) {
  for (const StageSpec& s : kStageTable)
    if ((stageReads(s, state.settings) & kReadsMesh) && s.name != "buildHierarchy" && s.enabled(state.inputs->scene))
      return false;
  return true;
}

}  // namespace

nlohmann::json ingestStage(BakeState& state, const StageContext& context) {
  // Streamed (issue 20 item 4): a binary PLY goes into memory-mapped anonymous files next to the
  // bake's other spills, never into a whole Mesh; any other file (or layout) takes the in-memory
  // path below.
  state.streamed_mesh.reset();
  if (onlyTheHierarchyReadsTheMesh(state) && !isZip(state.inputs->mesh)) {
    auto streamed = ingestStreamedPly(state.inputs->mesh, spillFolderOf(state));
    if (!streamed.isOk()) throw StageError(streamed.status());
    if (streamed->mesh) {
      state.mesh = Mesh{};
      state.streamed_mesh = std::move(streamed->mesh);
      state.ingest_report = streamed->report.toJson();
      state.ingest_report["streamed"] = true;
      context.progress(1.0);
      return state.ingest_report;
    }
  }
  auto result = ingestInput(state.inputs->mesh);
  if (!result.isOk()) throw StageError(result.status());
  state.mesh = std::move(result->mesh);
  if (!state.mesh.hasNormals()) state.mesh.normals = computeVertexNormals(state.mesh);
  state.ingest_report = result->report.toJson();
  context.progress(1.0);
  return state.ingest_report;
}

}  // namespace patina::bake
