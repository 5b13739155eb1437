// bakeColor: photo colour mapping onto the vertices of every node, coarse ones included,
// attached as the `color` attribute (RGB8 + coverage, protocol/README.md "color").
// Based on: thesis ch. 3 (Callieri 2008), §3.3-3.6: masked weighted blending with a per-image
// quality report. Runs only when the scene has `color` (planStages).
//
// Sources (scene effects.color.source): "photos" = the registered photos (BakeInputs::photos_dir
// + cameras); "scan" = the scan's own colour (its vertex colours, or its texture turned into
// per-vertex colour at ingest), coverage 255 = "scanner colour", coarse nodes the area-weighted
// mean of what they replace (color/scan_color.h); absent = photos when the model has them, else
// the scan's colour. With neither there is nothing to map: the stage fails naming what is
// missing rather than publishing a model whose every vertex is "no data" (issue 16), and photos
// without their registration (or a registration without photos) fail the same way. No colour is
// ever invented.
// Staff adjustments from the report (scene effects.color.images, by photo file name: weight
// x1/2 or x1/4, exclusion, an accepted correction) are applied here and recorded per image in
// the metrics, so each version's report says what it was baked with.
#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <span>

#include "color/camera_files.h"
#include "color/color_mapping.h"
#include "color/scan_color.h"
#include "lighting/block_tracing.h"
#include "lighting/dag_vertices.h"
#include "patina/protocol/stage_report.h"
#include "raycast/shared_ray_scene.h"
#include "stages/stages.h"

namespace patina::bake {
namespace {

// Coverage value for colours that came with the scan rather than from photos.
constexpr std::uint8_t kScannerCoverage = 255;
// A registration whose photos cover fewer than 1 / kMinCoveredFraction of the vertices fails.
constexpr std::size_t kMinCoveredFraction = 100;

// Attaches `color` (RGB8 + coverage, data_of(node) in node vertex order) to every node.
void attachColorAttribute(PatchDag& dag, const std::function<std::vector<std::uint8_t>(const PatchNode&)>& data_of,
                          const char* source, int threads) {
  forEachNode(
      dag,
      [&](PatchNode& node) {
        VertexAttribute attribute;
        attribute.name = "color";
        attribute.type = AttributeType::kUint8;
        attribute.components = 4;
        attribute.data = data_of(node);
        attribute.encoding = {{"encoding", "srgb8+coverage"},
                              {"normalized", true},
                              {"source", source},
                              {"coverage", "photos contributing (0 = no data, 255 = scanner colour)"}};
        node.attributes.push_back(std::move(attribute));
      },
      threads);
}

// One registered photo with the staff adjustments of the scene applied (thesis §3.6: staff, not
// the bake, decide what happens to a poor photo).
struct RigPhoto {
  color::ColorPhoto photo;
  std::string name;  // the photo's file name in photos_dir: the key of effects.color.images
  bool excluded = false;
  double staff_weight = 1.0;  // effects.color.images[name].weight
};

bool isPhotoFile(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* known : {".jpg", ".jpeg", ".png", ".tif", ".tiff", ".exr"}) {
    if (ext == known) return true;
  }
  return false;
}

// The rig's photos with the scene's adjustments. A weight in the scene multiplies the camera
// file's weight; a correction in the scene replaces the camera file's. Fails (StageError) when
// the scene adjusts a name that is no photo of the rig, or when photos_dir holds a photo that
// no camera registers (it would silently contribute nothing).
std::vector<RigPhoto> adjustPhotos(const protocol::CameraRig& rig, const std::filesystem::path& photos_dir,
                                   const std::filesystem::path& cameras_file,
                                   const std::map<std::string, protocol::ColorImageAdjustment>& images) {
  namespace fs = std::filesystem;
  const std::string cameras_name = cameras_file.filename().string();
  std::vector<RigPhoto> out;
  std::set<std::string> names;
  for (const protocol::Camera& camera : rig.cameras) {
    RigPhoto p;
    p.photo = {camera, color::photoPath(photos_dir, camera), camera.weight, camera.correction};
    p.name = p.photo.file.filename().string();
    names.insert(p.name);
    if (auto it = images.find(p.name); it != images.end()) {
      p.excluded = it->second.excluded;
      p.staff_weight = it->second.weight;
      p.photo.weight_scale *= it->second.weight;
      if (it->second.correction) p.photo.correction = it->second.correction;
    }
    out.push_back(std::move(p));
  }
  for (const auto& [name, adjustment] : images) {
    if (!names.count(name)) {
      std::string message = "scene.effects.color.images[\"";
      message.append(name).append("\"]: ").append(name).append(" is no photo of ").append(cameras_name);
      throw StageError(protocol::invalidArgument(message));
    }
  }
  std::error_code ec;
  std::vector<std::string> unregistered;
  for (const auto& entry : fs::directory_iterator(photos_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name == cameras_name || !isPhotoFile(entry.path()) || names.count(name)) continue;
    unregistered.push_back(name);
  }
  if (!unregistered.empty()) {
    std::sort(unregistered.begin(), unregistered.end());
    std::string list;
    for (const std::string& n : unregistered) list += (list.empty() ? "" : ", ") + n;
    throw StageError(protocol::invalidArgument(cameras_name + ": no camera for photo" +
                                               (unregistered.size() > 1 ? "s " : " ") + list +
                                               " (every photo needs a camera with its file name as image)"));
  }
  return out;
}

// One channel of the colour attribute (sRGB8 or coverage, as a float: a vertex's own, or
// interpolated between vertices) as the byte it stores: rounded to the nearest, clamped to 0..255.
std::uint8_t attributeByte(float v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 255.0f))); }

