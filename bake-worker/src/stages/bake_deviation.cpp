// bakeDeviation: the deviation map (DESIGN.md "Inspection tools", scene effects.deviation). For
// every vertex of every node, coarse ones included, the signed distance to the closest point of
// the reference version's full-resolution surface (its finest cut, decoded from its model file),
// found with Embree point queries (rtcPointQuery with a closest-point callback, in double), signed
// by the reference triangle's normal, capped at maxDistance: beyond it the vertex has "no match".
// With align "icp" the model is first registered to the reference by trimmed point-to-plane ICP
// (Chen & Medioni 1992; trimming after Chetverikov et al. 2002), and the distances are measured
// from the registered positions. Attached as the `deviation` attribute: int16, value = q * scale,
// q in [-32767, 32767] over [-maxDistance, maxDistance], q = -32768 "no match"
// (protocol/README.md "deviation"). Runs only when the scene has `deviation` (planStages).
#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include "lighting/dag_vertices.h"
#include "parallel_for.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/model_index.h"
#include "raycast/embree_scene.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"

namespace patina::bake {
namespace {

using Clock = std::chrono::steady_clock;
using V3 = std::array<double, 3>;

constexpr std::int16_t kNoMatch = -32768;
constexpr double kMaxQuantized = 32767.0;
constexpr int kHistogramBins = 32;
// ICP: samples of the model, the fraction of closest pairs kept, and when to stop.
constexpr std::size_t kIcpMaxSamples = 60000;
constexpr double kIcpTrim = 0.9;
constexpr int kIcpMaxIterations = 100;
constexpr double kIcpStopRadians = 1e-7;
constexpr double kIcpStopTranslation = 1e-7;  // times the reference's bounding-box diagonal
constexpr double kIcpInitialRadius = 0.1;     // times the diagonal: how far the first pairs may be

// A number as messages write it: 1, 0.5, 0.001 (shortest of %g).
std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

double seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 add(const V3& a, const V3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
V3 scale(const V3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 toV3(const Vec3f& v) { return {v[0], v[1], v[2]}; }

// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
// The triangle is not degenerate (loadReference drops those).
V3 closestPointOnTriangle(const V3& p, const V3& a, const V3& b, const V3& c) {
  const V3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const V3 bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return add(a, scale(ab, d1 / (d1 - d3)));
  const V3 cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return add(a, scale(ac, d2 / (d2 - d6)));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    return add(b, scale(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
  }
  const double denom = 1.0 / (va + vb + vc);
  return add(a, add(scale(ab, vb * denom), scale(ac, vc * denom)));
}

// The reference version's finest cut, in the frame of the model being baked (positions relative
// to its origin), without degenerate triangles, with unit triangle normals.
struct ReferenceSurface {
  std::vector<Vec3f> positions;
  std::vector<Triangle> triangles;
  std::vector<V3> normals;  // per triangle, (v1-v0)x(v2-v0) orientation
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  std::uint64_t patches = 0;
  std::string units;
  double diagonal() const { return std::sqrt(dot(sub(hi, lo), sub(hi, lo))); }
};

StageError referenceError(const std::filesystem::path& file, const protocol::Status& status) {
  std::string message = "reference ";
  message.append(file.string()).append(": ").append(status.message());
  return StageError(protocol::Status(status.code(), message));
}

ReferenceSurface loadReference(const std::filesystem::path& file, const Vec3d& model_origin) {
  auto opened = catalog::ModelFile::open(file);
  if (!opened.isOk()) {  // its message names the file
    throw StageError(protocol::Status(opened.status().code(), "reference " + opened.status().message()));
  }
  catalog::ModelFile& model_file = **opened;
  auto parsed = protocol::ModelIndex::parse(model_file.indexJson());
  if (!parsed.isOk()) throw referenceError(file, parsed.status());
  const protocol::ModelIndex& index = *parsed;
  ReferenceSurface surface;
  surface.units = index.units;
  // The reference's positions are relative to its own origin: shift them into the model's frame.
  const V3 shift = {index.origin[0] - model_origin[0], index.origin[1] - model_origin[1],
                    index.origin[2] - model_origin[2]};
  for (const protocol::IndexNode& node : index.nodes) {
    bool finest = false;
    for (const protocol::IndexPatch& patch : node.patches) finest = finest || !patch.child;
    if (!finest) continue;
    auto chunk = model_file.chunk(node.id);
    if (!chunk.isOk()) throw referenceError(file, chunk.status());
    const std::string& bytes = *chunk->bytes;
    for (std::size_t p = 0; p < node.patches.size(); ++p) {
      const protocol::IndexPatch& patch = node.patches[p];
      if (patch.child) continue;  // drawn by a finer node
      const std::string where = "node " + std::to_string(node.id) + " patch " + std::to_string(p);
      if (patch.offset + patch.size > bytes.size()) {
        throw referenceError(file, protocol::invalidArgument(where + ": beyond the chunk"));
      }
      draco::DecoderBuffer buffer;
      buffer.Init(bytes.data() + patch.offset, patch.size);
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      if (!decoded.ok()) {
        throw referenceError(file, protocol::invalidArgument(where + ": " + decoded.status().error_msg_string()));
      }
      const std::unique_ptr<draco::Mesh>& mesh = decoded.value();
      const draco::PointAttribute* position = mesh->GetNamedAttribute(draco::GeometryAttribute::POSITION);
      if (position == nullptr) throw referenceError(file, protocol::invalidArgument(where + ": no positions"));
      const auto base = static_cast<std::uint32_t>(surface.positions.size());
      for (draco::PointIndex i(0); i < mesh->num_points(); ++i) {
        std::array<float, 3> v{};
        position->GetMappedValue(i, v.data());
        surface.positions.push_back({static_cast<float>(v[0] + shift[0]), static_cast<float>(v[1] + shift[1]),
                                     static_cast<float>(v[2] + shift[2])});
      }
      for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f) {
        const auto& face = mesh->face(f);
        const Triangle t{base + face[0].value(), base + face[1].value(), base + face[2].value()};
        const V3 a = toV3(surface.positions[t[0]]), b = toV3(surface.positions[t[1]]),
                 c = toV3(surface.positions[t[2]]);
        const V3 n = cross(sub(b, a), sub(c, a));
        const double length = std::sqrt(dot(n, n));
        if (!(length > 0)) continue;  // degenerate: it has no closest point of its own
        surface.triangles.push_back(t);
        surface.normals.push_back(scale(n, 1.0 / length));
      }
      ++surface.patches;
    }
  }
  if (surface.triangles.empty()) {
    throw referenceError(file, protocol::invalidArgument("its finest cut has no triangles"));
  }
  surface.lo = toV3(surface.positions[0]);
  surface.hi = surface.lo;
  for (const Vec3f& p : surface.positions) {
    for (int k = 0; k < 3; ++k) {
      surface.lo[k] = std::min(surface.lo[k], double(p[k]));
      surface.hi[k] = std::max(surface.hi[k], double(p[k]));
    }
  }
  return surface;
}

// The closest point of a ReferenceSurface to a query point, through one Embree BVH.
struct ClosestHit {
  bool found = false;
  double distance = 0;  // unsigned
  V3 point{0, 0, 0};
  std::uint32_t triangle = 0;
};

class ClosestPointScene {
 public:
  // Point queries need no robust traversal; the BVH shares a padded copy of the positions.
  ClosestPointScene(const ReferenceSurface& surface, int threads)
      : surface_(surface), vertices_(paddedPositions(surface)),
        embree_("bakeDeviation", vertices_, surface.triangles,
                EmbreeSceneOptions{.robust = false, .threads = threads}) {}
  ClosestPointScene(const ClosestPointScene&) = delete;
  ClosestPointScene& operator=(const ClosestPointScene&) = delete;

  // The closest point within `radius` of p (thread-safe).
  ClosestHit closest(const V3& p, double radius) const {
    Query query{&surface_, p, radius * radius, {}};
    RTCPointQuery point;
    point.x = static_cast<float>(p[0]);
    point.y = static_cast<float>(p[1]);
    point.z = static_cast<float>(p[2]);
    point.time = 0.0f;
    // Embree culls boxes in float: widen by an ulp-scale margin; the callback keeps the exact test.
    point.radius = static_cast<float>(radius * (1.0 + 1e-6)) + 1e-30f;
    RTCPointQueryContext context;
    rtcInitPointQueryContext(&context);
    rtcPointQuery(embree_.scene(), &point, &context, &ClosestPointScene::visit, &query);
    if (!query.hit.found) return query.hit;
    query.hit.distance = std::sqrt(query.best2);
    return query.hit;
  }

 private:
  struct Query {
    const ReferenceSurface* surface;
    V3 p;
    double best2;  // squared radius: candidates must be closer
    ClosestHit hit;
  };

  static bool visit(RTCPointQueryFunctionArguments* args) {
    auto* query = static_cast<Query*>(args->userPtr);
    const Triangle& t = query->surface->triangles[args->primID];
    const std::vector<Vec3f>& v = query->surface->positions;
    const V3 c = closestPointOnTriangle(query->p, toV3(v[t[0]]), toV3(v[t[1]]), toV3(v[t[2]]));
    const V3 d = sub(query->p, c);
    const double d2 = dot(d, d);
    if (d2 > query->best2) return false;
    if (query->hit.found && d2 == query->best2 && args->primID > query->hit.triangle) return false;  // ties: lowest id
    query->best2 = d2;
    query->hit.found = true;
    query->hit.point = c;
    query->hit.triangle = args->primID;
    args->query->radius = static_cast<float>(std::sqrt(d2) * (1.0 + 1e-6)) + 1e-30f;
    return true;
  }

  static std::vector<Vec3f> paddedPositions(const ReferenceSurface& surface) {
    std::vector<Vec3f> v = surface.positions;
    padForEmbree(v);
    return v;
  }

  const ReferenceSurface& surface_;
  std::vector<Vec3f> vertices_;  // before embree_: released after it
  EmbreeScene embree_;
};

// A rigid motion x -> rotation x + translation (row-major rotation).
struct Rigid {
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  V3 translation{0, 0, 0};
  V3 apply(const V3& x) const {
    const auto& r = rotation;
    return {r[0] * x[0] + r[1] * x[1] + r[2] * x[2] + translation[0],
            r[3] * x[0] + r[4] * x[1] + r[5] * x[2] + translation[1],
            r[6] * x[0] + r[7] * x[1] + r[8] * x[2] + translation[2]};
  }
  V3 rotate(const V3& x) const { return sub(apply(x), translation); }
  double angleDegrees() const {
    const double c = std::clamp((rotation[0] + rotation[4] + rotation[8] - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c) * 180.0 / std::numbers::pi;
  }
};

// Rotation by the vector w (axis * angle, radians), Rodrigues' formula.
std::array<double, 9> rotationFromVector(const V3& w) {
  const double angle = std::sqrt(dot(w, w));
  if (angle < 1e-300) return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const V3 k = scale(w, 1.0 / angle);
  const double c = std::cos(angle), s = std::sin(angle), v = 1 - c;
  return {c + k[0] * k[0] * v,        k[0] * k[1] * v - k[2] * s, k[0] * k[2] * v + k[1] * s,
          k[1] * k[0] * v + k[2] * s, c + k[1] * k[1] * v,        k[1] * k[2] * v - k[0] * s,
          k[2] * k[0] * v - k[1] * s, k[2] * k[1] * v + k[0] * s, c + k[2] * k[2] * v};
}

// a * b for row-major 3x3 matrices.
std::array<double, 9> multiply(const std::array<double, 9>& a, const std::array<double, 9>& b) {
  std::array<double, 9> out{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) out[i * 3 + j] += a[i * 3 + k] * b[k * 3 + j];
  return out;
}

// Solves the symmetric 6x6 system a x = b by Gaussian elimination with partial pivoting; false
// when a pivot is negligible against the matrix's scale (the pairs do not pin a rigid motion).
bool solve6(std::array<std::array<double, 7>, 6> m, std::array<double, 6>& x) {
  double largest = 0;
  for (const auto& row : m)
    for (int j = 0; j < 6; ++j) largest = std::max(largest, std::fabs(row[j]));
  if (!(largest > 0)) return false;
  for (int col = 0; col < 6; ++col) {
    int pivot = col;
    for (int r = col + 1; r < 6; ++r)
      if (std::fabs(m[r][col]) > std::fabs(m[pivot][col])) pivot = r;
    if (std::fabs(m[pivot][col]) < 1e-12 * largest) return false;
    std::swap(m[col], m[pivot]);
    for (int r = col + 1; r < 6; ++r) {
      const double f = m[r][col] / m[col][col];
      for (int j = col; j < 7; ++j) m[r][j] -= f * m[col][j];
    }
  }
  for (int r = 5; r >= 0; --r) {
    double s = m[r][6];
    for (int j = r + 1; j < 6; ++j) s -= m[r][j] * x[j];
    x[r] = s / m[r][r];
  }
  return true;
}

struct IcpResult {
  Rigid motion;  // model frame -> registered model frame
  int iterations = 0;
  double rms_residual = 0;  // point-to-plane, over the kept pairs of the last iteration
  std::size_t samples = 0, pairs = 0;
};

// Trimmed point-to-plane ICP of `points` (model frame) onto the reference. Throws StageError
// naming why when there is no overlap, the pairs do not pin a motion, it does not converge, or it
// converges far from the reference.
IcpResult registerToReference(const std::vector<Vec3f>& points, const ClosestPointScene& scene,
                              const ReferenceSurface& surface, double max_distance, const StageContext& context,
                              int threads) {
  const auto fail = [](const std::string& why) {
    std::string message = "align icp: ";
    message.append(why);
    return StageError(protocol::failedPrecondition(message));
  };
  IcpResult result;
  const std::size_t stride = std::max<std::size_t>(1, (points.size() + kIcpMaxSamples - 1) / kIcpMaxSamples);
  std::vector<V3> samples;
  for (std::size_t i = 0; i < points.size(); i += stride) samples.push_back(toV3(points[i]));
  result.samples = samples.size();
  const double diagonal = surface.diagonal();
  const double initial_radius = std::max(max_distance, kIcpInitialRadius * diagonal);
  double radius = initial_radius;
  const std::size_t min_pairs = std::max<std::size_t>(12, samples.size() / 100);

  struct Pair {
    double residual = 0;  // signed point-to-plane distance
    double distance = 0;  // point-to-point
    V3 q{0, 0, 0};
    V3 n{0, 0, 0};
    bool found = false;
  };
  std::vector<Pair> pairs(samples.size());
  ParallelOptions options;
  options.threads = threads;
  options.grain = 512;
  options.cancelled = [&] { return context.cancelled(); };
  double last_angle = 0, last_step = 0;
  for (int iteration = 1; iteration <= kIcpMaxIterations; ++iteration) {
    const Rigid motion = result.motion;
    const bool complete = parallelFor(samples.size(), options, [&](const ParallelChunk& chunk) {
      ScopedFlushDenormals ftz;
      for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
        Pair& pair = pairs[i];
        pair.q = motion.apply(samples[i]);
        const ClosestHit hit = scene.closest(pair.q, radius);
        pair.found = hit.found;
        if (!hit.found) continue;
        pair.n = surface.normals[hit.triangle];
        pair.residual = dot(sub(pair.q, hit.point), pair.n);
        pair.distance = hit.distance;
      }
    });
    if (!complete) throw StageError(protocol::failedPrecondition("bake cancelled"));
    std::vector<double> distances;
    for (const Pair& pair : pairs)
      if (pair.found) distances.push_back(pair.distance);
    if (distances.size() < min_pairs) {
      std::string why = "no overlap: ";
      why.append(std::to_string(distances.size()))
          .append(" of ")
          .append(std::to_string(samples.size()))
          .append(" model points lie within ")
          .append(number(radius))
          .append(" of the reference (at least ")
          .append(std::to_string(min_pairs))
          .append(" needed)");
      throw fail(why);
    }
    // Trimming: the kIcpTrim fraction of closest pairs; the rest are treated as outliers.
    const std::size_t keep = std::max(min_pairs, static_cast<std::size_t>(kIcpTrim * double(distances.size())));
    std::nth_element(distances.begin(), distances.begin() + static_cast<std::ptrdiff_t>(keep - 1), distances.end());
    const double cutoff = distances[keep - 1];
    V3 centre{0, 0, 0};
    std::size_t kept = 0;
    for (const Pair& pair : pairs) {
      if (!pair.found || pair.distance > cutoff) continue;
      centre = add(centre, pair.q);
      ++kept;
    }
    centre = scale(centre, 1.0 / double(kept));
    // Linearised about the kept points' centre: residual + (w x (q - c)) . n + dt . n = 0.
    std::array<std::array<double, 7>, 6> normal_equations{};
    double sum2 = 0;
    for (const Pair& pair : pairs) {
      if (!pair.found || pair.distance > cutoff) continue;
      const V3 arm = cross(sub(pair.q, centre), pair.n);
      const std::array<double, 6> j = {arm[0], arm[1], arm[2], pair.n[0], pair.n[1], pair.n[2]};
      for (int r = 0; r < 6; ++r) {
        for (int c = 0; c < 6; ++c) normal_equations[r][c] += j[r] * j[c];
        normal_equations[r][6] -= j[r] * pair.residual;
      }
      sum2 += pair.residual * pair.residual;
    }
    result.rms_residual = std::sqrt(sum2 / double(kept));
    result.pairs = kept;
    result.iterations = iteration;
    std::array<double, 6> x{};
    if (!solve6(normal_equations, x)) {
      throw fail("the overlapping surface does not pin a rigid motion (flat, spherical or symmetric)");
    }
    const std::array<double, 9> step = rotationFromVector({x[0], x[1], x[2]});
    Rigid increment;
    increment.rotation = step;
    increment.translation = add(sub(centre, increment.rotate(centre)), {x[3], x[4], x[5]});
    Rigid next;
    next.rotation = multiply(step, result.motion.rotation);
    next.translation = increment.apply(result.motion.translation);
    result.motion = next;
    last_angle = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    last_step = std::sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
    context.progress(0.5 * double(iteration) / kIcpMaxIterations);
    // The next pairs are searched near the kept ones' spread (never below maxDistance).
    radius = std::clamp(4.0 * cutoff, max_distance, initial_radius);
    if (last_angle < kIcpStopRadians && last_step < kIcpStopTranslation * diagonal) {
      if (result.rms_residual > max_distance) {
        throw fail("converged to an RMS residual of " + number(result.rms_residual) + ", more than maxDistance " +
                   number(max_distance) + ": the model does not match the reference");
      }
      return result;
    }
  }
  throw fail("did not converge in " + std::to_string(kIcpMaxIterations) + " iterations (the last step rotated " +
             number(last_angle * 180.0 / std::numbers::pi) + " degrees and moved " + number(last_step) + ")");
}

// The motion in world coordinates: x_world -> R x_world + t', for a motion of the frame at origin o.
nlohmann::json worldTransformJson(const Rigid& motion, const Vec3d& origin) {
  const V3 o = {origin[0], origin[1], origin[2]};
  const V3 t = add(sub(motion.translation, motion.rotate(o)), o);
  const auto& r = motion.rotation;
  return nlohmann::json::array({r[0], r[1], r[2], t[0], r[3], r[4], r[5], t[1], r[6], r[7], r[8], t[2], 0, 0, 0, 1});
}

}  // namespace

nlohmann::json bakeDeviation(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.deviation) {
    throw StageError(protocol::failedPrecondition("the scene has no deviation effect"));
  }
  const protocol::DeviationEffect& effect = *scene_doc.deviation;
  // The row's input file "reference" (stage_table.h): resolved by the job runner or --reference.
  const std::filesystem::path* reference = state.inputs->file("reference");
  if (reference == nullptr) {
    throw StageError(protocol::failedPrecondition(
        "scene.effects.deviation: no reference file (patina-bake bake --reference F, or the job's inputs.reference)"));
  }
  const std::filesystem::path& reference_file = *reference;
  const auto t0 = Clock::now();
  const ReferenceSurface surface = loadReference(reference_file, state.mesh.origin);
  if (surface.units != scene_doc.units) {
    throw referenceError(reference_file, protocol::failedPrecondition("its units are " + surface.units +
                                                                      ", the scene's are " + scene_doc.units));
  }
  const double load_seconds = seconds(t0);
  const auto t1 = Clock::now();
  const ClosestPointScene scene(surface, state.settings.threads);
  const double bvh_seconds = seconds(t1);
  const lighting::DagVertices points = lighting::collectDagVertices(state.dag, state.mesh);
  const double max_distance = effect.max_distance;

  nlohmann::json icp_report = nullptr;
  Rigid motion;
  if (effect.align == protocol::DeviationAlign::kIcp) {
    const auto t2 = Clock::now();
    const IcpResult icp =
        registerToReference(points.positions, scene, surface, max_distance, context, state.settings.threads);
    motion = icp.motion;
    const nlohmann::json transform = worldTransformJson(icp.motion, state.mesh.origin);
    icp_report = {{"transform", transform},
                  {"rotationDeg", icp.motion.angleDegrees()},
                  {"translation", {transform[3], transform[7], transform[11]}},
                  {"rmsResidual", icp.rms_residual},
                  {"iterations", icp.iterations},
                  {"samples", icp.samples},
                  {"pairs", icp.pairs},
                  {"trim", kIcpTrim},
                  {"seconds", seconds(t2)}};
  }

  // Signed distances per DAG vertex; NaN = no match within maxDistance.
  const auto t3 = Clock::now();
  std::vector<float> values(points.positions.size(), std::numeric_limits<float>::quiet_NaN());
  ParallelOptions options;
  options.threads = state.settings.threads;
  options.grain = 1024;
  options.cancelled = [&] { return context.cancelled(); };
  const double progress_base = effect.align == protocol::DeviationAlign::kIcp ? 0.5 : 0.0;
  options.progress = [&](double f) { return context.progressAndContinue(progress_base + (1 - progress_base) * f); };
  options.progress_every = 16;
  const bool complete = parallelFor(values.size(), options, [&](const ParallelChunk& chunk) {
    ScopedFlushDenormals ftz;
    for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
      const V3 p = motion.apply(toV3(points.positions[i]));
      const ClosestHit hit = scene.closest(p, max_distance);
      if (!hit.found) continue;
      const double side = dot(sub(p, hit.point), surface.normals[hit.triangle]);
      values[i] = static_cast<float>(side < 0 ? -hit.distance : hit.distance);
    }
  });
  if (!complete) throw StageError(protocol::failedPrecondition("bake cancelled"));
  const double query_seconds = seconds(t3);

