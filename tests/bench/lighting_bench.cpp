// Lighting bake benchmarks (issue 7; not part of ctest). Modes:
//   lighting_bench speed  [--triangles N] [--rays K] [--vertices M] [--reps R]
//       AO kernel rays/s vs a bare Embree occlusion loop (rtcOccluded1M and rtcOccluded1, same
//       scene flags, same rays, same 2 threads), alternated R (5) times in one run, best wall and CPU time of each.
//   lighting_bench stage  [--triangles N] [--rays K] [--reps R]
//       the whole bakeAmbientOcclusion stage (BVH build, vertex collection, tracing, scatter to
//       every node of a real DAG) vs the bare rtcOccluded1M loop over the same rays.
//   lighting_bench big    [--triangles N] [--rays K]
//       BVH build + AO of every vertex of an N-triangle relief (the 4M x 128 rays <= 60 s target).
//   lighting_bench curves --mesh igea|relief [--triangles N] [--subset S] [--csv FILE]
//       error vs rays vs seconds against a 4096-ray reference; SH order 1 vs 2; bounces 0-3.
// Prints markdown tables (docs/benchmarks.md "Lighting bakes").
#include <embree3/rtcore.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "lighting/occlusion_transfer.h"
#include "lighting/spherical_harmonics.h"
#include "pipeline.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"

using namespace patina::bake;
using namespace patina::bake::lighting;

namespace {

// Process CPU seconds (all threads): on a shared machine this, divided by the cores, is what the
// run would take with the cores to itself.
double cpuNow() { return double(std::clock()) / CLOCKS_PER_SEC; }

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string arg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 2; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  }
  return fallback;
}

Mesh reliefMesh(std::uint64_t triangles) {
  GenerateOptions g;
  g.kind = "relief";
  g.triangles = triangles;
  g.seed = 7;
  auto mesh = generateMesh(g);
  if (!mesh.isOk()) {
    std::fprintf(stderr, "generate: %s\n", mesh.status().toString().c_str());
    std::exit(1);
  }
  return std::move(mesh).value();
}

Mesh igeaMesh() {
  auto r = ingestMesh(PATINA_SHARED_DATA "/igea.ply");
  if (!r.isOk()) {
    std::fprintf(stderr, "ingest: %s\n", r.status().toString().c_str());
    std::exit(1);
  }
  return std::move(r).value().mesh;
}

void ensureNormals(Mesh& mesh) {
  if (mesh.normals.size() != mesh.positions.size()) mesh.normals = areaWeightedNormals(mesh);
}

// A bare Embree scene with RayScene's flags (ROBUST, MEDIUM), positions as given.
struct BareScene {
  RTCDevice device;
  RTCScene scene;
  explicit BareScene(const Mesh& mesh) {
    device = rtcNewDevice(nullptr);
    scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, mesh.positions.size() + 1));
    std::memcpy(v, mesh.positions.data(), mesh.positions.size() * 12);
    auto* t = static_cast<std::uint32_t*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, mesh.triangles.size()));
    std::memcpy(t, mesh.triangles.data(), mesh.triangles.size() * 12);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
  }
  ~BareScene() {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }
};

template <typename F>
void onThreads(int threads, F&& body) {
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      patina::bake::ScopedFlushDenormals ftz;
      body(t);
    });
  for (auto& th : pool) th.join();
}

