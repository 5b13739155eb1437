// runBake(): the bake as a recipe, a flat list of named stages over one BakeState (after
// gltfpack's process()). The table below is the only place that knows which stages exist.
#include "pipeline.h"

#include <chrono>
#include <exception>

#include "stages/stages.h"

namespace patina::bake {
namespace {

struct StageEntry {
  std::string_view name;
  StageFunction run;
};

// Every stage built into patina-bake, in run order.
constexpr StageEntry kStageTable[] = {
    {"ingest", ingestStage},
    {"buildHierarchy", buildHierarchy},
    {"bakeColor", bakeColor},
    {"bakeAmbientOcclusion", bakeAmbientOcclusion},
    {"bakeShOcclusion", bakeShOcclusion},
    {"bakeSunShadows", bakeSunShadows},
    {"encodeSky", encodeSky},
    {"encodePatches", encodePatches},
    {"publish", publish},
};

StageFunction findStage(std::string_view name) {
  for (const StageEntry& e : kStageTable)
    if (e.name == name) return e.run;
  return nullptr;
}

}  // namespace

std::vector<std::string> planStages(const protocol::Scene& scene) {
  std::vector<std::string> stages = {"ingest", "buildHierarchy"};
  if (scene.color) stages.push_back("bakeColor");
  if (scene.ambient_occlusion) stages.push_back("bakeAmbientOcclusion");
  if (scene.sh_occlusion) stages.push_back("bakeShOcclusion");
  if (scene.sun) stages.push_back("bakeSunShadows");
  if (scene.sky) stages.push_back("encodeSky");
  stages.push_back("encodePatches");
  stages.push_back("publish");
  return stages;
}

protocol::StatusOr<std::vector<StageReport>> runBake(const BakeInputs& inputs, const BakeObserver& observer) {
  return runBake(inputs, observer, BakeSettings{});
}

protocol::StatusOr<std::vector<StageReport>> runBake(const BakeInputs& inputs, const BakeObserver& observer,
                                                     const BakeSettings& settings) {
  const std::vector<std::string> plan = planStages(inputs.scene);
  // Fail before any work when a planned stage is not built in.
  for (const std::string& name : plan)
    if (!findStage(name)) return protocol::unsupported(name + ": stage is not built into this patina-bake");

  BakeState state;
  state.inputs = &inputs;
  state.settings = settings;
  auto cancelled = [&] { return observer.cancelled && observer.cancelled(); };
  for (const std::string& name : plan) {
    if (cancelled()) return protocol::failedPrecondition("bake cancelled");
    StageContext context(name, observer);
    context.progress(0.0);
    const auto start = std::chrono::steady_clock::now();
    StageReport report;
    report.name = name;
    try {
      report.metrics = findStage(name)(state, context);
    } catch (const StageError& e) {
      if (cancelled()) return protocol::failedPrecondition("bake cancelled");
      return protocol::Status(e.status().code(), name + ": " + e.status().message());
    } catch (const std::exception& e) {
      if (cancelled()) return protocol::failedPrecondition("bake cancelled");
      return protocol::internalError(name + ": " + e.what());
    }
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    context.progress(1.0);
    state.reports.push_back(std::move(report));
  }
  return std::move(state.reports);
}

}  // namespace patina::bake
