// The scene document (DESIGN.md "Scene", a contract): what an object is and which effects it
// needs. "Simulate only the effects a scene calls for": an effect that is absent here is not
// baked, not stored, not sent and not shaded. parseScene() is safe for untrusted input.
// The JSON format, its validation rules and the versioning promise are in protocol/README.md.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

// The only scene document version this build reads and writes.
inline constexpr int kSceneVersion = 1;
// Documents longer than this are refused (kResourceExhausted) before parsing.
inline constexpr std::size_t kMaxSceneBytes = 64 * 1024;

enum class SceneKind { kObject, kSite, kPrint };

// Per-image weight masks of the colour bake (thesis §3.4), combined by product.
enum class ColorMask { kAngle, kDepth, kBorder, kStencil, kFocus };

// Staff decisions about one photo, taken from the colour quality report (thesis §3.6): scale its
// weights, leave it out, or apply a colour correction to its pixels before blending. Because the
// scene is what a version was baked with, every version records the adjustments it used.
struct ColorImageAdjustment {
  double weight = 1.0;    // 1, 0.5 or 0.25 (x1/2, x1/4 from the report)
  bool excluded = false;  // the photo contributes to no vertex
  // A 4x4 affine matrix in CIE XYZ, row-major, last row 0 0 0 1 (the report's proposal).
  std::optional<std::array<double, 16>> correction;
  bool isDefault() const { return weight == 1.0 && !excluded && !correction; }
  friend bool operator==(const ColorImageAdjustment&, const ColorImageAdjustment&) = default;
};

// Limits of `effects.color.images` (protocol/README.md).
inline constexpr std::size_t kMaxColorImages = 1024;
inline constexpr double kMaxCorrectionMagnitude = 1000.0;  // |entry| of a correction matrix

// A photo name: 1 to 100 of letters, digits, '.', '-', '_', not starting with '.' (the rule of
// PUT /api/models/{id}/photos/{name}).
bool isPhotoName(std::string_view name);

// Where bakeColor takes colour from (issue 16): absent (kAuto) = the photos when the model has
// them, else the scan's own colour (vertex colours, or its texture turned into per-vertex
// colour at ingest) when it has any; "photos" / "scan" insist, and the stage fails naming what
// is missing rather than falling back.
enum class ColorSource { kAuto, kPhotos, kScan };
const char* colorSourceName(ColorSource source);  // "auto", "photos", "scan"

struct ColorEffect {
  ColorSource source = ColorSource::kAuto;  // absent stays absent in the canonical JSON
  // Kept in enum order without duplicates (the canonical form); empty = plain average.
  std::vector<ColorMask> masks{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder};
  // By photo name; never holds an all-default entry (parsing drops them, the canonical JSON
  // omits them and every default member), so undoing an adjustment restores the same JSON.
  std::map<std::string, ColorImageAdjustment> images;
  // Accuracy knobs of issue 17 (protocol/README.md; absent from the canonical JSON at their
  // defaults). blend: "robust" (Tukey IRLS against the consensus) or "mean" (the thesis's
  // weighted mean); outlierDeltaE: the robust blend's smallest rejection scale (ΔE*ab);
  // harmonize: one gain per photo and channel solved jointly before blending;
  // depthNormalization: "set" (the thesis), "photo" or "capped" (the depth mask's reference depth);
  // flagDeltaE: the report flags a photo whose coherence after harmonisation exceeds it.
  std::string blend = "robust";
  double outlier_delta_e = 10.0;
  bool harmonize = true;
  std::string depth_normalization = "set";
  double flag_delta_e = 10.0;
  friend bool operator==(const ColorEffect&, const ColorEffect&) = default;
};

struct AmbientOcclusionEffect {
  int rays = 128;                      // rays per vertex, 1..4096
  std::optional<double> max_distance;  // model units, > 0; absent = unbounded
  bool obscurance = false;             // distance-weighted obscurance instead of AO
  int bounces = 0;                     // diffuse interreflection bounces, 0..3
  friend bool operator==(const AmbientOcclusionEffect&, const AmbientOcclusionEffect&) = default;
};

// Rays per vertex when a scene gives none, from the error-versus-time curves in
// docs/benchmarks.md ("Lighting"): beyond 64 rays order 1's SH truncation error dwarfs its
// Monte-Carlo error; order 2 needs 128 for its Monte-Carlo error to stay below its truncation.
constexpr int defaultShRays(int order) { return order >= 2 ? 128 : 64; }

struct ShOcclusionEffect {
  int order = 1;                // 1 (4 coefficients) or 2 (9)
  int rays = defaultShRays(1);  // 1..4096; default by order (defaultShRays)
  int bounces = 0;              // 0..3
  friend bool operator==(const ShOcclusionEffect&, const ShOcclusionEffect&) = default;
};

struct SunEffect {
  double latitude = 0;               // degrees, [-90, 90]
  double longitude = 0;              // degrees, [-180, 180]
  std::string date = "2000-03-20";   // "YYYY-MM-DD", a real Gregorian date
  std::string time_zone = "+00:00";  // "+HH:MM" / "-HH:MM", in [-12:00, +14:00]
  int steps = 92;                    // time steps over the day, 1..1024
  double north_azimuth_deg = 0;      // [0, 360)
  // The part of the day the steps sample, local "HH:MM" in [00:00, 24:00], start before end;
  // both or neither. Absent: sunrise to sunset (polar day / night: the whole day). Absent stays
  // absent in the canonical JSON, so scenes written before these fields keep their form.
  std::optional<std::string> start_time;
  std::optional<std::string> end_time;
  friend bool operator==(const SunEffect&, const SunEffect&) = default;
};