int speed(int argc, char** argv) {
  const auto triangles = std::stoull(arg(argc, argv, "--triangles", "1000000"));
  const int k = std::stoi(arg(argc, argv, "--rays", "64"));
  const auto max_vertices = std::stoull(arg(argc, argv, "--vertices", "100000"));
  const int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  Mesh mesh = reliefMesh(triangles);
  ensureNormals(mesh);
  const std::size_t n = std::min<std::size_t>(mesh.positions.size(), max_vertices);
  std::vector<std::uint64_t> ids(n);
  for (std::size_t i = 0; i < n; ++i) ids[i] = i;
  const RayScene scene(mesh);
  const BareScene bare(mesh);
  TransferOptions options;
  options.rays = k;
  options.threads = threads;
  // The very rays the kernel traces, precomputed for the bare loops.
  std::vector<RTCRay> rays;
  rays.reserve(n * std::size_t(k));
  std::vector<Ray> tmp;
  for (std::size_t i = 0; i < n; ++i) {
    pointRays(scene, mesh.positions[i], mesh.normals[i], ids[i], options, tmp);
    for (const Ray& r : tmp) {
      RTCRay x{};
      x.org_x = r.origin[0];
      x.org_y = r.origin[1];
      x.org_z = r.origin[2];
      x.dir_x = r.direction[0];
      x.dir_y = r.direction[1];
      x.dir_z = r.direction[2];
      x.tnear = r.tnear;
      x.tfar = r.tfar;
      x.mask = 0xFFFFFFFFu;
      rays.push_back(x);
    }
  }
  const std::size_t total = rays.size();
  std::vector<RTCRay> work(total);
  auto bareLoop = [&](bool stream) {
    const double t0 = now();
    onThreads(threads, [&](int t) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      // Interleaved chunks of one vertex's rays (k), like the kernel's blocks.
      for (std::size_t v = std::size_t(t) * 32; v < n; v += std::size_t(threads) * 32) {
        const std::size_t end = std::min(n, v + 32);
        for (std::size_t u = v; u < end; ++u) {
          RTCRay* chunk = work.data() + u * std::size_t(k);
          if (stream) {
            rtcOccluded1M(bare.scene, &ctx, chunk, unsigned(k), sizeof(RTCRay));
          } else {
            for (int i = 0; i < k; ++i) rtcOccluded1(bare.scene, &ctx, chunk + i);
          }
        }
      }
    });
    return now() - t0;
  };
  // Alternate the three, `reps` times; best wall and best CPU time of each (the machine is
  // shared: the best of several short runs is the least disturbed).
  const int reps = std::stoi(arg(argc, argv, "--reps", "5"));
  double wall[3] = {1e9, 1e9, 1e9}, cpu[3] = {1e9, 1e9, 1e9};
  std::size_t occluded = 0;
  double ao_mean = 0;
  for (int rep = 0; rep < reps; ++rep) {
    for (int method = 0; method < 3; ++method) {
      if (method < 2) std::memcpy(work.data(), rays.data(), total * sizeof(RTCRay));  // fresh tfar
      const double c0 = cpuNow();
      double w = 0;
      if (method < 2) {
        w = bareLoop(method == 0);
        if (method == 0) {
          occluded = 0;
          for (const RTCRay& r : work) occluded += r.tfar < 0;
        }
      } else {
        const double t0 = now();
        const auto ao = computeAmbientOcclusion(
            scene, mesh, {std::span(mesh.positions).first(n), std::span(mesh.normals).first(n), ids}, options);
        w = now() - t0;
        ao_mean = 0;
        for (float a : ao) ao_mean += a;
        ao_mean /= double(ao.size());
      }
      wall[method] = std::min(wall[method], w);
      cpu[method] = std::min(cpu[method], cpuNow() - c0);
    }
  }
  std::printf(
      "| mesh | vertices | rays/vertex | occluded | bare rtcOccluded1M Mrays/s | bare rtcOccluded1 Mrays/s | AO kernel Mrays/s | kernel / best bare (wall) | kernel / best bare (CPU time) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  const double m = double(total) / 1e6;
  std::printf("| relief %llu tri | %zu | %d | %.1f%% (AO mean %.3f) | %.2f | %.2f | %.2f | %.0f%% | %.0f%% |\n",
              (unsigned long long)mesh.triangleCount(), n, k, 100.0 * double(occluded) / double(total), ao_mean,
              m / wall[0], m / wall[1], m / wall[2], 100.0 * std::min(wall[0], wall[1]) / wall[2],
              100.0 * std::min(cpu[0], cpu[1]) / cpu[2]);
  return 0;
}

