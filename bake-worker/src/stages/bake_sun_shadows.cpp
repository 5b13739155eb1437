// bakeSunShadows: per-vertex sun-shadow bit masks over the scene's day for every node's
// vertices, coarse ones included, traced against the full-resolution mesh; attached as the
// `sunmask` attribute (protocol/README.md "sunmask"), with the step times and sun directions in
// its index entry so a client can light time step i.
// Based on: thesis ch. 5 (§5.4.1 the bit mask, §5.5.1 one shadow ray per vertex and sun
// position); solar position from Meeus 1998 / NOAA (sun/solar_position.h). Runs only when the
// scene has `sun` (planStages).
#include <algorithm>
#include <bit>
#include <chrono>
#include <functional>
#include <optional>
#include <stdexcept>

#include "lighting/block_tracing.h"
#include "lighting/dag_vertices.h"
#include "raycast/shared_ray_scene.h"
#include "stages/stages.h"
#include "sun/sun_schedule.h"
#include "sun/sun_shadows.h"

namespace patina::bake {
namespace {

// Stored as uint16 words, not uint32 (DESIGN.md "Chunks" says uint32): Draco's integer attribute
// coder works on int32 and refuses words >= 2^31 and value ranges >= 2^31 - 1, which a full
// 32-bit mask reaches. A generic attribute carries at most 16 components (encodePatches), i.e.
// 256 steps; longer days continue in "sunmask1", "sunmask2", "sunmask3".
constexpr int kWordsPerAttribute = 16;
constexpr int kBitsPerWord = 16;

}  // namespace

nlohmann::json bakeSunShadows(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.sun) {
    throw StageError(protocol::failedPrecondition("the scene has no sun effect"));
  }
  const protocol::SunEffect& effect = *scene_doc.sun;
  const sun::SunSchedule schedule = sun::sunSchedule(effect);
  std::vector<sun::SunStepDirection> steps;
  int steps_up = 0;
  for (const sun::SunStep& s : schedule.steps) {
    steps.push_back({{float(s.direction[0]), float(s.direction[1]), float(s.direction[2])}, s.up});
    steps_up += s.up;
  }

