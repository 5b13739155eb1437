// Scan colour (issue 16): ingest MB/s of a textured OBJ (vt + mtllib + map_Kd) and the
// texture-to-vertex transfer time (color/scan_color.h) for a 1M-triangle mesh with an 8k atlas.
// Writes the inputs into a scratch folder (argv[1], default /tmp/patina-scan-bench), ingests
// them `runs` times (argv[2], default 3) and prints one line per run.
//   build/bench/scan_color_bench [folder] [runs] [grid] [atlas]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "color/photo_image.h"
#include "ingest/ingest.h"

namespace fs = std::filesystem;
using namespace patina::bake;

int main(int argc, char** argv) {
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::path("/tmp/patina-scan-bench");
  const int runs = argc > 2 ? std::atoi(argv[2]) : 3;
  const int n = argc > 3 ? std::atoi(argv[3]) : 708;       // n x n vertices: 2 (n-1)^2 ~ 1M triangles
  const int atlas = argc > 4 ? std::atoi(argv[4]) : 8192;  // atlas side, texels
  fs::create_directories(dir);
  if (!fs::exists(dir / "atlas.png")) {
    color::PhotoImage image;
    image.width = image.height = atlas;
    image.rgb.resize(std::size_t(atlas) * atlas * 3);
    for (int y = 0; y < atlas; ++y) {
      for (int x = 0; x < atlas; ++x) {
        float* p = &image.rgb[(std::size_t(y) * atlas + x) * 3];
        p[0] = 0.5f + 0.5f * std::sin(x * 0.05f);
        p[1] = 0.5f + 0.5f * std::sin(y * 0.031f);
        p[2] = ((x / 37 + y / 53) % 2) ? 0.8f : 0.1f;
      }
    }
    if (!color::writePhoto(image, dir / "atlas.png").isOk()) return 1;
  }
  {
    std::ofstream mtl(dir / "scan.mtl");
    mtl << "newmtl atlas\nmap_Kd atlas.png\n";
    std::ofstream obj(dir / "scan.obj");
    obj << "mtllib scan.mtl\n";
    char line[128];
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double x = i * 0.1, y = j * 0.1, z = 0.3 * std::sin(i * 0.07) * std::cos(j * 0.05);
        std::snprintf(line, sizeof line, "v %.4f %.4f %.4f\n", x, y, z);
        obj << line;
      }
    }
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        std::snprintf(line, sizeof line, "vt %.6f %.6f\n", (i + 0.5) / n, (j + 0.5) / n);
        obj << line;
      }
    }
    obj << "usemtl atlas\n";
    for (int j = 0; j + 1 < n; ++j) {
      for (int i = 0; i + 1 < n; ++i) {
        const int a = j * n + i + 1, b = a + 1, c = a + n, d = c + 1;
        obj << "f " << a << '/' << a << ' ' << b << '/' << b << ' ' << d << '/' << d << '\n';
        obj << "f " << a << '/' << a << ' ' << d << '/' << d << ' ' << c << '/' << c << '\n';
      }
    }
  }
  const double mb = double(fs::file_size(dir / "scan.obj")) / 1e6;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    auto result = ingestMesh(dir / "scan.obj");
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!result.isOk()) {
      std::fprintf(stderr, "%s\n", result.status().message().c_str());
      return 1;
    }
    const auto& rep = result->report;
    const double transfer = rep.texture["seconds"].get<double>();
    std::printf(
        "run %d: %llu triangles, OBJ %.1f MB parsed in %.2f s (%.1f MB/s), atlas %dx%d: texture read + transfer + loss "
        "%.2f s, ingest total %.2f s, loss mean dE %.2f p95 %.2f\n",
        r, static_cast<unsigned long long>(rep.triangles), mb, rep.parse_seconds, mb / rep.parse_seconds, atlas, atlas,
        transfer, total, rep.texture["textures"][0]["deltaE"]["mean"].get<double>(),
        rep.texture["textures"][0]["deltaE"]["p95"].get<double>());
  }
  return 0;
}
