// The bake stages, one function per file in this folder (see pipeline.h for the contract and
// stage_table.h for the table that plans and orders them). To add a stage: write
// stages/<stage>.cpp, declare it here, add its row to kStageTable (stage_table.h) and its
// source to bake-worker/CMakeLists.txt (bake-worker/README.md "Adding a stage").
#pragma once

#include "pipeline.h"

namespace patina::bake {

// ingest: reads inputs->mesh into state.mesh (ingestMesh), fills state.ingest_report.
nlohmann::json ingestStage(BakeState& state, const StageContext& context);

// buildHierarchy: state.mesh -> state.dag (buildPatchDag with state.settings.hierarchy).
nlohmann::json buildHierarchy(BakeState& state, const StageContext& context);

// encodePatches: state.dag -> state.chunks + state.index (Draco, one global position grid).
nlohmann::json encodePatches(BakeState& state, const StageContext& context);

// publish: writes state.index + state.chunks + state.reports to inputs->out (patina-model/1),
// under a temporary name, fsynced, then renamed into place.
nlohmann::json publish(BakeState& state, const StageContext& context);

// --- bake stages of the lighting and colour engineers (declared by their owners) ---

// bakeColor (colour): masked weighted blending of the registered photos (inputs->photos_dir +
// cameras) onto every node's vertices -> the `color` attribute (sRGB8 + coverage); without
// photos, the scan's vertex colours or "no data". Scene: color.
nlohmann::json bakeColor(BakeState& state, const StageContext& context);

// bakeAmbientOcclusion (lighting): per-vertex AO / obscurance / bounced irradiance of every
// node's vertices against the full-resolution mesh -> the `ao` attribute. Scene: ambientOcclusion.
nlohmann::json bakeAmbientOcclusion(BakeState& state, const StageContext& context);

// bakeShOcclusion (lighting): per-vertex SH transfer (order 1 or 2, optional bounces) -> the
// `sh` attribute (int16 + scale). Scene: shOcclusion.
nlohmann::json bakeShOcclusion(BakeState& state, const StageContext& context);

// --- sun and sky stages (sun-and-sky engineer) ---

// bakeSunShadows (sun): per-vertex bit masks, bit i = lit by the sun at time step i of the
// scene's day (sun/sun_schedule.h), against the full-resolution mesh -> the `sunmask` attribute
// (uint16 words, protocol/README.md "sunmask"; the step times and sun directions in its index
// entry). Scene: sun.
nlohmann::json bakeSunShadows(BakeState& state, const StageContext& context);

// encodeSky (sky): the analytic sky (Preetham clear sky per time step when the scene has a sun,
// CIE overcast always) as order-2 SH RGB coefficients -> state.index_extensions["sky"].
// Uploaded probes are refused (kUnsupported naming scene.effects.sky.probes). Scene: sky.
nlohmann::json encodeSky(BakeState& state, const StageContext& context);

// --- inspection (issue 15) ---

// bakeDeviation: per-vertex signed distance of every node's vertices to the reference version's
// full-resolution surface (inputs->file("reference")), optionally after ICP registration -> the
// `deviation` attribute (int16 + scale, "no match" beyond maxDistance). Scene: deviation.
nlohmann::json bakeDeviation(BakeState& state, const StageContext& context);

}  // namespace patina::bake
