// glTF 2.0 reader (issue 16): `.gltf` (JSON with external or data: buffers) and `.glb` (binary),
// parsed by Debian's tinygltf (2.7, header-only, the project's nlohmann-json; no image decoding
// and no file access of its own: buffers outside the file come through ReadOptions::read_file,
// which ingest resolves inside the upload, and images are left to ingest).
//
// What is read:
//  - the default scene (`scene`), else the first scene, else every root node; each node's
//    transform (`matrix`, or `translation` · `rotation` · `scale`) composed down the hierarchy
//    in double, a node reached twice is an error; a transform with a negative determinant
//    (a mirror) flips its triangles' winding so they still face outwards;
//  - every primitive of every mesh the scene draws, merged into one mesh: mode TRIANGLES,
//    TRIANGLE_STRIP and TRIANGLE_FAN (converted to triangles); POINTS and LINES are refused
//    naming the primitive; indices of any unsigned type, or none (consecutive vertices);
//  - POSITION (VEC3 float, or the integer types KHR_mesh_quantization allows), required;
//    NORMAL is not read (the bake recomputes normals from the welded mesh);
//  - COLOR_0 (VEC3/VEC4 float, or normalized unsigned byte/short; linear, stored as sRGB8),
//    multiplied by the material's baseColorFactor; alpha is not kept; when only some
//    primitives have COLOR_0 the others take their baseColorFactor (white by default);
//  - the material's pbrMetallicRoughness.baseColorTexture with its TEXCOORD_n (float or
//    normalized unsigned byte/short; v is flipped to OBJ's convention) into
//    ParsedMesh::texturing, baseColorFactor as the material's factor; the image is an
//    external file (ScanMaterial::texture, resolved by ingest inside the upload) or embedded
//    (a bufferView or a data: URI: ScanMaterial::embedded_image);
//  - KHR_draco_mesh_compression primitives, decoded with libdraco.
//  glTF splits vertices where UVs or normals differ; the mesh Patina works on is indexed by
//  position (texture coordinates per corner, as OBJ's), so vertices at bit-identical transformed
//  positions are merged (the first one's colour is kept).
//
// Units: coordinates are taken as they are, like every other reader (the scene's `units` says
// what they are); glTF's unit is the metre, so a glTF scan's scene should say "units": "m".
// Up is +y (protocol::defaultUpForFormat, as glTF specifies).
//
// Refused, each naming the file and the JSON path: a wrong GLB magic or version, a truncated
// GLB or a length that disagrees with the file; JSON that is not glTF 2.0; an
// extensionsRequired entry other than KHR_draco_mesh_compression, KHR_mesh_quantization and
// KHR_materials_unlit; a buffer or image URI that is a URL (http:, ...), absolute or climbing
// out of the upload (`..`); an external buffer with no upload to read it from (read_file unset)
// or missing; a bufferView outside its buffer; an accessor outside its bufferView (checked here
// for every accessor read, not left to tinygltf), of the wrong type, or sparse; an index beyond
// the primitive's vertices; NaN, infinite or out-of-range positions; a node hierarchy with a
// cycle. e.g. `scan.glb: meshes[0].primitives[1].attributes.POSITION: accessor 3 reads bytes
// 0..4800 of bufferView 2 (1200 bytes)`. Fuzzed by tests/fuzz/gltf_fuzz.cpp.
#pragma once

#include <string>
#include <string_view>

#include "ingest/parsed_mesh.h"

namespace patina::bake {

// `bytes` is a GLB (starts with "glTF") or glTF JSON. `name` prefixes every message. The format
// is "glb" or "gltf".
protocol::StatusOr<ParsedMesh> readGltf(std::string_view bytes, const std::string& name,
                                        const ReadOptions& options = {});

// A GLB: the first four bytes are "glTF".
bool looksLikeGlb(std::string_view bytes);
// glTF JSON: the first non-blank byte is '{' (no other format Patina reads starts so).
bool looksLikeGltfJson(std::string_view bytes);

}  // namespace patina::bake
