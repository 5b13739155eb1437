// bakeAmbientOcclusion: per-vertex ambient occlusion (or obscurance, or bounced irradiance under
// a unit sky) of every node's vertices, coarse ones included, against the full-resolution mesh;
// attached as the `ao` attribute (protocol/README.md "ao").
// Based on: thesis ch. 4 (4.1 the AO term, 4.4 multiple bounces); Zhukov et al. 1998
// (obscurance). Runs only when the scene has `ambientOcclusion` (planStages).
#include <chrono>

#include "lighting/attribute_encoding.h"
#include "lighting/dag_vertices.h"
#include "lighting/occlusion_transfer.h"
#include "raycast/shared_ray_scene.h"
#include "stages/stages.h"

namespace patina::bake {

nlohmann::json bakeAmbientOcclusion(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.ambient_occlusion) {
    throw StageError(protocol::failedPrecondition("the scene has no ambientOcclusion effect"));
  }
  const protocol::AmbientOcclusionEffect& effect = *scene_doc.ambient_occlusion;
  const lighting::TracingSetup tracing = lighting::prepareTracing(state.dag, state.mesh);
  const RayScene& scene = *tracing.scene;
  const double build_seconds = tracing.build_seconds;
  const lighting::DagVertices& points = tracing.points;
  lighting::TransferOptions options;
  options.rays = effect.rays;
  if (effect.max_distance) options.max_distance = float(*effect.max_distance);
  options.obscurance = effect.obscurance;
  options.bounces = effect.bounces;
  options.threads = state.settings.threads;
  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<float> values =
      lighting::computeAmbientOcclusion(scene, state.mesh, {points.positions, points.normals, points.ids}, options,
                                        [&](double f) { return context.progressAndContinue(f); });
  const double trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  if (values.size() != points.positions.size()) {
    throw StageError(protocol::failedPrecondition("bake cancelled"));
  }

  // 16 bits once the Monte-Carlo error (~k^-0.75, 0.002-0.004 at 1024 rays) nears the 8-bit
  // step (1/255 = 0.0039); 8 bits below that.
  const int bits = effect.rays >= 1024 ? 16 : 8;
  forEachNode(
      state.dag,
      [&](PatchNode& node) {
        VertexAttribute attribute;
        attribute.name = "ao";
        attribute.type = bits == 8 ? AttributeType::kUint8 : AttributeType::kUint16;
        attribute.components = 1;
        attribute.data = lighting::encodeAoUnorm(lighting::nodeValues(node, points, values, 1), bits);
        attribute.encoding = {{"encoding", bits == 8 ? "unorm8" : "unorm16"},
                              {"scale", 1.0 / (bits == 8 ? 255.0 : 65535.0)},
                              {"quantity", effect.obscurance    ? "obscurance"
                                           : effect.bounces > 0 ? "irradiance"
                                                                : "ambientOcclusion"}};
        node.attributes.push_back(std::move(attribute));
      },
      state.settings.threads);

  double sum = 0.0, lo = 1.0, hi = 0.0;
  for (const float v : values) {
    sum += v;
    lo = std::min(lo, double(v));
    hi = std::max(hi, double(v));
  }
  const std::uint64_t rays = lighting::tracedRayCount(points.positions.size(), state.mesh.vertexCount(), options);
  return {{"vertices", points.positions.size()},
          {"raysPerVertex", effect.rays},
          {"bounces", effect.obscurance ? 0 : effect.bounces},
          {"obscurance", effect.obscurance},
          {"bits", bits},
          {"rays", rays},
          {"bvhSeconds", build_seconds},
          {"traceSeconds", trace_seconds},
          {"raysPerSecond", trace_seconds > 0 ? double(rays) / trace_seconds : 0.0},
          {"mean", values.empty() ? 0.0 : sum / double(values.size())},
          {"min", values.empty() ? 0.0 : lo},
          {"max", values.empty() ? 0.0 : hi}};
}

}  // namespace patina::bake
