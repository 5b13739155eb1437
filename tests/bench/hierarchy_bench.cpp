// Hierarchy and chunk benchmarks (issue 3), results in docs/benchmarks.md "Hierarchy and chunks".
//   hierarchy_bench simplifier --mesh F   meshoptimizer vs OpenMesh's decimater on the level-0 cells
//   hierarchy_bench accuracy   --mesh F   position bits x Draco level -> bytes, errors, times
//   hierarchy_bench cuts       --mesh F   nodes / triangles drawn vs screen-space error target
//   hierarchy_bench folds --mesh F        folded triangles with and without the fold rejection
//   hierarchy_bench memory --triangles N [--keep-mesh]
//                                         where the bytes of a build go (generated grid, RSS split)
// Plain timing mains (not Google Benchmark), single-threaded, timed in thread CPU seconds; each
// prints a Markdown table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <draco/compression/decode.h>
#include <meshoptimizer.h>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "hierarchy/patch_encoder.h"
#include "hierarchy/triangle_distance.h"
#include "ingest/ingest.h"

#include <malloc.h>
#include <fstream>

#include "../unit/hierarchy/dag_checks.h"
#include "../unit/hierarchy/surface_checks.h"

using namespace patina::bake;
// Thread CPU time: the machine is shared, wall time measures the neighbours.
struct Clock {
  static double now() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
  }
};
using Tris = std::vector<std::array<std::uint32_t, 3>>;

