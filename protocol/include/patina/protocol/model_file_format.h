// The published model file (DESIGN.md "Storage": DATA/models/<model>/<version>.sqlite): its format
// name and SQLite schema. The bake worker writes it (bake-worker/src/hierarchy/model_writer.cpp),
// the catalog reads it (catalog/src/model_file.cpp), and test fixtures that build one by hand use
// this same schema rather than a copy.
#pragma once

namespace patina::protocol {

// meta.format of every published version; a reader refuses any other value.
inline constexpr const char* kModelFileFormat = "patina-model/1";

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