struct SkyEffect {
  std::string probes;              // "upload" or "" (none)
  std::string model = "analytic";  // fallback model ("analytic")
  double turbidity = 3;            // [1, 10]
  // kcd/m^2 of radiance per unit of an uploaded probe's pixel values (so that irradiances from
  // the probe's SH are in klx, the unit of the analytic sky), (0, 1e6]; absent means 1 and stays
  // absent in the canonical JSON, so scenes written before it keep their form.
  std::optional<double> probe_scale;
  friend bool operator==(const SkyEffect&, const SkyEffect&) = default;
};

// The deviation map (DESIGN.md "Inspection tools"): per-vertex signed distance to another
// published model's full-resolution surface. The reference names a catalog model and, optionally,
// one of its version numbers; the server resolves an absent version to the model's current one
// when it queues the bake, and writes it into the job's scene, so a job's scene always names one.
enum class DeviationAlign { kNone, kIcp };
inline constexpr std::int64_t kMaxDeviationModelId = (std::int64_t{1} << 53) - 1;  // exact in JSON
struct DeviationEffect {
  std::int64_t reference_model = 0;      // a catalog model id, in [1, kMaxDeviationModelId]
  std::optional<int> reference_version;  // its version number, >= 1; absent: the current one
  double max_distance = 0;               // model units, > 0: beyond it a vertex has "no match"
  DeviationAlign align = DeviationAlign::kNone;
  friend bool operator==(const DeviationEffect&, const DeviationEffect&) = default;
};

struct Scene {
  int version = kSceneVersion;
  SceneKind kind = SceneKind::kObject;
  std::string units = "mm";  // "mm", "cm", "m", "km", "in", "ft"
  std::optional<ColorEffect> color;
  std::optional<AmbientOcclusionEffect> ambient_occlusion;
  std::optional<ShOcclusionEffect> sh_occlusion;
  std::optional<SunEffect> sun;
  std::optional<SkyEffect> sky;
  std::optional<DeviationEffect> deviation;  // never in a preset
  // The model's up direction in its own frame (issue 15 item 7): "+x" ... "-z" or a non-zero
  // vector, kept as given (the viewer normalises it). Absent: the input format's convention
  // (defaultUpForFormat), which encodePatches writes into the index as "up".
  std::optional<std::array<double, 3>> up;
  friend bool operator==(const Scene&, const Scene&) = default;
};

// The up direction an input format implies when the scene names none: +z for STL (CAD and 3D
// printing are z-up), +y for everything else (OBJ and glTF by their specifications; PLY by the
// scans it carries: the Stanford and Cyberware scans, igea and the bunny among them, are y-up).
// `format` is IngestReport::format ("ply-binary-little-endian", "obj", "stl-binary", ...).
std::array<double, 3> defaultUpForFormat(std::string_view format);

// Parses and validates a scene document. When `effects` is absent the kind preset applies
// (object: color + ambientOcclusion; site: sun + sky + shOcclusion; print: ambientOcclusion only);
// an `effects` object that is present is taken as the complete list, and a field an effect
// omits takes its default above. Unknown fields and effects are errors, never ignored.
// Errors are kInvalidArgument (kUnsupported for another version, kResourceExhausted for a
// document over kMaxSceneBytes) and name the field by JSON path, e.g.
//   "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got 0".
// Safe for untrusted input.
StatusOr<Scene> parseScene(std::string_view json_text);
StatusOr<Scene> sceneFromJson(const nlohmann::json& document);

// The canonical JSON form (every default written out, masks in enum order), stable for
// hashing and diffing: sceneFromJson(sceneToJson(s)) == s for every valid s.
nlohmann::json sceneToJson(const Scene& scene);

// One entry of `effects.color.images` as the canonical JSON writes it (default members omitted:
// {} for an all-default entry), and the whole map.
nlohmann::json colorImageAdjustmentToJson(const ColorImageAdjustment& adjustment);
nlohmann::json colorImagesToJson(const std::map<std::string, ColorImageAdjustment>& images);
// One entry read as sceneFromJson reads it, messages naming
// `scene.effects.color.images["<photo>"].<member>`.
StatusOr<ColorImageAdjustment> colorImageAdjustmentFromJson(const nlohmann::json& entry, const std::string& photo);

// The preset for a kind, as used when a document has no `effects`.
Scene scenePreset(SceneKind kind);

const char* sceneKindName(SceneKind kind);
const char* colorMaskName(ColorMask mask);
const char* deviationAlignName(DeviationAlign align);

// Helpers for the sun bake, over strings already validated by parseScene (nullopt otherwise).
struct CalendarDate {
  int year = 0;
  int month = 0;  // 1..12
  int day = 0;    // 1..31
  friend bool operator==(const CalendarDate&, const CalendarDate&) = default;
};
std::optional<CalendarDate> parseCalendarDate(std::string_view text);  // "YYYY-MM-DD"
std::optional<int> parseUtcOffsetMinutes(std::string_view text);       // "+03:00" -> 180
std::optional<int> parseLocalTimeMinutes(std::string_view text);       // "06:30" -> 390, "24:00" -> 1440

}  // namespace patina::protocol