namespace {

double since(double t) { return Clock::now() - t; }

Tris nodeTriangles(const PatchNode& n) {
  Tris t;
  for (const auto& x : n.triangles) t.push_back({x[0], x[1], x[2]});
  return t;
}

Tris simplifyMeshopt(const PatchNode& n, const Tris& in) {
  std::vector<unsigned> out(in.size() * 3);
  std::size_t k =
      meshopt_simplify(out.data(), &in[0][0], in.size() * 3, &n.positions[0][0], n.positions.size(), sizeof(Vec3f),
                       in.size() / 2 * 3, std::numeric_limits<float>::max(), meshopt_SimplifyLockBorder, nullptr);
  Tris r(k / 3);
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = {out[3 * i], out[3 * i + 1], out[3 * i + 2]};
  return r;
}

using OMesh = OpenMesh::TriMesh_ArrayKernelT<>;

Tris simplifyOpenMesh(const PatchNode& n, const Tris& in) {
  OMesh m;
  std::vector<OMesh::VertexHandle> vh;
  for (const Vec3f& p : n.positions) vh.push_back(m.add_vertex(OMesh::Point(p[0], p[1], p[2])));
  for (const auto& t : in) m.add_face(vh[t[0]], vh[t[1]], vh[t[2]]);
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  for (auto v : m.vertices())
    if (m.is_boundary(v)) m.status(v).set_locked(true);
  OpenMesh::Decimater::DecimaterT<OMesh> decimater(m);
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  decimater.add(quadric);
  decimater.initialize();
  decimater.decimate_to_faces(0, in.size() / 2);
  Tris r;
  for (auto f : m.faces()) {
    if (m.status(f).deleted()) continue;
    std::array<std::uint32_t, 3> t;
    int k = 0;
    for (auto v : m.fv_range(f)) t[k++] = static_cast<std::uint32_t>(v.idx());
    r.push_back(t);
  }
  return r;
}

int simplifierBench(const Mesh& mesh) {
  auto dag = buildPatchDag(mesh);
  if (!dag.isOk()) return 1;
  struct Row {
    const char* name;
    Tris (*run)(const PatchNode&, const Tris&);
    double seconds = 0, max_error = 0, sum_error = 0;
    std::size_t in = 0, out = 0, cells = 0;
  } rows[] = {{"meshoptimizer 0.18 (LockBorder)", simplifyMeshopt},
              {"OpenMesh 9 DecimaterT + ModQuadricT (locked boundary)", simplifyOpenMesh}};
  for (Row& row : rows) {
    for (const PatchNode& n : dag->nodes) {
      if (n.level != 0) continue;
      Tris in = nodeTriangles(n);
      auto t = Clock::now();
      Tris out = row.run(n, in);
      row.seconds += since(t);
      double h = sampledHausdorff(n.positions, out, in, 3);
      row.max_error = std::max(row.max_error, h);
      row.sum_error += h;
      row.in += in.size();
      row.out += out.size();
      ++row.cells;
    }
  }
  std::cout
      << "| simplifier (level-0 cells to 1/2, 1 thread) | cells | triangles in -> out | seconds | Mtri/s | max Hausdorff | mean per-cell Hausdorff |\n|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows)
    std::cout << "| " << r.name << " | " << r.cells << " | " << r.in << " -> " << r.out << " | " << r.seconds << " | "
              << r.in / r.seconds * 1e-6 << " | " << r.max_error << " | " << r.sum_error / r.cells << " |\n";
  std::cout << "ratio OpenMesh/meshopt time: " << rows[1].seconds / rows[0].seconds << "\n";
  return 0;
}

struct DecodedPoint {
  std::array<float, 3> p;
};

int accuracyBench(const Mesh& mesh) {
  auto dag = buildPatchDag(mesh);
  if (!dag.isOk()) return 1;
  double diag = 0;
  {
    float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
    for (const Vec3f& p : mesh.positions)
      for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
    diag = std::sqrt(std::pow(hi[0] - lo[0], 2) + std::pow(hi[1] - lo[1], 2) + std::pow(hi[2] - lo[2], 2));
  }
  std::cout
      << "| position bits | Draco level | bytes / input triangle | bytes / stored triangle | max error | RMS error | max / diagonal | encode s | decode s |\n|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json rows = nlohmann::json::array();
  for (int bits : {10, 12, 14, 16}) {
    for (int level : {1, 4, 7, 10}) {
      PatchEncoding e;
      e.position_bits = bits;
      e.draco_level = level;
      e.threads = 1;
      auto t = Clock::now();
      auto model = encodePatchDag(*dag, e, "mm");
      double encode = since(t);
      if (!model.isOk()) return 1;
      // Decode everything (timed); the finest level also gives the position error: a decoded
      // point's grid cell names its input vertex(es).
      const PositionGrid grid = positionGridFor(*dag, bits);
      std::map<std::array<std::int32_t, 3>, std::vector<std::uint32_t>> cell_vertices;
      for (std::uint32_t i = 0; i < mesh.positions.size(); ++i)
        cell_vertices[quantizePosition(grid, mesh.positions[i])].push_back(i);
      double decode = 0, max_err = 0, sum2 = 0;
      std::size_t points = 0;
      for (const auto& node : model->index["nodes"]) {
        const auto& chunk = model->chunks[node["id"].get<std::size_t>()];
        for (const auto& p : node["patches"]) {
          draco::DecoderBuffer buffer;
          buffer.Init(reinterpret_cast<const char*>(chunk.data()) + p["offset"].get<std::size_t>(),
                      p["size"].get<std::size_t>());
          draco::Decoder decoder;
          auto td = Clock::now();
          auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
          decode += since(td);
          if (!decoded.ok()) return 1;
          if (node["level"] != 0) continue;
          const auto* pos = decoded.value()->GetAttributeByUniqueId(0);
          for (draco::PointIndex i(0); i < decoded.value()->num_points(); ++i) {
            Vec3f q;
            pos->GetMappedValue(i, q.data());
            auto it = cell_vertices.find(quantizePosition(grid, q));
            if (it == cell_vertices.end()) return 1;
            double best = 1e30;
            for (std::uint32_t v : it->second) {
              double d2 = 0;
              for (int k = 0; k < 3; ++k) d2 += std::pow(double(q[k]) - mesh.positions[v][k], 2);
              best = std::min(best, d2);
            }
            max_err = std::max(max_err, std::sqrt(best));
            sum2 += best;
            ++points;
          }
        }
      }
      const double rms = std::sqrt(sum2 / points);
      std::cout << "| " << bits << " | " << level << " | " << double(model->bytes) / mesh.triangleCount() << " | "
                << double(model->bytes) / dag->stats.stored_triangles << " | " << max_err << " | " << rms << " | "
                << max_err / diag << " | " << encode << " | " << decode << " |\n";
      rows.push_back({{"bits", bits},
                      {"level", level},
                      {"bytesPerInputTriangle", double(model->bytes) / mesh.triangleCount()},
                      {"maxError", max_err},
                      {"rmsError", rms},
                      {"maxOverDiagonal", max_err / diag},
                      {"encodeSeconds", encode},
                      {"decodeSeconds", decode}});
    }
  }
  std::cout << "JSON " << rows.dump() << "\n";
  return 0;
}

// Selects the cut for a view: a node is selected when all its parents are and the largest
// parent error projected at the node's sphere exceeds the target (pixels); the roots always.
int cutsBench(const Mesh& mesh) {
  auto dag = buildPatchDag(mesh);
  if (!dag.isOk()) return 1;
  const auto& root = dag->nodes[0].sphere;
  const double fov = 60.0 * M_PI / 180.0, viewport = 1080.0;
  const double k = viewport / (2.0 * std::tan(fov / 2));
  struct View {
    const char* name;
    double dist;  // camera distance from the centre, in root radii
  };
  const View views[] = {{"whole (2.5 R)", 2.5}, {"half (1.2 R)", 1.2}, {"close-up (0.6 R)", 0.6}};
  const double dirs[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::cout
      << "| view (6 directions each) | target px | nodes selected (mean) | triangles drawn (mean) | of full resolution |\n|---|---|---|---|---|\n";
  for (const View& view : views) {
    for (double target : {0.5, 1.0, 2.0, 4.0, 8.0}) {
      double nodes_sum = 0, tris_sum = 0;
      for (const auto& d : dirs) {
        double eye[3] = {root[0] + d[0] * view.dist * root[3], root[1] + d[1] * view.dist * root[3],
                         root[2] + d[2] * view.dist * root[3]};
        std::vector<bool> sel(dag->nodes.size(), false);
        for (std::uint32_t r : dag->roots) sel[r] = true;
        for (const PatchNode& n : dag->nodes) {  // parents come first (coarse to fine ids)
          if (n.parents.empty()) continue;
          bool all = true;
          double worst = 0;
          for (std::uint32_t p : n.parents) {
            all = all && sel[p];
            const auto& s = n.sphere;
            double dist =
                std::sqrt(std::pow(eye[0] - s[0], 2) + std::pow(eye[1] - s[1], 2) + std::pow(eye[2] - s[2], 2)) - s[3];
            dist = std::max(dist, 1e-3 * root[3]);
            worst = std::max(worst, dag->nodes[p].error / dist * k);
          }
          sel[n.id] = all && worst > target;
        }
        std::size_t nodes = 0, tris = 0;
        for (const PatchNode& n : dag->nodes) {
          if (!sel[n.id]) continue;
          ++nodes;
          for (const Patch& p : n.patches)
            if (p.child == kSinkNode || !sel[p.child]) tris += p.triangle_count;
        }
        nodes_sum += nodes;
        tris_sum += tris;
      }
      std::cout << "| " << view.name << " | " << target << " | " << nodes_sum / 6 << " | " << tris_sum / 6 << " | "
                << tris_sum / 6 / mesh.triangleCount() << " |\n";
    }
  }
  return 0;
}

// Resident and peak-resident bytes of this process (/proc/self/status VmRSS, VmHWM).
std::pair<double, double> rssMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  double rss = 0, hwm = 0;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) rss = std::stod(line.substr(6)) / 1024;
    if (line.rfind("VmHWM:", 0) == 0) hwm = std::stod(line.substr(6)) / 1024;
  }
  return {rss, hwm};
}

