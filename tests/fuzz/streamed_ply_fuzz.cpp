// libFuzzer target: the streamed binary-PLY ingest (ingest/streamed_ply.h) against the in-memory
// ingest of the same file, which it must equal bit for bit: where it takes a file, the same
// positions, normals (the file's or the area-weighted ones), colours, triangles and origin;
// where it refuses one, the same message. The bytes go through a file because the streamed path
// memory-maps its input; its anonymous spill files go to the same private folder.
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "ingest/streamed_ply.h"

namespace {

namespace fs = std::filesystem;

fs::path folderOfThisProcess() {
  return fs::temp_directory_path() / ("patina_streamed_ply_fuzz_" + std::to_string(::getpid()));
}

const fs::path& folder() {
  static const fs::path kDir = [] {
    fs::path d = folderOfThisProcess();
    fs::create_directories(d);
    // Removed at exit (rebuilt from the pid: `kDir` itself is destroyed before this runs).
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(folderOfThisProcess(), ec);
    });
    return d;
  }();
  return kDir;
}

template <typename T>
bool same(const T* a, const std::vector<T>& b, std::size_t n) {
  return n == b.size() && (n == 0 || std::memcmp(a, b.data(), n * sizeof(T)) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace patina::bake;
  const fs::path file = folder() / "fuzz.ply";
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  auto streamed = ingestStreamedPly(file, folder());
  if (streamed.isOk() && !streamed->mesh) return 0;  // not a layout it takes: the in-memory path's
  auto memory = ingestMesh(file);
  if (!streamed.isOk()) {
    // Refused: the in-memory ingest refuses it too, with the same words.
    if (streamed.status().message().empty()) std::abort();
    if (memory.isOk() || memory.status().message() != streamed.status().message()) std::abort();
    return 0;
  }
  if (!memory.isOk()) std::abort();
  Mesh& m = memory->mesh;
  if (!m.hasNormals()) m.normals = computeVertexNormals(m);
  const MeshView v = streamed->mesh->view();
  if (v.origin != m.origin) std::abort();
  if (!same(v.positions, m.positions, v.vertex_count)) std::abort();
  if (!same(v.normals, m.normals, v.vertex_count)) std::abort();
  if (m.hasColors() != (v.colors != nullptr)) std::abort();
  if (m.hasColors() && !same(v.colors, m.colors, v.vertex_count)) std::abort();
  if (!same(v.triangles, m.triangles, v.triangle_count)) std::abort();
  return 0;
}