  const int words32 = sun::sunMaskWords(effect.steps);
  const auto progress = [&](double f) { return context.progressAndContinue(f); };
  const bool blocked = state.settings.lighting_blocks.block_triangles > 0;
  // Single BVH: masks per DAG point; blocked: per full-resolution vertex.
  std::vector<std::uint32_t> masks;
  std::vector<std::uint8_t> shaded;  // blocked: which vertices a block shaded
  std::uint64_t rays = 0;
  std::size_t vertices = 0;
  double build_seconds = 0, trace_seconds = 0;
  nlohmann::json block_metrics;
  std::optional<lighting::TracingSetup> tracing;
  auto countRays = [&](std::span<const Vec3f> normals) {
    for (const Vec3f& n : normals) {
      for (const sun::SunStepDirection& s : steps)
        rays +=
            s.up && double(n[0]) * s.direction[0] + double(n[1]) * s.direction[1] + double(n[2]) * s.direction[2] > 0.0;
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  if (blocked) {
    lighting::BlockTracer tracer(state.dag, state.settings.lighting_blocks, std::nullopt, state.settings.threads);
    masks.assign(tracer.vertexCount() * std::size_t(words32), 0u);
    shaded.assign(tracer.vertexCount(), 0);
    const bool finished = tracer.forEachBlock(
        [&](const RayScene& scene, const lighting::BlockPoints& points,
            const std::function<bool(double)>& block_progress) {
          const std::vector<std::uint32_t> block = sun::computeSunMasks(scene, points.positions, points.normals, steps,
                                                                        state.settings.threads, block_progress);
          if (block.size() != points.positions.size() * std::size_t(words32)) return false;
          for (std::size_t i = 0; i < points.ids.size(); ++i) {
            std::copy_n(block.data() + i * words32, words32, masks.data() + points.ids[i] * words32);
            shaded[points.ids[i]] = 1;
          }
          vertices += points.positions.size();
          countRays(points.normals);
          return true;
        },
        progress);
    if (!finished) throw StageError(protocol::failedPrecondition("bake cancelled"));
    build_seconds = tracer.buildSeconds();
    trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - build_seconds;
    block_metrics = tracer.metrics();
  } else {
    tracing = lighting::prepareTracing(state.dag, state.mesh);
    build_seconds = tracing->build_seconds;
    const lighting::DagVertices& points = tracing->points;
    const auto t1 = std::chrono::steady_clock::now();
    masks = sun::computeSunMasks(*tracing->scene, points.positions, points.normals, steps, state.settings.threads,
                                 progress);
    trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (masks.size() != points.positions.size() * std::size_t(words32)) {
      throw StageError(protocol::failedPrecondition("bake cancelled"));
    }
    vertices = points.positions.size();
    countRays(points.normals);
  }
  // The mask slot of a node's vertex.
  const auto slot = [&](const PatchNode& node, std::size_t i) -> std::size_t {
    const std::uint32_t s = node.source_vertices[i];
    if (!blocked) return tracing->points.point_of_source[s];
    if (s >= shaded.size() || !shaded[s]) {
      throw std::runtime_error("node " + std::to_string(node.id) + ": vertex " + std::to_string(s) +
                               " was not shaded by any block");
    }
    return s;
  };

  const nlohmann::json schedule_json = sun::scheduleToJson(effect, schedule);
  const int words = (effect.steps + kBitsPerWord - 1) / kBitsPerWord;  // uint16 words
  const int pieces = (words + kWordsPerAttribute - 1) / kWordsPerAttribute;
  forEachNode(
      state.dag,
      [&](PatchNode& node) {
        for (int piece = 0; piece < pieces; ++piece) {
          const int first_word = piece * kWordsPerAttribute;
          const int piece_words = std::min(kWordsPerAttribute, words - first_word);
          VertexAttribute attribute;
          attribute.name = piece == 0 ? "sunmask" : "sunmask" + std::to_string(piece);
          attribute.type = AttributeType::kUint16;
          attribute.components = piece_words;
          attribute.data.resize(node.vertexCount() * std::size_t(piece_words) * 2);
          std::uint8_t* out = attribute.data.data();
          for (std::size_t i = 0; i < node.vertexCount(); ++i) {
            const std::size_t p = slot(node, i);
            for (int w = 0; w < piece_words; ++w) {
              // uint16 word k = bits 16k..16k+15 = half (k % 2) of 32-bit word k / 2.
              const int k = first_word + w;
              const std::uint32_t v32 = masks[std::size_t(p) * std::size_t(words32) + std::size_t(k / 2)];
              const std::uint16_t v = std::uint16_t(v32 >> (16 * (k % 2)));
              *out++ = std::uint8_t(v);  // little-endian
              *out++ = std::uint8_t(v >> 8);
            }
          }
          attribute.encoding = {
              {"encoding", "bitmask-uint16"},
              {"steps", effect.steps},
              {"firstStep", first_word * kBitsPerWord},
              {"stepCount", std::min(effect.steps - first_word * kBitsPerWord, piece_words * kBitsPerWord)}};
          if (piece == 0) attribute.encoding["schedule"] = schedule_json;
          node.attributes.push_back(std::move(attribute));
        }
      },
      state.settings.threads);

  std::uint64_t lit = 0;
  for (const std::uint32_t m : masks) lit += std::uint64_t(std::popcount(m));
  const double up_samples = double(vertices) * steps_up;
  nlohmann::json metrics = {{"vertices", vertices},
                            {"steps", effect.steps},
                            {"words", words},  // uint16 per vertex
                            {"attributes", pieces},
                            {"stepsSunUp", steps_up},
                            {"daylightMinutes", {schedule.daylight_begin_minutes, schedule.daylight_end_minutes}},
                            {"polarDay", schedule.polar_day},
                            {"polarNight", schedule.polar_night},
                            {"rays", rays},
                            {"bvhSeconds", build_seconds},
                            {"traceSeconds", trace_seconds},
                            {"raysPerSecond", trace_seconds > 0 ? double(rays) / trace_seconds : 0.0},
                            {"litFraction", up_samples > 0 ? double(lit) / up_samples : 0.0},
                            {"blocked", blocked}};
  if (blocked) metrics["blocks"] = block_metrics;
  return metrics;
}

}  // namespace patina::bake
