// bakeColor: photo colour mapping onto the vertices of every node, coarse ones included,
// attached as the `color` attribute (RGB8 + coverage, protocol/README.md "color").
// Based on: thesis ch. 3 (Callieri 2008), §3.3-3.6: masked weighted blending with a per-image
// quality report. Runs only when the scene has `color` (planStages).
//
// Sources, in order: registered photos (BakeInputs::photos_dir + cameras); without photos, the
// scan's own per-vertex colours when the mesh has them (coverage 255 = "scanner colour"); with
// neither, every vertex is uncovered (coverage 0) — no colour is ever invented.
#include <chrono>

#include "color/camera_files.h"
#include "color/color_mapping.h"
#include "lighting/dag_vertices.h"
#include "raycast/shared_ray_scene.h"
#include "stages/stages.h"

namespace patina::bake {
namespace {

// Coverage value for colours that came with the scan rather than from photos.
constexpr std::uint8_t kScannerCoverage = 255;

void attachColor(PatchDag& dag, const lighting::DagVertices& points, const std::vector<float>& rgbc,
                 const char* source, int threads) {
  forEachNode(
      dag,
      [&](PatchNode& node) {
        const std::vector<float> values = lighting::nodeValues(node, points, rgbc, 4);
        VertexAttribute attribute;
        attribute.name = "color";
        attribute.type = AttributeType::kUint8;
        attribute.components = 4;
        attribute.data.resize(values.size());
        for (std::size_t i = 0; i < values.size(); ++i) {
          attribute.data[i] = static_cast<std::uint8_t>(std::clamp(values[i], 0.0f, 255.0f) + 0.5f);
        }
        attribute.encoding = {{"encoding", "srgb8+coverage"},
                              {"normalized", true},
                              {"source", source},
                              {"coverage", "photos contributing (0 = no data, 255 = scanner colour)"}};
        node.attributes.push_back(std::move(attribute));
      },
      threads);
}

}  // namespace

nlohmann::json bakeColor(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.color) throw StageError(protocol::failedPrecondition("the scene has no color effect"));
  const lighting::DagVertices points = lighting::collectDagVertices(state.dag, state.mesh);
  std::vector<float> rgbc(points.positions.size() * 4, 0.0f);

  const BakeInputs& inputs = *state.inputs;
  if (!inputs.photos_dir || !inputs.cameras) {
    const bool scan = state.mesh.hasColors();
    if (scan) {
      for (std::size_t i = 0; i < points.source.size(); ++i) {
        const Rgba8& c = state.mesh.colors[points.source[i]];
        rgbc[i * 4] = c[0];
        rgbc[i * 4 + 1] = c[1];
        rgbc[i * 4 + 2] = c[2];
        rgbc[i * 4 + 3] = kScannerCoverage;
      }
    }
    attachColor(state.dag, points, rgbc, scan ? "scan" : "none", state.settings.threads);
    return {{"source", scan ? "scan" : "none"},
            {"photos", 0},
            {"points", points.positions.size()},
            {"coveredPoints", scan ? points.positions.size() : 0}};
  }

  auto rig = color::loadCameraRig(*inputs.cameras, *inputs.photos_dir);
  if (!rig.isOk()) throw StageError(rig.status());
  std::vector<color::ColorPhoto> photos;
  for (const protocol::Camera& camera : rig->cameras) {
    // Staff decisions from the quality report travel in the camera file (weight, correction).
    photos.push_back({camera, color::photoPath(*inputs.photos_dir, camera), camera.weight, camera.correction});
  }

  const auto t0 = std::chrono::steady_clock::now();
  const std::shared_ptr<const RayScene> scene = sharedRayScene(state.mesh);
  const double build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  color::ColorMappingOptions options;
  options.masks.masks = scene_doc.color->masks;
  options.threads = state.settings.threads;
  options.on_progress = [&](double f) { context.progress(f); };
  options.cancelled = [&] { return context.cancelled(); };
  auto mapping = color::mapPhotoColors(*scene, state.mesh.origin, points.positions, points.normals, photos, options);
  if (!mapping.isOk()) throw StageError(mapping.status());
  for (std::size_t i = 0; i < points.positions.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      rgbc[i * 4 + static_cast<std::size_t>(c)] = mapping->coverage[i] ? color::linearToSrgb8(mapping->colors[i][c]) : 0.0f;
    }
    rgbc[i * 4 + 3] = std::min<float>(mapping->coverage[i], 254);  // 255 is reserved for scanner colour
  }
  attachColor(state.dag, points, rgbc, "photos", state.settings.threads);

  // Later stages that trace the same scene (pipeline.h order).
  if (!scene_doc.ambient_occlusion && !scene_doc.sh_occlusion && !scene_doc.sun) {
    releaseSharedRayScene(state.mesh);
  }
  nlohmann::json metrics = mapping->toJson();
  metrics["source"] = "photos";
  metrics["photos"] = photos.size();
  metrics["secondsBvh"] = build_seconds;
  nlohmann::json masks = nlohmann::json::array();
  for (protocol::ColorMask m : scene_doc.color->masks) masks.push_back(protocol::colorMaskName(m));
  metrics["masks"] = masks;
  return metrics;
}

}  // namespace patina::bake