int stage(int argc, char** argv) {
  const auto triangles = std::stoull(arg(argc, argv, "--triangles", "200000"));
  const int k = std::stoi(arg(argc, argv, "--rays", "64"));
  const int reps = std::stoi(arg(argc, argv, "--reps", "3"));
  const int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  BakeInputs inputs;
  patina::protocol::AmbientOcclusionEffect effect;
  effect.rays = k;
  inputs.scene.ambient_occlusion = effect;
  inputs.scene.color.reset();
  BakeState state;
  state.inputs = &inputs;
  state.mesh = reliefMesh(triangles);
  ensureNormals(state.mesh);
  const double th = now();
  auto dag = buildPatchDag(state.mesh, {});
  if (!dag.isOk()) {
    std::fprintf(stderr, "buildPatchDag: %s\n", dag.status().message().c_str());
    return 1;
  }
  state.dag = std::move(dag).value();
  std::fprintf(stderr, "DAG: %zu nodes in %.1f s\n", state.dag.nodes.size(), now() - th);
  // The stage shades each used input vertex once with the normal its nodes carry (= the
  // input normal here) and its index as id: the same rays as pointRays gives.
  const Mesh& mesh = state.mesh;
  const RayScene scene(mesh);
  const BareScene bare(mesh);
  TransferOptions options;
  options.rays = k;
  std::vector<RTCRay> rays;
  rays.reserve(mesh.vertexCount() * std::size_t(k));
  std::vector<Ray> tmp;
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i) {
    pointRays(scene, mesh.positions[i], mesh.normals[i], i, options, tmp);
    for (const Ray& r : tmp) {
      RTCRay x{};
      x.org_x = r.origin[0];
      x.org_y = r.origin[1];
      x.org_z = r.origin[2];
      x.dir_x = r.direction[0];
      x.dir_y = r.direction[1];
      x.dir_z = r.direction[2];
      x.tnear = r.tnear;
      x.tfar = r.tfar;
      x.mask = 0xFFFFFFFFu;
      rays.push_back(x);
    }
  }
  std::vector<RTCRay> work(rays.size());
  const std::size_t n = mesh.vertexCount();
  double bare_wall = 1e9, bare_cpu = 1e9, stage_wall = 1e9, stage_cpu = 1e9;
  nlohmann::json metrics;
  BakeObserver observer;
  for (int rep = 0; rep < reps; ++rep) {
    std::memcpy(work.data(), rays.data(), rays.size() * sizeof(RTCRay));
    double c0 = cpuNow(), t0 = now();
    onThreads(threads, [&](int t) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (std::size_t v = std::size_t(t) * 32; v < n; v += std::size_t(threads) * 32) {
        const std::size_t end = std::min(n, v + 32);
        for (std::size_t u = v; u < end; ++u)
          rtcOccluded1M(bare.scene, &ctx, work.data() + u * std::size_t(k), unsigned(k), sizeof(RTCRay));
      }
    });
    bare_wall = std::min(bare_wall, now() - t0);
    bare_cpu = std::min(bare_cpu, cpuNow() - c0);
    for (PatchNode& node : state.dag.nodes) node.attributes.clear();
    c0 = cpuNow();
    t0 = now();
    metrics = bakeAmbientOcclusion(state, StageContext("bakeAmbientOcclusion", observer));
    stage_wall = std::min(stage_wall, now() - t0);
    stage_cpu = std::min(stage_cpu, cpuNow() - c0);
  }
  const double m = double(rays.size()) / 1e6;
  std::printf(
      "| mesh | nodes | vertices | rays/vertex | bare rtcOccluded1M Mrays/s | AO stage Mrays/s (whole stage: BVH, collect, trace, scatter) | stage / bare (wall) | stage / bare (CPU time) | stage BVH s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| relief %zu tri | %zu | %zu | %d | %.2f | %.2f | %.0f%% | %.0f%% | %.2f |\n", mesh.triangleCount(),
              state.dag.nodes.size(), n, k, m / bare_wall, m / stage_wall, 100.0 * bare_wall / stage_wall,
              100.0 * bare_cpu / stage_cpu, metrics["bvhSeconds"].get<double>());
  return 0;
}

int big(int argc, char** argv) {
  const auto triangles = std::stoull(arg(argc, argv, "--triangles", "4000000"));
  const int k = std::stoi(arg(argc, argv, "--rays", "128"));
  const double t_gen = now();
  Mesh mesh = reliefMesh(triangles);
  ensureNormals(mesh);
  const double t0 = now();
  const double c0 = cpuNow();
  const RayScene scene(mesh);
  const double t1 = now();
  const double c1 = cpuNow();
  TransferOptions options;
  options.rays = k;
  std::vector<std::uint64_t> ids(mesh.positions.size());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  const auto ao = computeAmbientOcclusion(scene, mesh, {mesh.positions, mesh.normals, ids}, options);
  const double t2 = now();
  const double c2 = cpuNow();
  double mean = 0;
  for (float a : ao) mean += a;
  std::printf(
      "| triangles | vertices | rays/vertex | generate s | BVH s (CPU s) | AO s (CPU s) | total BVH+AO s | total CPU s / 2 cores | Mrays/s | AO mean |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| %zu | %zu | %d | %.1f | %.2f (%.1f) | %.1f (%.1f) | %.1f | %.1f | %.2f | %.3f |\n",
              mesh.triangleCount(), mesh.vertexCount(), k, t0 - t_gen, t1 - t0, c1 - c0, t2 - t1, c2 - c1, t2 - t0,
              (c2 - c0) / 2, double(mesh.vertexCount()) * k / (t2 - t1) / 1e6, mean / double(ao.size()));
  return 0;
}

