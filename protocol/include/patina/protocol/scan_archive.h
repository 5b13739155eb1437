// A scan of several files (OBJ + MTL + atlases, glTF + .bin + images, PLY + texture) uploaded as
// one ZIP (issue 16 item 1). The server checks it when the upload ends (nothing is stored when
// the check fails); the worker unpacks it into the job's folder with the same rules, counting
// the bytes it actually inflates, so an archive whose headers lie is stopped as well.
//
// Refused, each naming the entry: names that are absolute ("/x", "C:x"), climb out ("../x",
// "a/../../x"), hold a backslash, a NUL or a control character, or are longer than 1024 bytes;
// symbolic links (Unix mode in the external attributes) and other non-regular entries;
// encrypted entries; more than `max_entries` entries; more than `max_total_bytes` inflated in
// all; an entry (or the archive) inflating more than `max_ratio` times its compressed size (a
// zip bomb); two entries with the same name. Directories are allowed and made.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::protocol {

struct ScanArchiveLimits {
  std::uint64_t max_entries = 10000;
  std::uint64_t max_total_bytes = std::uint64_t{16} << 30;  // inflated, all entries
  double max_ratio = 200;                                   // inflated / compressed, per entry and in all
  // Entries smaller than this are exempt from the ratio (a tiny text file compresses well).
  std::uint64_t ratio_exempt_bytes = std::uint64_t{1} << 20;
};

struct ScanArchiveEntry {
  std::string name;  // as stored, '/'-separated, relative
  std::uint64_t size = 0;
  std::uint64_t compressed_size = 0;
  bool directory = false;
};

// The bytes of a ZIP local file header: what the server and the worker sniff.
bool looksLikeZip(std::string_view head);

// Reads the archive's directory and checks every entry against the rules above (declared sizes).
// `name` (the upload's file name) starts every message: "scan.zip: entry '../a.png': ...".
StatusOr<std::vector<ScanArchiveEntry>> checkScanArchive(const std::filesystem::path& zip, const std::string& name,
                                                         const ScanArchiveLimits& limits = {});

// Checks, then unpacks into `dir` (made if absent), counting inflated bytes as it goes: an entry
// inflating past its declared size or past the limits stops the unpacking with an error naming
// it (what was written stays in `dir`; the caller removes it). Returns the entries.
StatusOr<std::vector<ScanArchiveEntry>> unpackScanArchive(const std::filesystem::path& zip, const std::string& name,
                                                          const std::filesystem::path& dir,
                                                          const ScanArchiveLimits& limits = {});

// The scan's mesh among the entries: the one file ending in .obj, .ply, .stl, .gltf or .glb
// (case-insensitive, at any depth; macOS "__MACOSX/" resource forks ignored). None or several:
// an error listing them.
StatusOr<std::string> scanArchiveMesh(const std::vector<ScanArchiveEntry>& entries, const std::string& name);

}  // namespace patina::protocol
