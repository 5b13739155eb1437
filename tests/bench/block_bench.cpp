// Bakes by blocks (issue 20 item 2): error of the blocked AO against one full BVH, against time
// and the tracing's own peak memory. One process per configuration so the peak is its own:
//
//   block_bench --mesh F --rays K [--block-triangles N (0 = single BVH)] [--halo-factor X]
//               [--far-triangles N] [--seed S] [--threads T] --out values.f32
//     ingests F, builds the streamed DAG, frees the mesh (blocked runs), resets the peak RSS
//     (/proc/self/clear_refs 5), traces AO for every vertex and writes them (float32 per
//     full-resolution vertex, NaN where unused); prints one JSON line: seconds, BVH seconds,
//     the trace's peak RSS, the block metrics.
//   block_bench --compare A.f32 B.f32 [C.f32]
//     RMS and max |A - B| (and, with C = A's rays under another seed, the Monte-Carlo RMS
//     |A - C| / sqrt 2) over the vertices both have: one JSON line.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <malloc.h>
#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "lighting/block_tracing.h"
#include "lighting/dag_vertices.h"
#include "lighting/occlusion_transfer.h"
#include "raycast/shared_ray_scene.h"

using namespace patina::bake;

namespace {

long statusKib(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::string key = std::string(field) + ":";
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::stol(line.substr(key.size()));
  }
  return -1;
}

std::vector<float> readValues(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  in.seekg(0, std::ios::end);
  std::vector<float> v(std::size_t(in.tellg()) / sizeof(float));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
  return v;
}

int compare(const std::string& a_path, const std::string& b_path, const std::string& c_path) {
  const std::vector<float> a = readValues(a_path), b = readValues(b_path);
  if (a.size() != b.size()) throw std::runtime_error("sizes differ");
  auto diff = [&](const std::vector<float>& x, const std::vector<float>& y) {
    double sum = 0, max = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (std::isnan(x[i]) || std::isnan(y[i])) continue;
      const double e = double(x[i]) - double(y[i]);
      sum += e * e;
      max = std::max(max, std::fabs(e));
      ++n;
    }
    return std::make_pair(n ? std::sqrt(sum / double(n)) : 0.0, max);
  };
  const auto [rms, max] = diff(a, b);
  nlohmann::json out = {{"rms", rms}, {"max", max}};
  if (!c_path.empty()) out["monteCarloRms"] = diff(a, readValues(c_path)).first / std::sqrt(2.0);
  std::cout << out.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (!args.empty() && args[0] == "--compare") {
      if (args.size() < 3) throw std::runtime_error("--compare A B [C]");
      return compare(args[1], args[2], args.size() > 3 ? args[3] : "");
    }
    std::string mesh_path, out_path;
    lighting::TransferOptions options;
    options.rays = 64;
    lighting::BlockSettings blocks;
    for (std::size_t i = 0; i + 1 < args.size(); i += 2) {
      const std::string& k = args[i];
      const std::string& v = args[i + 1];
      if (k == "--mesh") mesh_path = v;
      else if (k == "--out") out_path = v;
      else if (k == "--rays") options.rays = std::stoi(v);
      else if (k == "--block-triangles") blocks.block_triangles = std::uint32_t(std::stoul(v));
      else if (k == "--halo-factor") blocks.halo_factor = std::stod(v);
      else if (k == "--far-triangles") blocks.far_triangles = std::stoull(v);
      else if (k == "--seed") options.seed = std::stoull(v);
      else if (k == "--threads") options.threads = std::stoi(v);
      else throw std::runtime_error("unknown option " + k);
    }
    if (mesh_path.empty() || out_path.empty()) throw std::runtime_error("--mesh and --out are required");
    auto ingested = ingestMesh(mesh_path);
    if (!ingested.isOk()) throw std::runtime_error(ingested.status().message());
    Mesh mesh = std::move(ingested->mesh);
    HierarchyOptions hierarchy;
    hierarchy.spill_nodes = true;
    hierarchy.threads = options.threads;
    auto built = buildPatchDag(mesh, hierarchy);
    if (!built.isOk()) throw std::runtime_error(built.status().message());
    PatchDag dag = std::move(built).value();
    const std::size_t mesh_vertices = mesh.vertexCount();
    if (blocks.block_triangles > 0) {
      mesh = Mesh{};
      malloc_trim(0);
    }
    { std::ofstream("/proc/self/clear_refs") << "5"; }
    const long rss_before = statusKib("VmRSS");
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<float> values;
    double bvh_seconds = 0;
    nlohmann::json metrics;
    if (blocks.block_triangles > 0) {
      lighting::BlockTracer tracer(dag, blocks, std::nullopt, options.threads);
      std::uint64_t rays = 0;
      values = lighting::blockedTransfer(tracer, options, {}, rays);
      bvh_seconds = tracer.buildSeconds();
      metrics = tracer.metrics();
    } else {
      const lighting::TracingSetup tracing = lighting::prepareTracing(dag, mesh);
      bvh_seconds = tracing.build_seconds;
      const auto& p = tracing.points;
      const std::vector<float> v =
          lighting::computeAmbientOcclusion(*tracing.scene, mesh, {p.positions, p.normals, p.ids}, options);
      values.assign(mesh_vertices, std::nanf(""));
      for (std::size_t i = 0; i < p.source.size(); ++i) values[p.source[i]] = v[i];
      releaseSharedRayScene(mesh);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const long peak = statusKib("VmHWM");
    std::ofstream(out_path, std::ios::binary)
        .write(reinterpret_cast<const char*>(values.data()), std::streamsize(values.size() * sizeof(float)));
    std::cout << nlohmann::json({{"mesh", mesh_path},
                                 {"rays", options.rays},
                                 {"blockTriangles", blocks.block_triangles},
                                 {"haloFactor", blocks.halo_factor},
                                 {"farTrianglesBudget", blocks.far_triangles},
                                 {"seconds", seconds},
                                 {"bvhSeconds", bvh_seconds},
                                 {"rssBeforeMiB", double(rss_before) / 1024.0},
                                 {"tracePeakRssMiB", double(peak) / 1024.0},
                                 {"blocks", metrics}})
                     .dump()
              << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "block_bench: " << e.what() << "\n";
    return 2;
  }
}
