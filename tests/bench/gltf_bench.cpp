// glTF input (issue 16): GLB ingest MB/s (bake-worker/src/ingest/gltf_reader.h) on a grid of
// n x n vertices (2 (n-1)^2 triangles, ~1M at the default 708): a plain GLB (float POSITION,
// normalized u8 COLOR_0, u32 indices, as most exporters write it) and the same mesh as a Draco
// GLB from Patina's own exporter (export/glb_writer.h). Writes both into a scratch folder
// (argv[1], default /tmp/patina-gltf-bench), ingests each `runs` times (argv[2], default 3) and
// prints one line per run; parse = reading + tinygltf + the reader (what MB/s is of), total =
// all of ingestMesh (the repairs and the edge census too); CPU seconds are the figure to compare
// on a shared machine (the reader alone: readGltf over the bytes in memory).
//   build/bench/gltf_bench [folder] [runs] [grid]

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "export/glb_writer.h"
#include "ingest/gltf_reader.h"
#include "ingest/ingest.h"
#include "process_cpu.h"

namespace fs = std::filesystem;
using namespace patina::bake;
using Json = nlohmann::json;

namespace {

template <typename T>
void append(std::string& bin, const std::vector<T>& v) {
  while (bin.size() % 4 != 0) bin.push_back('\0');
  bin.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

std::string plainGlb(const CutMesh& m) {
  std::vector<float> pos;
  std::vector<std::uint8_t> col;
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    pos.insert(pos.end(), m.positions[i].begin(), m.positions[i].end());
    col.insert(col.end(), {m.colors[i][0], m.colors[i][1], m.colors[i][2], 255});
  }
  std::vector<std::uint32_t> idx;
  for (const Triangle& t : m.triangles) idx.insert(idx.end(), t.begin(), t.end());
  std::string bin;
  append(bin, pos);
  const std::size_t col_at = bin.size();
  append(bin, col);
  const std::size_t idx_at = bin.size();
  append(bin, idx);
  const std::size_t n = m.positions.size();
  Json doc = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"mesh", 0}}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"COLOR_0", 1}}}, {"indices", 2}}}}}}},
      {"buffers", {{{"byteLength", bin.size()}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pos.size() * 4}},
        {{"buffer", 0}, {"byteOffset", col_at}, {"byteLength", col.size()}},
        {{"buffer", 0}, {"byteOffset", idx_at}, {"byteLength", idx.size() * 4}}}},
      {"accessors",
       {{{"bufferView", 0}, {"componentType", 5126}, {"count", n}, {"type", "VEC3"}},
        {{"bufferView", 1}, {"componentType", 5121}, {"normalized", true}, {"count", n}, {"type", "VEC4"}},
        {{"bufferView", 2}, {"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}}}},
  };
  std::string j = doc.dump();
  while (j.size() % 4 != 0) j.push_back(' ');
  while (bin.size() % 4 != 0) bin.push_back('\0');
  std::string out = "glTF";
  auto u32 = [&](std::size_t v) {
    const std::uint32_t x = static_cast<std::uint32_t>(v);
    out.append(reinterpret_cast<const char*>(&x), 4);
  };
  u32(2);
  u32(28 + j.size() + bin.size());
  u32(j.size());
  u32(0x4E4F534A);
  out += j;
  u32(bin.size());
  u32(0x004E4942);
  out += bin;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::path("/tmp/patina-gltf-bench");
  const int runs = argc > 2 ? std::atoi(argv[2]) : 3;
  const int n = argc > 3 ? std::atoi(argv[3]) : 708;
  fs::create_directories(dir);
  CutMesh m;
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      m.positions.push_back({x * 0.001f, y * 0.001f, 0.01f * std::sin(x * 0.05f) * std::cos(y * 0.07f)});
      m.normals.push_back({0, 0, 1});
      m.colors.push_back({std::uint8_t(x), std::uint8_t(y), 128, 255});
    }
  }
  for (int y = 0; y + 1 < n; ++y) {
    for (int x = 0; x + 1 < n; ++x) {
      const std::uint32_t a = std::uint32_t(y * n + x), b = a + 1, c = a + std::uint32_t(n), d = c + 1;
      m.triangles.push_back({a, b, d});
      m.triangles.push_back({a, d, c});
    }
  }
  std::ofstream(dir / "plain.glb", std::ios::binary) << plainGlb(m);
  GlbFrame frame;
  frame.metres_per_unit = 1;
  frame.grid = {16, {0, 0, -0.01}, n * 0.001, n * 0.001 / 65535};
  auto draco = encodeGlb(m, frame, Json::object());
  if (!draco.isOk()) {
    std::fprintf(stderr, "%s\n", draco.status().message().c_str());
    return 1;
  }
  std::ofstream(dir / "draco.glb", std::ios::binary) << draco->bytes;
  for (const char* name : {"plain.glb", "draco.glb"}) {
    const double mb = double(fs::file_size(dir / name)) / 1e6;
    for (int r = 0; r < runs; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = processCpuSeconds();
      auto result = ingestMesh(dir / name);
      const double cpu = processCpuSeconds() - c0;
      const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!result.isOk()) {
        std::fprintf(stderr, "%s\n", result.status().message().c_str());
        return 1;
      }
      const auto& rep = result->report;
      // The reader alone (tinygltf + gltf_reader over bytes in memory), in CPU seconds.
      std::ifstream in(dir / name, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      const double r0 = processCpuSeconds();
      auto parsed = readGltf(bytes, name);
      const double reader_cpu = processCpuSeconds() - r0;
      if (!parsed.isOk()) return 1;
      std::printf("%s run %d: %llu triangles, %llu vertices, %.1f MB parsed in %.2f s wall (%.1f MB/s), ingest total "
                  "%.2f s wall, %.2f s CPU; the reader alone %.2f s CPU (%.1f MB/s per CPU second)\n",
                  name, r, static_cast<unsigned long long>(rep.triangles),
                  static_cast<unsigned long long>(rep.vertices), mb, rep.parse_seconds, mb / rep.parse_seconds, total,
                  cpu, reader_cpu, mb / reader_cpu);
    }
  }
  return 0;
}
