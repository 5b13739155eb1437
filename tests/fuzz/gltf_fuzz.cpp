// libFuzzer target: the glTF 2.0 / GLB reader (tinygltf underneath, Draco primitives included),
// then the whole ingest over what it accepts. No upload folder: external buffers are refused.
#include "ingest/gltf_reader.h"
#include "ingest_fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto r = patina::bake::readGltf(bytes, "fuzz.glb");
  patina::bake::fuzz::checkParsed(r);
  if (!r.isOk()) {
    if (r.status().message().rfind("fuzz.glb: ", 0) != 0) std::abort();  // errors name the file
    return 0;
  }
  const auto& tex = r->texturing;
  if (tex.hasUvs()) {
    if (tex.corner_uv.size() != r->mesh.triangles.size() || tex.triangle_material.size() != r->mesh.triangles.size())
      std::abort();
    for (const auto& corner : tex.corner_uv) {
      for (std::uint32_t uv : corner) {
        if (uv != patina::bake::kNoUv && uv >= tex.uvs.size()) std::abort();
      }
    }
    for (std::uint32_t m : tex.triangle_material) {
      if (m != patina::bake::kNoMaterial && m >= tex.materials.size()) std::abort();
    }
  }
  patina::bake::fuzz::checkIngest(bytes, "fuzz.glb");
  return 0;
}
