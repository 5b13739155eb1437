// Sun and sky benchmark (not a test): the whole bakeSunShadows stage on a real DAG of igea for
// several step counts in one run (the machine is shared: compare the ratios), plus encodeSky,
// and what the time resolution costs in accuracy: the shadows at the midpoints between
// consecutive steps, traced exactly, against what the two neighbouring steps give there.
//   build-sun/bench/sun_bench [--steps 23,46,92,184] [--reps 3]
// Prints one JSON line per measurement: steps, wall and CPU seconds (best of reps), the stage's
// own metrics (BVH build, trace, rays/s, lit fraction) and `midpoints`: over every (vertex,
// midpoint) pair where the sun is up and the normal faces it, the share whose exact visibility
// differs from the nearest step's (the client shows the step), and the mean |exact - average of
// the two neighbours| (a client blending the two steps' masks).

#include <chrono>
#include <cmath>
#include <cstdint>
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
#include "process_cpu.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"
#include "sun/solar_position.h"
#include "sun/sun_schedule.h"
#include "sun/sun_shadows.h"

using namespace patina::bake;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
std::string arg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  return fallback;
}

bool bit(const std::vector<std::uint32_t>& masks, int words, std::size_t point, std::size_t step) {
  return (masks[point * std::size_t(words) + step / 32] >> (step % 32)) & 1u;
}

// The exact visibility at the midpoint (in time) of every pair of consecutive steps against the
// nearest step's and the two neighbours' average, over the full-resolution mesh's vertices.
nlohmann::json midpointError(const RayScene& scene, const Mesh& mesh, const patina::protocol::SunEffect& effect) {
  const sun::SunSchedule schedule = sun::sunSchedule(effect);
  std::vector<sun::SunStepDirection> steps, mids;
  for (const sun::SunStep& s : schedule.steps)
    steps.push_back({Vec3f{float(s.direction[0]), float(s.direction[1]), float(s.direction[2])}, s.up});
  for (std::size_t i = 0; i + 1 < schedule.steps.size(); ++i) {
    const double jd = 0.5 * (schedule.steps[i].julian_day + schedule.steps[i + 1].julian_day);
    const sun::SolarPosition p = sun::solarPosition(jd, effect.latitude, effect.longitude);
    const auto d = sun::sunDirectionInModel(p.elevation_deg, p.azimuth_deg, effect.north_azimuth_deg);
    mids.push_back({Vec3f{float(d[0]), float(d[1]), float(d[2])}, p.elevation_deg > 0});
  }
  const auto at_steps = sun::computeSunMasks(scene, mesh.positions, mesh.normals, steps);
  const double t0 = now();
  const auto at_mids = sun::computeSunMasks(scene, mesh.positions, mesh.normals, mids);
  const double mid_seconds = now() - t0;
  const int w_steps = sun::sunMaskWords(int(steps.size())), w_mids = sun::sunMaskWords(int(mids.size()));
  std::uint64_t pairs = 0, nearest_wrong = 0;
  double blend_error = 0;
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vec3f& n = mesh.normals[v];
    for (std::size_t m = 0; m < mids.size(); ++m) {
      const Vec3f& s = mids[m].direction;
      if (!mids[m].up || n[0] * s[0] + n[1] * s[1] + n[2] * s[2] <= 0) continue;
      ++pairs;
      const bool exact = bit(at_mids, w_mids, v, m);
      const bool a = bit(at_steps, w_steps, v, m), b = bit(at_steps, w_steps, v, m + 1);
      // the nearest step: equidistant in time, so either; take the earlier (what a slider shows
      // until the later step is reached)
      if (a != exact) ++nearest_wrong;
      blend_error += std::abs((double(a) + double(b)) / 2.0 - double(exact));
    }
  }
  const double minutes_between = (schedule.daylight_end_minutes - schedule.daylight_begin_minutes) / effect.steps;
  return {{"minutesBetweenSteps", minutes_between},
          {"pairs", pairs},
          {"nearestStepWrongFraction", pairs ? double(nearest_wrong) / double(pairs) : 0.0},
          {"blendMeanAbsError", pairs ? blend_error / double(pairs) : 0.0},
          {"midpointTraceSeconds", mid_seconds}};
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> step_counts;
  std::stringstream list(arg(argc, argv, "--steps", "23,46,92,184"));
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
  const RayScene full_scene(state.mesh);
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
      const double c0 = processCpuSeconds(), t0 = now();
      metrics = bakeSunShadows(state, StageContext("bakeSunShadows", observer));
      best_wall = std::min(best_wall, now() - t0);
      best_cpu = std::min(best_cpu, processCpuSeconds() - c0);
      const double t1 = now();
      (void)encodeSky(state, StageContext("encodeSky", observer));
      sky_wall = std::min(sky_wall, now() - t1);
    }
    nlohmann::json row = {{"mesh", "igea"},
                          {"steps", steps},
                          {"wallSeconds", best_wall},
                          {"cpuSeconds", best_cpu},
                          {"encodeSkyWallSeconds", sky_wall},
                          {"stage", metrics},
                          {"midpoints", midpointError(full_scene, state.mesh, sun)}};
    std::printf("%s\n", row.dump().c_str());
    std::fflush(stdout);
  }
  return 0;
}
