// bakeShOcclusion: per-vertex SH transfer (visibility x cosine, optionally with interreflection
// bounces) projected on real SH of order 1 (4 coefficients, the thesis's choice) or 2 (9), of
// every node's vertices against the full-resolution mesh; attached as the `sh` attribute
// (int16 with one scale per model, protocol/README.md "sh").
// Based on: thesis 4.5.1 and §5.5.2 (SH vertex response, scattering included); Sloan, Kautz,
// Snyder 2002 (precomputed radiance transfer, diffuse shadowed interreflected transfer).
// Runs only when the scene has `shOcclusion` (planStages).
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include "lighting/attribute_encoding.h"
#include "lighting/block_tracing.h"
#include "lighting/dag_vertices.h"
#include "lighting/occlusion_transfer.h"
#include "lighting/spherical_harmonics.h"
#include "raycast/shared_ray_scene.h"
#include "stages/stages.h"

namespace patina::bake {

nlohmann::json bakeShOcclusion(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.sh_occlusion) {
    throw StageError(protocol::failedPrecondition("the scene has no shOcclusion effect"));
  }
  const protocol::ShOcclusionEffect& effect = *scene_doc.sh_occlusion;
  lighting::TransferOptions options;
  options.rays = effect.rays;
  options.bounces = effect.bounces;
  options.sh_order = effect.order;
  options.threads = state.settings.threads;
  const int components = lighting::shCoefficientCount(effect.order);
  const auto progress = [&](double f) { return context.progressAndContinue(f); };
  const bool blocked = state.settings.lighting_blocks.block_triangles > 0;
  // Single BVH: values per DAG point; blocked: per full-resolution vertex (NaN where unused).
  std::vector<float> values;
  std::uint64_t rays = 0;
  double build_seconds = 0, trace_seconds = 0;
  nlohmann::json block_metrics;
  std::optional<lighting::TracingSetup> tracing;
  const auto t0 = std::chrono::steady_clock::now();
  if (blocked) {
    lighting::BlockTracer tracer(state.dag, state.settings.lighting_blocks, std::nullopt, state.settings.threads);
    values = lighting::blockedTransfer(tracer, options, progress, rays);
    if (values.empty() && tracer.vertexCount() > 0) throw StageError(protocol::failedPrecondition("bake cancelled"));
    build_seconds = tracer.buildSeconds();
    trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - build_seconds;
    block_metrics = tracer.metrics();
  } else {
    tracing = lighting::prepareTracing(state.dag, state.mesh);
    build_seconds = tracing->build_seconds;
    const lighting::DagVertices& points = tracing->points;
    const auto t1 = std::chrono::steady_clock::now();
    values = lighting::computeTransfer(*tracing->scene, state.mesh, {points.positions, points.normals, points.ids},
                                       options, progress);
    trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (values.size() != points.positions.size() * std::size_t(components)) {
      throw StageError(protocol::failedPrecondition("bake cancelled"));
    }
    rays = lighting::tracedRayCount(points.positions.size(), state.mesh.vertexCount(), options);
  }
  // Stored as irradiance transfer t_j = integral V (n.w) Y_j dw = pi x the kernel's normalised
  // values (protocol/README.md "sh"): E = sum_j L_j t_j, and E / pi is in the AO range.
  std::vector<float> stored(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) stored[i] = float(double(values[i]) * std::numbers::pi);
  std::vector<float> finite;  // the blocked values leave NaN at unused vertices
  if (blocked) {
    for (const float v : stored)
      if (!std::isnan(v)) finite.push_back(v);
  }
  const double scale = lighting::shEncodingScale(blocked ? finite : stored);
  std::vector<float>().swap(finite);
  const auto values_of = [&](const PatchNode& node) {
    return blocked ? lighting::nodeValuesById(node, stored, components)
                   : lighting::nodeValues(node, tracing->points, stored, components);
  };
  forEachNode(
      state.dag,
      [&](PatchNode& node) {
        VertexAttribute attribute;
        attribute.name = "sh";
        attribute.type = AttributeType::kInt16;
        attribute.components = components;
        attribute.data = lighting::encodeShInt16(values_of(node), scale);
        attribute.encoding = {{"encoding", "int16-scaled"}, {"scale", scale},
                              {"order", effect.order},      {"basis", "sh-real-orthonormal"},
                              {"transfer", "irradiance"},   {"bounces", effect.bounces}};
        node.attributes.push_back(std::move(attribute));
      },
      state.settings.threads);

  // The unit-sky irradiance over pi, 2 sqrt(pi) t_0 / pi: the quantity the AO stage reports.
  double sum = 0.0;
  std::size_t vertices = 0;
  for (std::size_t i = 0; i < values.size(); i += std::size_t(components)) {
    if (std::isnan(values[i])) continue;
    sum += values[i];
    ++vertices;
  }
  nlohmann::json metrics = {
      {"vertices", vertices},
      {"order", effect.order},
      {"coefficients", components},
      {"raysPerVertex", effect.rays},
      {"bounces", effect.bounces},
      {"scale", scale},
      {"rays", rays},
      {"bvhSeconds", build_seconds},
      {"traceSeconds", trace_seconds},
      {"raysPerSecond", trace_seconds > 0 ? double(rays) / trace_seconds : 0.0},
      {"meanUnitSkyAo", vertices == 0 ? 0.0 : 2.0 * std::sqrt(std::numbers::pi) * sum / double(vertices)},
      {"blocked", blocked}};
  if (blocked) metrics["blocks"] = block_metrics;
  return metrics;
}

}  // namespace patina::bake