// The proposal of bakeColor as the colour report carries it (protocol/stage_report.h).
protocol::ProposedCorrection proposedCorrection(const color::ColorCorrection& c) {
  static constexpr std::array<const char*, 3> kStatus = {"proposed", "regularised", "refused"};
  protocol::ProposedCorrection out;
  out.status = kStatus.at(static_cast<std::size_t>(c.kind));
  out.matrix = c.matrix;
  if (!c.reason.empty()) out.reason = c.reason;
  out.details = {
      {"space", "XYZ"},
      {"conditionNumber", std::isfinite(c.condition) ? nlohmann::json(c.condition) : nlohmann::json(nullptr)}};
  if (c.ridge > 0) out.details["ridge"] = c.ridge;
  return out;
}

// The per-image quality report (§3.6), one entry per registered photo in camera order, with what
// staff decided: the weight they set, whether it is excluded, the correction applied.
std::vector<protocol::ColorReportImage> reportImages(
    const std::vector<RigPhoto>& rig_photos, const color::ColorMapping& mapping,
    const std::map<std::string, protocol::ColorImageAdjustment>& images) {
  std::vector<protocol::ColorReportImage> out;
  std::size_t mapped = 0;
  for (const RigPhoto& p : rig_photos) {
    color::ImageQuality quality;
    if (p.excluded) {
      quality.image = p.photo.camera.image;
      quality.weight_scale = 0;
    } else {
      quality = mapping.images.at(mapped++);
    }
    protocol::ColorReportImage entry;
    entry.photo = p.name;
    if (quality.correction) entry.correction = proposedCorrection(*quality.correction);
    quality.correction.reset();
    entry.figures = quality.toJson();
    entry.figures["weight"] = p.staff_weight;
    entry.figures["excluded"] = p.excluded;
    entry.figures["adjusted"] = images.count(p.name) > 0;
    if (p.photo.correction) {
      nlohmann::json m = nlohmann::json::array();
      for (int r = 0; r < 4; ++r) {
        m.push_back({(*p.photo.correction)[r * 4], (*p.photo.correction)[r * 4 + 1], (*p.photo.correction)[r * 4 + 2],
                     (*p.photo.correction)[r * 4 + 3]});
      }
      entry.figures["appliedCorrection"] = m;
    } else {
      entry.figures["appliedCorrection"] = nullptr;
    }
    out.push_back(std::move(entry));
  }
  return out;
}

// The scan's own colour (vertex colours, or the texture ingest turned into them) on every node:
// full resolution on the finest, the area-weighted mean of what they replace on the coarser
// ones (color/scan_color.h levelScanColors); coverage 255 = "scanner colour".
nlohmann::json bakeScanColor(BakeState& state) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::vector<Rgba8>> colors = color::levelScanColors(state.dag, state.settings.threads);
  std::uint64_t points = 0;
  forEachNode(
      state.dag,
      [&](PatchNode& node) {
        const std::vector<Rgba8>& c = colors[node.id];
        VertexAttribute attribute;
        attribute.name = "color";
        attribute.type = AttributeType::kUint8;
        attribute.components = 4;
        attribute.data.resize(c.size() * 4);
        for (std::size_t i = 0; i < c.size(); ++i) {
          for (int k = 0; k < 3; ++k) attribute.data[i * 4 + std::size_t(k)] = c[i][std::size_t(k)];
          attribute.data[i * 4 + 3] = kScannerCoverage;
        }
        attribute.encoding = {{"encoding", "srgb8+coverage"},
                              {"normalized", true},
                              {"source", "scan"},
                              {"coverage", "photos contributing (0 = no data, 255 = scanner colour)"}};
        node.attributes.push_back(std::move(attribute));
      },
      state.settings.threads);
  for (const PatchNode& node : state.dag.nodes) {
    if (node.level == 0) points += node.vertexCount();
  }
  nlohmann::json report = {{"source", "scan"},
                           {"photos", 0},
                           {"points", points},
                           {"coveredPoints", points},
                           {"coarseLevels", "area-weighted mean of what each node replaces"},
                           {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  // The loss of the texture transfer, per texture (ingest measured it: color/scan_color.h).
  if (state.ingest_report.is_object()) {
    const auto colour = state.ingest_report.find("colorSource");
    if (colour != state.ingest_report.end() && colour->is_string()) report["scanColor"] = *colour;
    const auto texture = state.ingest_report.find("texture");
    if (texture != state.ingest_report.end() && texture->is_object()) report["texture"] = *texture;
  }
  return report;
}

}  // namespace