void resetPeak() { std::ofstream("/proc/self/clear_refs") << "5"; }

template <typename T>
double vecMiB(const std::vector<T>& v) {
  return v.capacity() * sizeof(T) / 1048576.0;
}

// Generates a grid mesh of N triangles (with the area-weighted normals the buildHierarchy stage
// adds), then builds its DAG as a geometry-only bake does (the mesh released once spilled,
// unless --keep-mesh), printing where the bytes are: the mesh, the finished DAG (vector
// capacities), and the build's peak RSS above what it started with.
int memoryBench(std::uint64_t triangles, bool keep_mesh) {
  auto generated = generateMesh({"grid", triangles, 1, {0, 0, 0}});
  if (!generated.isOk()) {
    std::cerr << generated.status().message() << "\n";
    return 65;
  }
  Mesh mesh = std::move(generated).value();
  mesh.normals = computeVertexNormals(mesh);
  const double mesh_mib = vecMiB(mesh.positions) + vecMiB(mesh.normals) + vecMiB(mesh.colors) + vecMiB(mesh.triangles);
  malloc_trim(0);
  const auto before = rssMiB();
  resetPeak();
  HierarchyOptions options;
  if (!keep_mesh)
    options.on_input_released = [&] {
      mesh = Mesh{};
      malloc_trim(0);
    };
  double rss_released = 0;
  const auto wall = std::chrono::steady_clock::now();
  auto dag = buildPatchDag(mesh, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
  if (!dag.isOk()) {
    std::cerr << dag.status().message() << "\n";
    return 1;
  }
  (void)rss_released;
  const auto after = rssMiB();
  double positions = 0, normals = 0, colors = 0, ids = 0, tris = 0, other = 0;
  for (const PatchNode& n : dag->nodes) {
    positions += vecMiB(n.positions);
    normals += vecMiB(n.normals);
    colors += vecMiB(n.colors);
    ids += vecMiB(n.source_vertices);
    tris += vecMiB(n.triangles);
    other += vecMiB(n.patches) + vecMiB(n.children) + vecMiB(n.parents) + sizeof(PatchNode) / 1048576.0;
  }
  const double dag_mib = positions + normals + colors + ids + tris + other;
  std::cout << "| " << triangles << " | " << (keep_mesh ? "kept" : "released") << " | " << seconds << " | " << mesh_mib
            << " | " << dag_mib << " (pos " << positions << ", nrm " << normals << ", rgba " << colors << ", ids "
            << ids << ", tris " << tris << ", other " << other << ") | " << before.first << " | " << after.second
            << " | " << after.second - before.first - (keep_mesh ? 0 : -mesh_mib) - dag_mib << " | " << after.first
            << " |\n";
  return 0;
}

// Folded triangles (surface_checks.h: > 120 degrees from the region normal) of the DAG of `mesh`
// with and without HierarchyOptions::reject_folds, and the build's wall time.
void foldRow(const char* name, const Mesh& mesh, HierarchyOptions options) {
  const auto normals = computeVertexNormals(mesh);
  std::cout << "| " << name << " | " << mesh.triangleCount();
  for (bool reject : {false, true}) {
    options.reject_folds = reject;
    const auto wall = std::chrono::steady_clock::now();
    auto dag = buildPatchDag(mesh, options);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
    if (!dag.isOk()) {
      std::cout << " | " << dag.status().message();
      continue;
    }
    auto flips = testing::countFlips(*dag, normals);
    std::cout << " | " << flips.flipped << " / " << flips.checked << " (" << flips.against << " > 90 deg), "
              << dag->stats.stored_triangles << " stored, " << seconds << " s";
  }
  std::cout << " |\n";
}

int foldsBench(const Mesh& scan) {
  std::cout
      << "| mesh | triangles | folded / checked, without rejection | with rejection (default) |\n|---|---|---|---|\n";
  HierarchyOptions small;
  small.max_cell_triangles = 4000;
  small.root_triangles = 1000;
  foldRow("flat 240x160, 4K cells", testing::makeHeightField(240, 160, 0.0), small);
  foldRow("near-flat (1e-4) 240x160, 4K cells", testing::makeHeightField(240, 160, 1e-4), small);
  foldRow("flat 300x300, default cells", testing::makeHeightField(300, 300, 0.0), {});
  auto grid = generateMesh({"grid", 1000000, 1, {0, 0, 0}});
  if (grid.isOk()) foldRow("grid 1M, default cells", *grid, {});
  foldRow("scan (--mesh), default cells", scan, {});
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 4 && std::strcmp(argv[1], "memory") == 0 && std::strcmp(argv[2], "--triangles") == 0)
    return memoryBench(std::stoull(argv[3]), argc >= 5 && std::strcmp(argv[4], "--keep-mesh") == 0);
  if (argc != 4 || std::strcmp(argv[2], "--mesh") != 0) {
    std::cerr << "usage: hierarchy_bench simplifier|accuracy|cuts --mesh F | memory --triangles N [--keep-mesh]\n";
    return 64;
  }
  auto ingested = ingestMesh(argv[3]);
  if (!ingested.isOk()) {
    std::cerr << ingested.status().message() << "\n";
    return 65;
  }
  const std::string mode = argv[1];
  if (mode == "simplifier") return simplifierBench(ingested->mesh);
  if (mode == "accuracy") return accuracyBench(ingested->mesh);
  if (mode == "cuts") return cutsBench(ingested->mesh);
  if (mode == "folds") return foldsBench(ingested->mesh);
  std::cerr << "unknown mode " << mode << "\n";
  return 64;
}
