// Sun and sky benchmark (not a test): the whole bakeSunShadows stage on a real DAG of igea for
// several step counts in one run (the machine is shared: compare the ratios), plus encodeSky.
//   build-sun/bench/sun_bench [--steps 92,32] [--reps 3]
// Prints one JSON line per measurement: steps, wall and CPU seconds (best of reps), the stage's
// own metrics (BVH build, trace, rays/s, lit fraction).
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "lighting/occlusion_transfer.h"
#include "pipeline.h"
#include "stages/stages.h"

using namespace patina::bake;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double cpuNow() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}
std::string arg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  return fallback;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> step_counts;
  std::stringstream list(arg(argc, argv, "--steps", "92,32"));
  for (std::string item; std::getline(list, item, ',');) step_counts.push_back(std::stoi(item));
  const int reps = std::stoi(arg(argc, argv, "--reps", "3"));

  auto ingested = ingestMesh(PATINA_SHARED_DATA "/igea.ply");
  if (!ingested.isOk()) {
    std::fprintf(stderr, "ingest: %s\n", ingested.status().toString().c_str());
    return 1;
  }
  BakeInputs inputs;
  BakeState state;
  state.inputs = &inputs;
  state.mesh = std::move(ingested).value().mesh;
  if (state.mesh.normals.size() != state.mesh.positions.size())
    state.mesh.normals = lighting::areaWeightedNormals(state.mesh);
  auto dag = buildPatchDag(state.mesh, {});
  if (!dag.isOk()) {
    std::fprintf(stderr, "buildPatchDag: %s\n", dag.status().message().c_str());
    return 1;
  }
  const PatchDag pristine = std::move(dag).value();
  std::fprintf(stderr, "igea: %zu vertices, %zu triangles, %zu nodes\n", state.mesh.vertexCount(),
               state.mesh.triangleCount(), pristine.nodes.size());
  BakeObserver observer;
  for (const int steps : step_counts) {
    patina::protocol::SunEffect sun;  // the DESIGN.md example site: Athens, 2004-08-01
    sun.latitude = 37.9715;
    sun.longitude = 23.7267;
    sun.date = "2004-08-01";
    sun.time_zone = "+03:00";
    sun.steps = steps;
    inputs.scene.sun = sun;
    inputs.scene.sky = patina::protocol::SkyEffect{};
    double best_wall = 1e9, best_cpu = 1e9, sky_wall = 1e9;
    nlohmann::json metrics;
    for (int rep = 0; rep < reps; ++rep) {
      state.dag = pristine;
      const double c0 = cpuNow(), t0 = now();
      metrics = bakeSunShadows(state, StageContext("bakeSunShadows", observer));
      best_wall = std::min(best_wall, now() - t0);
      best_cpu = std::min(best_cpu, cpuNow() - c0);
      const double t1 = now();
      (void)encodeSky(state, StageContext("encodeSky", observer));
      sky_wall = std::min(sky_wall, now() - t1);
    }
    nlohmann::json row = {{"mesh", "igea"},
                          {"steps", steps},
                          {"wallSeconds", best_wall},
                          {"cpuSeconds", best_cpu},
                          {"encodeSkyWallSeconds", sky_wall},
                          {"stage", metrics}};
    std::printf("%s\n", row.dump().c_str());
    std::fflush(stdout);
  }
  return 0;
}