struct Subset {
  std::vector<Vec3f> p, n;
  std::vector<std::uint64_t> ids;
};

Subset subsetOf(const Mesh& mesh, std::size_t count) {
  Subset s;
  const std::size_t stride = std::max<std::size_t>(1, mesh.positions.size() / count);
  for (std::size_t i = 0; i < mesh.positions.size(); i += stride) {
    const Vec3f& nn = mesh.normals[i];
    if (nn[0] == 0 && nn[1] == 0 && nn[2] == 0) continue;
    s.p.push_back(mesh.positions[i]);
    s.n.push_back(nn);
    s.ids.push_back(i);
  }
  return s;
}

void errors(const std::vector<float>& a, const std::vector<float>& ref, double& rms, double& mx) {
  double s = 0;
  mx = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(double(a[i]) - ref[i]);
    s += d * d;
    mx = std::max(mx, d);
  }
  rms = std::sqrt(s / double(a.size()));
}

int curves(int argc, char** argv) {
  const std::string which = arg(argc, argv, "--mesh", "relief");
  const std::size_t subset_size = std::stoull(arg(argc, argv, "--subset", "2000"));
  const std::string csv_path = arg(argc, argv, "--csv", "");
  Mesh mesh = which == "igea" ? igeaMesh() : reliefMesh(std::stoull(arg(argc, argv, "--triangles", "1000000")));
  ensureNormals(mesh);
  const std::string name = which == "igea" ? "igea" : "relief " + std::to_string(mesh.triangleCount() / 1000) + "k";
  const double tb = now();
  const RayScene scene(mesh);
  const double bvh = now() - tb;
  const Subset s = subsetOf(mesh, subset_size);
  const double scale_up = double(mesh.vertexCount()) / double(s.p.size());
  std::FILE* csv = csv_path.empty() ? nullptr : std::fopen(csv_path.c_str(), "a");
  std::printf(
      "\n%s: %zu vertices, %zu triangles, BVH %.2f s; errors on %zu vertices vs 4096 rays (other directions)\n\n",
      name.c_str(), mesh.vertexCount(), mesh.triangleCount(), bvh, s.p.size());
  TransferOptions options;
  options.seed = 4096;
  options.rays = 4096;
  const auto ref = computeAmbientOcclusion(scene, mesh, {s.p, s.n, s.ids}, options);
  std::printf(
      "| rays/vertex | RMS error | max error | seconds (subset) | seconds, whole mesh (projected) |\n|---|---|---|---|---|\n");
  for (const int k : {8, 16, 32, 64, 128, 256, 512, 1024}) {
    options.rays = k;
    options.seed = 1;
    const double t0 = now();
    const auto a = computeAmbientOcclusion(scene, mesh, {s.p, s.n, s.ids}, options);
    const double secs = now() - t0;
    double rms, mx;
    errors(a, ref, rms, mx);
    std::printf("| %d | %.4f | %.4f | %.3f | %.1f |\n", k, rms, mx, secs, secs * scale_up);
    if (csv) std::fprintf(csv, "%s,ao,%d,%.6f,%.6f,%.4f\n", name.c_str(), k, rms, mx, secs * scale_up);
  }
  // Whole-mesh measurement at the default (128) to check the projection.
  {
    options.rays = 128;
    std::vector<std::uint64_t> ids(mesh.vertexCount());
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
    const double t0 = now();
    (void)computeAmbientOcclusion(scene, mesh, {mesh.positions, mesh.normals, ids}, options);
    std::printf("\nmeasured whole mesh at 128 rays: %.1f s (%.2f Mrays/s)\n", now() - t0,
                double(mesh.vertexCount()) * 128 / (now() - t0) / 1e6);
  }
  // SH order 1 vs 2: Monte-Carlo error of the unit-sky and raking-light irradiance vs a 4096-ray
  // reference of the same order, and the truncation error of the raking light vs the exact
  // shadowed cosine V(p,s) max(n.s, 0) (a directional light of unit irradiance: L_j = pi Y_j(s)).
  const Vec3d sun{std::cos(0.3) * 0.8, std::sin(0.3) * 0.8, 0.6};
  std::vector<float> exact(s.p.size());
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    const double d = s.n[i][0] * sun[0] + s.n[i][1] * sun[1] + s.n[i][2] * sun[2];
    const Vec3f o = scene.offsetOrigin(s.p[i], s.n[i]);
    const bool blocked = scene.occluded(o, {float(sun[0]), float(sun[1]), float(sun[2])}, 0, 3e38f);
    exact[i] = blocked ? 0.0f : float(std::max(0.0, d));
  }
  std::printf(
      "\n| SH order | rays/vertex | RMS error unit sky | RMS error raking light (MC) | RMS truncation error raking light | seconds, whole mesh (projected) |\n|---|---|---|---|---|---|\n");
  for (const int order : {1, 2}) {
    const int c = shCoefficientCount(order);
    double ysun[9];
    evaluateShBasis(order, sun, ysun);
    auto shade = [&](const std::vector<float>& t, std::vector<float>& sky, std::vector<float>& raking) {
      sky.resize(s.p.size());
      raking.resize(s.p.size());
      for (std::size_t i = 0; i < s.p.size(); ++i) {
        sky[i] = float(2.0 * std::sqrt(std::numbers::pi) * t[i * c]);
        double e = 0;
        for (int j = 0; j < c; ++j) e += std::numbers::pi * ysun[j] * t[i * c + j];
        raking[i] = float(e);
      }
    };
    TransferOptions sh;
    sh.sh_order = order;
    sh.rays = 4096;
    sh.seed = 4096;
    std::vector<float> ref_sky, ref_raking;
    shade(computeTransfer(scene, mesh, {s.p, s.n, s.ids}, sh), ref_sky, ref_raking);
    for (const int k : {16, 64, 256, 1024}) {
      sh.rays = k;
      sh.seed = 1;
      const double t0 = now();
      const auto t = computeTransfer(scene, mesh, {s.p, s.n, s.ids}, sh);
      const double secs = now() - t0;
      std::vector<float> sky, raking;
      shade(t, sky, raking);
      double r1, r2, r3, mx;
      errors(sky, ref_sky, r1, mx);
      errors(raking, ref_raking, r2, mx);
      errors(raking, exact, r3, mx);
      std::printf("| %d | %d | %.4f | %.4f | %.4f | %.1f |\n", order, k, r1, r2, r3, secs * scale_up);
      if (csv) std::fprintf(csv, "%s,sh%d,%d,%.6f,%.6f,%.4f\n", name.c_str(), order, k, r2, r3, secs * scale_up);
    }
  }
  // Bounces 0-3 (albedo 0.5, 64 rays): what each bounce adds, and what it costs (the bounce
  // passes run over every full-resolution vertex, measured, not projected).
  std::printf(
      "\n| bounces | mean irradiance | RMS change vs 3 bounces | seconds, whole mesh (measured full-res passes + projected subset pass) |\n|---|---|---|---|\n");
  std::vector<std::vector<float>> by_bounce;
  std::vector<double> secs_by_bounce;
  for (int b = 0; b <= 3; ++b) {
    TransferOptions bo;
    bo.rays = 64;
    bo.bounces = b;
    const double t0 = now();
    const auto e = computeAmbientOcclusion(scene, mesh, {s.p, s.n, s.ids}, bo);
    const double total = now() - t0;
    // Split: full-res passes (measured) + subset pass scaled to the whole mesh.
    const double subset_pass_est = total / (double(b) * scale_up + 1.0);
    secs_by_bounce.push_back(total - subset_pass_est + subset_pass_est * scale_up);
    by_bounce.push_back(e);
  }
  for (int b = 0; b <= 3; ++b) {
    double rms, mx, mean = 0;
    errors(by_bounce[b], by_bounce[3], rms, mx);
    for (float v : by_bounce[b]) mean += v;
    std::printf("| %d | %.4f | %.4f | %.1f |\n", b, mean / double(by_bounce[b].size()), rms, secs_by_bounce[b]);
    if (csv) std::fprintf(csv, "%s,bounce,%d,%.6f,%.6f,%.4f\n", name.c_str(), b, rms, mx, secs_by_bounce[b]);
  }
  if (csv) std::fclose(csv);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "speed") return speed(argc, argv);
  if (mode == "big") return big(argc, argv);
  if (mode == "stage") return stage(argc, argv);
  if (mode == "curves") return curves(argc, argv);
  std::fprintf(stderr, "usage: lighting_bench speed|stage|big|curves [options] (see the file header)\n");
  return 2;
}
