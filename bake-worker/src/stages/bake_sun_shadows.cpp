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

  const lighting::TracingSetup tracing = lighting::prepareTracing(state.dag, state.mesh);
  const RayScene& scene = *tracing.scene;
  const double build_seconds = tracing.build_seconds;
  const lighting::DagVertices& points = tracing.points;
  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<std::uint32_t> masks =
      sun::computeSunMasks(scene, points.positions, points.normals, steps, state.settings.threads,
                           [&](double f) { return context.progressAndContinue(f); });
  const double trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const int words32 = sun::sunMaskWords(effect.steps);
  if (masks.size() != points.positions.size() * std::size_t(words32)) {
    throw StageError(protocol::failedPrecondition("bake cancelled"));
  }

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
            const std::uint32_t p = points.point_of_source[node.source_vertices[i]];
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

  std::uint64_t lit = 0, rays = 0;
  for (const std::uint32_t m : masks) lit += std::uint64_t(std::popcount(m));
  for (std::size_t p = 0; p < points.positions.size(); ++p) {
    const Vec3f& n = points.normals[p];
    for (const sun::SunStepDirection& s : steps)
      rays +=
          s.up && double(n[0]) * s.direction[0] + double(n[1]) * s.direction[1] + double(n[2]) * s.direction[2] > 0.0;
  }
  const double up_samples = double(points.positions.size()) * steps_up;
  return {{"vertices", points.positions.size()},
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
          {"litFraction", up_samples > 0 ? double(lit) / up_samples : 0.0}};
}

}  // namespace patina::bake
