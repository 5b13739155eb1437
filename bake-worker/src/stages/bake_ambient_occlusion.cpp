// bakeAmbientOcclusion: per-vertex ambient occlusion (or obscurance, or bounced irradiance under
// a unit sky) of every node's vertices, coarse ones included, against the full-resolution mesh;
// attached as the `ao` attribute (protocol/README.md "ao").
// Based on: thesis ch. 4 (4.1 the AO term, 4.4 multiple bounces); Zhukov et al. 1998
// (obscurance). Runs only when the scene has `ambientOcclusion` (planStages).
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>

#include "lighting/attribute_encoding.h"
#include "lighting/block_tracing.h"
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
  lighting::TransferOptions options;
  options.rays = effect.rays;
  if (effect.max_distance) options.max_distance = float(*effect.max_distance);
  options.obscurance = effect.obscurance;
  options.bounces = effect.bounces;
  options.threads = state.settings.threads;
  const auto progress = [&](double f) { return context.progressAndContinue(f); };
  const bool blocked = state.settings.lighting_blocks.block_triangles > 0;
  // Single BVH: values per DAG point; blocked: per full-resolution vertex (NaN where unused).
  std::vector<float> values;
  std::uint64_t rays = 0;
  std::size_t vertices = 0;
  double build_seconds = 0, trace_seconds = 0;
  nlohmann::json block_metrics;
  std::function<std::vector<float>(const PatchNode&)> values_of;
  std::optional<lighting::TracingSetup> tracing;
  const auto t0 = std::chrono::steady_clock::now();
  if (blocked) {
    lighting::BlockTracer tracer(state.dag, state.settings.lighting_blocks, options.max_distance,
                                 state.settings.threads);
    values = lighting::blockedTransfer(tracer, options, progress, rays);
    if (values.empty() && tracer.vertexCount() > 0) throw StageError(protocol::failedPrecondition("bake cancelled"));
    build_seconds = tracer.buildSeconds();
    trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - build_seconds;
    block_metrics = tracer.metrics();
    values_of = [&](const PatchNode& node) { return lighting::nodeValuesById(node, values, 1); };
  } else {
    tracing = lighting::prepareTracing(state.dag, state.mesh);
    build_seconds = tracing->build_seconds;
    const lighting::DagVertices& points = tracing->points;
    const auto t1 = std::chrono::steady_clock::now();
    values = lighting::computeAmbientOcclusion(*tracing->scene, state.mesh,
                                               {points.positions, points.normals, points.ids}, options, progress);
    trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (values.size() != points.positions.size()) {
      throw StageError(protocol::failedPrecondition("bake cancelled"));
    }
    rays = lighting::tracedRayCount(points.positions.size(), state.mesh.vertexCount(), options);
    values_of = [&](const PatchNode& node) { return lighting::nodeValues(node, tracing->points, values, 1); };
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
        attribute.data = lighting::encodeAoUnorm(values_of(node), bits);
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
    if (std::isnan(v)) continue;
    ++vertices;
    sum += v;
    lo = std::min(lo, double(v));
    hi = std::max(hi, double(v));
  }
  nlohmann::json metrics = {{"vertices", vertices},
                            {"raysPerVertex", effect.rays},
                            {"bounces", effect.obscurance ? 0 : effect.bounces},
                            {"obscurance", effect.obscurance},
                            {"bits", bits},
                            {"rays", rays},
                            {"bvhSeconds", build_seconds},
                            {"traceSeconds", trace_seconds},
                            {"raysPerSecond", trace_seconds > 0 ? double(rays) / trace_seconds : 0.0},
                            {"mean", vertices == 0 ? 0.0 : sum / double(vertices)},
                            {"min", vertices == 0 ? 0.0 : lo},
                            {"max", vertices == 0 ? 0.0 : hi},
                            {"blocked", blocked}};
  if (blocked) metrics["blocks"] = block_metrics;
  return metrics;
}

}  // namespace patina::bake