  std::size_t matched = 0;
  double sum = 0, sum2 = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::vector<std::uint64_t> histogram(kHistogramBins, 0);
  for (const float v : values) {
    if (std::isnan(v)) continue;
    ++matched;
    sum += v;
    sum2 += double(v) * v;
    lo = std::min(lo, double(v));
    hi = std::max(hi, double(v));
    const int bin = static_cast<int>((v + max_distance) / (2 * max_distance) * kHistogramBins);
    ++histogram[static_cast<std::size_t>(std::clamp(bin, 0, kHistogramBins - 1))];
  }
  if (matched == 0) {
    std::string message = "no overlap: none of the ";
    message.append(std::to_string(values.size()))
        .append(" vertices lies within maxDistance ")
        .append(number(max_distance))
        .append(" of the reference ")
        .append(reference_file.filename().string());
    throw StageError(protocol::failedPrecondition(message));
  }

  const double step = max_distance / kMaxQuantized;
  forEachNode(
      state.dag,
      [&](PatchNode& node) {
        const std::vector<float> node_values = lighting::nodeValues(node, points, values, 1);
        VertexAttribute attribute;
        attribute.name = "deviation";
        attribute.type = AttributeType::kInt16;
        attribute.components = 1;
        attribute.data.resize(node_values.size() * sizeof(std::int16_t));
        for (std::size_t i = 0; i < node_values.size(); ++i) {
          const float v = node_values[i];
          const std::int16_t q =
              std::isnan(v) ? kNoMatch : static_cast<std::int16_t>(std::clamp(std::lround(v / step), -32767L, 32767L));
          std::memcpy(attribute.data.data() + i * sizeof q, &q, sizeof q);
        }
        attribute.encoding = {{"encoding", "snorm16"},
                              {"scale", step},
                              {"noMatch", kNoMatch},
                              {"maxDistance", max_distance},
                              {"range", {lo, hi}},
                              {"units", scene_doc.units},
                              {"quantity", "signedDistance"},
                              {"align", protocol::deviationAlignName(effect.align)}};
        node.attributes.push_back(std::move(attribute));
      },
      state.settings.threads);

  const double rms = std::sqrt(sum2 / double(matched));
  return {
      {"vertices", values.size()},
      {"matched", matched},
      {"noMatchFraction", double(values.size() - matched) / double(values.size())},
      {"rms", rms},
      {"mean", sum / double(matched)},
      {"min", lo},
      {"max", hi},
      {"maxDistance", max_distance},
      {"quantizationStep", step},
      {"histogram",
       {{"min", -max_distance}, {"max", max_distance}, {"counts", histogram}, {"noMatch", values.size() - matched}}},
      {"referenceFile", reference_file.filename().string()},
      {"referenceTriangles", surface.triangles.size()},
      {"referencePatches", surface.patches},
      {"loadSeconds", load_seconds},
      {"bvhSeconds", bvh_seconds},
      {"querySeconds", query_seconds},
      {"icp", icp_report}};
}

}  // namespace patina::bake
