// Job inputs: what the server hands a bake worker (DESIGN.md "The walk of one scan", steps 1-2).
// The server keeps a model's uploaded inputs in catalog `models.inputs_json` (every field optional
// but `scene` absent) and, when it queues a bake, writes them plus the model's scene into
// `jobs.inputs_json`; the worker reads that back (bake-worker/src/worker/job_runner.cpp).
//
//   {"mesh":    {"sha256": "<64 hex>", "size": 1234, "filename": "igea.ply"},
//    "photos":  {"IMG_0001.jpg": "<64 hex>", ...},
//    "cameras": {"sha256": "<64 hex>", "filename": "cameras.json"},
//    "probes":  {"0630.exr": {"sha256": "<64 hex>", "time": "06:30"}, ...},
//    "scanFiles": {"spot_texture.png": "<64 hex>", "spot.mtl": "<64 hex>", ...},
//    "scene":   { the canonical scene document (scene.h) },
//    "reference": {"model": 3, "version": 2, "file": "models/3/2.sqlite"}}
//
// `probes` are the model's captured sky probes (PUT /api/models/{id}/probes/{name}), by file
// name, each with the local time of its capture ("HH:MM" on sun.timeZone's clock, [00:00, 24:00],
// no two the same): the server takes the time from the name (skyProbeTime), the worker stages
// the files with a probes.json manifest for encodeSky when the scene's sky.probes is "upload".
//
// `scanFiles` are the scan's other files uploaded by name (PUT /api/models/{id}/scan-files/{name},
// issue 16: its textures and material libraries); the worker stages them beside the mesh, where
// ingest resolves the names the mesh gives. (A ZIP mesh carries its files in itself.)
//
// `reference` is written only into a job whose scene has effects.deviation: the server resolves
// the scene's reference (model, version or the current one) when it queues the bake, checks the
// token may read it, and names the version's patina-model/1 file relative to DATA.
//
// Hashes name files in DATA/uploads/. fromJson is safe for untrusted input: it rejects unknown
// fields and malformed members with messages naming the JSON path
// (`inputs.mesh.sha256: must be a SHA-256 (64 lower-case hex digits), got "abc"`).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/scene.h"
#include "patina/protocol/status.h"

namespace patina::protocol {

// One uploaded file the bake reads.
struct UploadRef {
  std::string sha256;                   // 64 lower-case hex digits: DATA/uploads/<sha256>
  std::optional<std::uint64_t> size;    // bytes (written for the mesh)
  std::optional<std::string> filename;  // the client's file name (may be empty); the worker sanitises it
};

// The published version a deviation map measures against (scene.h DeviationEffect), resolved.
struct ReferenceVersion {
  std::int64_t model = 0;  // >= 1
  int version = 0;         // the version number, >= 1
  std::string file;        // relative to DATA, under "models/<model>/" (no "." or ".." segments)
  friend bool operator==(const ReferenceVersion&, const ReferenceVersion&) = default;
};

// One captured sky probe (an HDR latitude-longitude image, skyprobe/probe_image.h).
struct SkyProbeRef {
  std::string sha256;  // DATA/uploads/<sha256>
  std::string time;    // local "HH:MM" in [00:00, 24:00], sun.timeZone's clock
  friend bool operator==(const SkyProbeRef&, const SkyProbeRef&) = default;
};

// A probe's file name: a safe name (hotspot.h isSafeName) ending in .exr or .hdr (either case).
bool isSkyProbeName(std::string_view name);

// The local time a probe's name says (the API's rule, protocol/README.md "Sky probes"): "HHMM.exr",
// "HH-MM.exr", "HHMM.hdr" or "HH-MM.hdr" (extension in either case), HH:MM in [00:00, 24:00]:
// "0630.exr" -> "06:30", "18-05.HDR" -> "18:05". Otherwise invalidArgument `probe name: must be
// HHMM.exr, HH-MM.exr, HHMM.hdr or HH-MM.hdr (...), got "sky.exr"`.
StatusOr<std::string> skyProbeTime(std::string_view name);

// The manifest of a bake's probes folder, probes.json: the worker writes it from the job's
// probes, `patina-bake bake --probes DIR` takes it as given, encodeSky reads it:
//   {"probes": [{"file": "0630.exr", "time": "06:30"}, ...]}
// At least one probe; each file a safe name (hotspot.h isSafeName) in the folder, each time a local
// "HH:MM" in [00:00, 24:00], no two the same. parse() gives them sorted by time and names the path
// of a bad entry ("<path>: probes[1].time: ...").
struct SkyProbeManifest {
  struct Entry {
    std::string file;
    std::string time;  // "HH:MM"
    int minutes = 0;   // the same time in minutes after local midnight
    friend bool operator==(const Entry&, const Entry&) = default;
  };
  std::vector<Entry> probes;

  nlohmann::json toJson() const;
  static StatusOr<SkyProbeManifest> parse(std::string_view text, const std::string& path);
};

struct JobInputs {
  std::optional<UploadRef> mesh;
  std::map<std::string, std::string> photos;  // photo name -> sha256
  std::optional<UploadRef> cameras;
  std::map<std::string, SkyProbeRef> probes;      // probe file name -> probe
  std::map<std::string, std::string> scan_files;  // file name -> sha256 (scanFiles)
  std::optional<Scene> scene;                     // present in a job's inputs, absent in a model's
  std::optional<ReferenceVersion> reference;      // a job whose scene has effects.deviation

  // The named version files the job's stages read (the bake worker's BakeInputs::files, by the
  // names its stage table declares): "reference" -> reference->file. Paths are relative to DATA.
  std::map<std::string, std::string> files() const;

  // Keys sorted, `scene` as sceneToJson writes it; absent members are omitted.
  nlohmann::json toJson() const;
  std::string toJsonText() const;
  // `path` names the document in messages ("inputs").
  static StatusOr<JobInputs> fromJson(const nlohmann::json& document, const std::string& path = "inputs");
  // Text form: "inputs: not valid JSON" when it does not parse.
  static StatusOr<JobInputs> parse(std::string_view text, const std::string& path = "inputs");
};

}  // namespace patina::protocol
