// The published model file: its format names, the patina-model/1 SQLite schema and the
// patina-model/2 file names. The bake worker writes both (bake-worker/src/hierarchy/model_writer.cpp),
// the catalog reads both (catalog/src/model_file.cpp), and test fixtures that build one by hand use
// these same names rather than a copy.
//
// patina-model/1 (DATA/models/<model>/<version>.sqlite): one SQLite file, chunks as blobs.
// patina-model/2 (DATA/models/<model>/<version>/): a folder a static server (nginx, a CDN) can
// serve unchanged: `index.json` (the model index, model_index.h, with "format": "patina-model/2",
// "pack": "chunks.pack" and each node's "offset" into the pack; its "scene" member is the
// canonical scene) and `chunks.pack` (every node's chunk, byte-identical to its /1 blob, back to
// back at those offsets). A client reads node i as `Range: bytes=offset-(offset+bytes-1)` of the
// pack URL resolved against the index URL.
#pragma once

namespace patina::protocol {

// meta.format of a patina-model/1 SQLite file; a reader refuses any other value.
inline constexpr const char* kModelFileFormat = "patina-model/1";
// index.json "format" of a patina-model/2 folder.
inline constexpr const char* kModelPackFormat = "patina-model/2";
// The two files of a patina-model/2 folder; the index's "pack" names the second, relative to the
// index's own URL.
inline constexpr const char* kModelPackIndexFile = "index.json";
inline constexpr const char* kModelPackChunksFile = "chunks.pack";
// The version's thumbnail (issue 19): a kThumbnailSide² RGB PNG the worker renders at publish,
// next to the index; a version without one (published before, or its render failed) has none.
inline constexpr const char* kModelPackThumbnailFile = "thumbnail.png";
inline constexpr int kThumbnailSide = 256;

// The tables of a patina-model/1 file:
//   meta(key, value)             'format' = kModelFileFormat, 'index' = the model index JSON
//                                (model_index.h), 'scene' = the canonical scene JSON
//   nodes(id, chunk, sha256)     one chunk per node (DESIGN.md "Chunks"), its hex SHA-256
//   stats(stage, seconds, metrics)  the bake's stage reports (stage_report.h)
inline constexpr const char* kModelFileSchemaSql =
    "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
    "CREATE TABLE nodes(id INTEGER PRIMARY KEY, chunk BLOB NOT NULL, sha256 TEXT NOT NULL);"
    "CREATE TABLE stats(stage TEXT PRIMARY KEY, seconds REAL NOT NULL, metrics TEXT NOT NULL);";

// meta keys.
inline constexpr const char* kModelMetaFormat = "format";
inline constexpr const char* kModelMetaIndex = "index";
inline constexpr const char* kModelMetaScene = "scene";

}  // namespace patina::protocol