nlohmann::json bakeColor(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.color) throw StageError(protocol::failedPrecondition("the scene has no color effect"));
  const BakeInputs& inputs = *state.inputs;
  const protocol::ColorSource source = scene_doc.color->source;
  if (source != protocol::ColorSource::kScan && inputs.photos_dir && !inputs.cameras) {
    throw StageError(
        protocol::failedPrecondition("effects.color: the model has photos but no camera registration: upload one (PUT "
                                     "/api/models/{id}/cameras, or --cameras) to map them"));
  }
  if (source != protocol::ColorSource::kScan && !inputs.photos_dir && inputs.cameras) {
    throw StageError(protocol::failedPrecondition(
        "effects.color: the model has a camera registration but no photos: upload the photos it names (PUT "
        "/api/models/{id}/photos/{name}, or --photos)"));
  }
  const bool has_photos = inputs.photos_dir.has_value();
  const bool has_scan_color = state.dag.has_colors;
  if (source == protocol::ColorSource::kPhotos && !has_photos) {
    throw StageError(protocol::failedPrecondition(
        "effects.color.source \"photos\": the model has no photos; upload them with their cameras (PUT "
        "/api/models/{id}/photos/{name}), or use source \"scan\"" +
        std::string(has_scan_color ? " (the scan has its own colour)" : "")));
  }
  if (source == protocol::ColorSource::kScan || (source == protocol::ColorSource::kAuto && !has_photos)) {
    if (!has_scan_color) {
      throw StageError(protocol::failedPrecondition(
          std::string(source == protocol::ColorSource::kScan ? "effects.color.source \"scan\"" : "effects.color") +
          ": nothing to map: " + (has_photos ? "" : "the model has no photos and ") +
          "the scan has no colour (no vertex colours, no texture); upload " +
          (has_photos ? "a scan with colour, or use the photos" : "photos with their cameras") +
          ", or bake without the color effect"));
    }
    return bakeScanColor(state);
  }
  auto rig = color::loadCameraRig(*inputs.cameras, *inputs.photos_dir);
  if (!rig.isOk()) throw StageError(rig.status());
  const std::vector<RigPhoto> rig_photos =
      adjustPhotos(*rig, *inputs.photos_dir, *inputs.cameras, scene_doc.color->images);
  std::vector<color::ColorPhoto> photos;
  for (const RigPhoto& p : rig_photos) {
    if (!p.excluded) photos.push_back(p.photo);
  }

  color::ColorMappingOptions options;
  options.masks.masks = scene_doc.color->masks;
  const protocol::ColorEffect& knobs = *scene_doc.color;
  options.estimator = knobs.blend == "mean" ? color::BlendEstimator::kMean : color::BlendEstimator::kRobust;
  options.outlier_delta_e = knobs.outlier_delta_e;
  options.harmonize = knobs.harmonize;
  options.depth_normalization = knobs.depth_normalization == "capped"  ? color::DepthNormalization::kCapped
                                : knobs.depth_normalization == "photo" ? color::DepthNormalization::kPhoto
                                                                       : color::DepthNormalization::kSet;
  options.flag_delta_e = knobs.flag_delta_e;
  options.threads = state.settings.threads;
  // The packed tiles and the maps by blocks spill next to the output, as the hierarchy's do.
  options.temp_dir = spillFolderOf(state);
  options.on_progress = [&](double f) { context.progress(f); };
  options.cancelled = [&] { return context.cancelled(); };

  // Photos that (almost) all miss the model are a registration in another convention far more
  // often than a real campaign (issue 17): fail naming it rather than publish "no data".
  auto checkCoverage = [&](std::size_t covered, std::size_t total) {
    if (!photos.empty() && covered * kMinCoveredFraction < total) {
      throw StageError(protocol::failedPrecondition(
          "effects.color: the " + std::to_string(photos.size()) + " photos see " + std::to_string(covered) + " of " +
          std::to_string(total) +
          " vertices: the cameras probably use another axis convention (Patina's, COLMAP's and OpenCV's: x right, "
          "y down, z forward; an OpenGL / Blender camera looks down -z with y up: flip its y and z axes) or another "
          "unit or origin than the mesh"));
    }
  };
  // sRGB8 + coverage of one point (255 is reserved for scanner colour).
  auto encode = [](const color::Rgb& c, std::uint8_t coverage, float* out) {
    for (int k = 0; k < 3; ++k) out[k] = coverage ? color::linearToSrgb8(c[k]) : 0.0f;
    out[3] = std::min<float>(coverage, 254);
  };

  const bool blocked = state.settings.lighting_blocks.block_triangles > 0;
  double build_seconds = 0;
  nlohmann::json block_metrics;
  protocol::StatusOr<color::ColorMapping> mapping = protocol::internalError("colour mapping did not run");
  if (blocked) {
    // By blocks of the DAG (issue 20 item 3): neither state.mesh nor one BVH of it; the result
    // is kept per full-resolution vertex, 4 B each.
    lighting::BlockTracer tracer(state.dag, state.settings.lighting_blocks, 0.0f, state.settings.threads);
    std::vector<std::array<std::uint8_t, 4>> by_vertex(tracer.vertexCount(), {0, 0, 0, 0});
    mapping = color::mapPhotoColorsByBlocks(tracer, state.dag.origin, photos, options,
                                            [&](const lighting::BlockPoints& points, std::span<const color::Rgb> colors,
                                                std::span<const std::uint8_t> coverage) {
                                              for (std::size_t i = 0; i < points.ids.size(); ++i) {
                                                float v[4];
                                                encode(colors[i], coverage[i], v);
                                                for (int k = 0; k < 4; ++k) {
                                                  by_vertex[points.ids[i]][std::size_t(k)] = attributeByte(v[k]);
                                                }
                                              }
                                            });
    if (!mapping.isOk()) throw StageError(mapping.status());
    checkCoverage(mapping->covered_points, tracer.pointCount());
    build_seconds = tracer.buildSeconds();
    block_metrics = tracer.metrics();
    attachColorAttribute(
        state.dag,
        [&](const PatchNode& node) {
          std::vector<std::uint8_t> data(node.source_vertices.size() * 4);
          for (std::size_t i = 0; i < node.source_vertices.size(); ++i) {
            std::copy_n(by_vertex.at(node.source_vertices[i]).data(), 4, data.data() + i * 4);
          }
          return data;
        },
        "photos", state.settings.threads);
  } else {
    const lighting::DagVertices points = lighting::collectDagVertices(state.dag, state.mesh);
    const auto t0 = std::chrono::steady_clock::now();
    const std::shared_ptr<const RayScene> scene = sharedRayScene(state.mesh);
    build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    mapping = color::mapPhotoColors(*scene, state.mesh.origin, points.positions, points.normals, photos, options);
    if (!mapping.isOk()) throw StageError(mapping.status());
    const std::size_t covered = static_cast<std::size_t>(
        std::count_if(mapping->coverage.begin(), mapping->coverage.end(), [](auto c) { return c > 0; }));
    checkCoverage(covered, points.positions.size());
    std::vector<float> rgbc(points.positions.size() * 4, 0.0f);
    for (std::size_t i = 0; i < points.positions.size(); ++i) {
      encode(mapping->colors[i], mapping->coverage[i], &rgbc[i * 4]);
    }
    attachColorAttribute(
        state.dag,
        [&](const PatchNode& node) {
          const std::vector<float> values = lighting::nodeValues(node, points, rgbc, 4);
          std::vector<std::uint8_t> data(values.size());
          for (std::size_t i = 0; i < values.size(); ++i) {
            data[i] = attributeByte(values[i]);
          }
          return data;
        },
        "photos", state.settings.threads);
  }

  // The colour report (protocol/stage_report.h ColorReport): the server reads it back.
  protocol::ColorReport report;
  report.images = reportImages(rig_photos, *mapping, scene_doc.color->images);
  report.summary = mapping->toJson();
  report.summary.erase("images");
  report.summary["source"] = "photos";
  report.summary["photos"] = photos.size();
  report.summary["excludedPhotos"] = rig_photos.size() - photos.size();
  report.summary["secondsBvh"] = build_seconds;
  report.summary["blocked"] = blocked;
  if (blocked) report.summary["blocks"] = block_metrics;
  nlohmann::json masks = nlohmann::json::array();
  for (protocol::ColorMask m : scene_doc.color->masks) masks.push_back(protocol::colorMaskName(m));
  report.summary["masks"] = masks;
  report.summary["blend"] = knobs.blend;
  report.summary["harmonize"] = knobs.harmonize;
  report.summary["depthNormalization"] = knobs.depth_normalization;
  return report.toJson();
}

}  // namespace patina::bake
