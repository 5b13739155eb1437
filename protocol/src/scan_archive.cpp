#include "patina/protocol/scan_archive.h"

#include <zip.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <memory>
#include <set>

namespace patina::protocol {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kMaxNameBytes = 1024;

std::string quote(std::string_view name) {
  std::string out = "'";
  for (std::size_t i = 0; i < name.size() && i < 120; ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    out += (c >= 0x20 && c != 0x7f) ? static_cast<char>(c) : '?';
  }
  if (name.size() > 120) out += "...";
  return out + "'";
}

struct ZipCloser {
  void operator()(zip_t* z) const { zip_discard(z); }
};
using ZipPtr = std::unique_ptr<zip_t, ZipCloser>;
struct FileCloser {
  void operator()(zip_file_t* f) const { zip_fclose(f); }
};

StatusOr<ZipPtr> openZip(const fs::path& zip, const std::string& name) {
  int error = 0;
  zip_t* z = zip_open(zip.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &error);
  if (z == nullptr) {
    zip_error_t e;
    zip_error_init_with_code(&e, error);
    std::string why = zip_error_strerror(&e);
    zip_error_fini(&e);
    return invalidArgument(name + ": not a readable ZIP archive (" + why + ")");
  }
  return ZipPtr(z);
}

// Why an entry name is refused, or "".
std::string badName(std::string_view n) {
  if (n.empty()) return "an empty name";
  if (n.size() > kMaxNameBytes) return "a name longer than 1024 bytes";
  for (char ch : n) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == 0 || c < 0x20 || c == 0x7f) return "a control character in the name";
    if (c == '\\') return "a backslash in the name (Windows paths are not portable; a traversal on some systems)";
  }
  if (n[0] == '/') return "an absolute name";
  if (n.size() > 1 && n[1] == ':') return "an absolute name (a drive letter)";
  std::size_t start = 0;
  while (start <= n.size()) {
    const std::size_t slash = n.find('/', start);
    const std::string_view part =
        n.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
    if (part == "..") return "a name climbing out of the archive ('..')";
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return "";
}

std::string ratioText(double r) { return std::to_string(static_cast<long long>(r)) + ":1"; }

StatusOr<std::vector<ScanArchiveEntry>> readEntries(zip_t* z, const std::string& name,
                                                    const ScanArchiveLimits& limits) {
  const zip_int64_t count = zip_get_num_entries(z, 0);
  if (count < 0) return invalidArgument(name + ": cannot read the ZIP directory");
  if (static_cast<std::uint64_t>(count) > limits.max_entries) {
    return invalidArgument(name + ": " + std::to_string(count) + " entries (at most " +
                           std::to_string(limits.max_entries) + ")");
  }
  std::vector<ScanArchiveEntry> out;
  std::set<std::string> seen;
  std::uint64_t total = 0, total_compressed = 0;
  for (zip_uint64_t i = 0; i < static_cast<zip_uint64_t>(count); ++i) {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(z, i, ZIP_FL_ENC_RAW, &st) != 0 || !(st.valid & ZIP_STAT_NAME)) {
      return invalidArgument(name + ": entry " + std::to_string(i) + ": unreadable directory record");
    }
    const std::string entry = st.name;
    const std::string label = name + ": entry " + quote(entry) + ": ";
    if (std::string why = badName(entry); !why.empty()) return invalidArgument(label + why);
    if ((st.valid & ZIP_STAT_ENCRYPTION_METHOD) && st.encryption_method != ZIP_EM_NONE) {
      return unsupported(label + "encrypted");
    }
    zip_uint8_t opsys = 0;
    zip_uint32_t attributes = 0;
    if (zip_file_get_external_attributes(z, i, 0, &opsys, &attributes) == 0 && opsys == ZIP_OPSYS_UNIX) {
      const std::uint32_t mode = (attributes >> 16) & 0170000u;
      if (mode == 0120000u)
        return invalidArgument(label + "a symbolic link (refused: it could point outside the upload)");
      if (mode != 0 && mode != 0100000u && mode != 0040000u) return invalidArgument(label + "not a regular file");
    }
    ScanArchiveEntry e;
    e.name = entry;
    e.directory = entry.back() == '/';
    e.size = (st.valid & ZIP_STAT_SIZE) ? st.size : 0;
    e.compressed_size = (st.valid & ZIP_STAT_COMP_SIZE) ? st.comp_size : 0;
    std::string key = e.directory ? entry.substr(0, entry.size() - 1) : entry;
    if (!seen.insert(key).second) return invalidArgument(label + "a second entry with this name");
    if (!e.directory && e.size >= limits.ratio_exempt_bytes &&
        double(e.size) > limits.max_ratio * double(std::max<std::uint64_t>(e.compressed_size, 1))) {
      return invalidArgument(label + ratioText(double(e.size) / double(std::max<std::uint64_t>(e.compressed_size, 1))) +
                             " compression (more than " + ratioText(limits.max_ratio) + ": a zip bomb?)");
    }
    total += e.size;
    total_compressed += e.compressed_size;
    if (total > limits.max_total_bytes) {
      return invalidArgument(label + "the archive inflates to more than " +
                             std::to_string(limits.max_total_bytes >> 20) + " MiB");
    }
    out.push_back(std::move(e));
  }
  if (total >= limits.ratio_exempt_bytes &&
      double(total) > limits.max_ratio * double(std::max<std::uint64_t>(total_compressed, 1))) {
    return invalidArgument(name + ": the archive inflates " +
                           ratioText(double(total) / double(std::max<std::uint64_t>(total_compressed, 1))) +
                           " (more than " + ratioText(limits.max_ratio) + ": a zip bomb?)");
  }
  return out;
}

}  // namespace

bool looksLikeZip(std::string_view head) { return head.substr(0, 4) == std::string_view("PK\x03\x04", 4); }

StatusOr<std::vector<ScanArchiveEntry>> checkScanArchive(const fs::path& zip, const std::string& name,
                                                         const ScanArchiveLimits& limits) {
  PATINA_ASSIGN_OR_RETURN(ZipPtr z, openZip(zip, name));
  return readEntries(z.get(), name, limits);
}

StatusOr<std::vector<ScanArchiveEntry>> unpackScanArchive(const fs::path& zip, const std::string& name,
                                                          const fs::path& dir, const ScanArchiveLimits& limits) {
  PATINA_ASSIGN_OR_RETURN(ZipPtr z, openZip(zip, name));
  PATINA_ASSIGN_OR_RETURN(std::vector<ScanArchiveEntry> entries, readEntries(z.get(), name, limits));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return ioError("cannot create " + dir.string() + ": " + ec.message());
  std::uint64_t total = 0;
  std::vector<char> buffer(1 << 16);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const ScanArchiveEntry& e = entries[i];
    const std::string label = name + ": entry " + quote(e.name) + ": ";
    const fs::path target = dir / fs::path(e.name).lexically_normal();
    if (e.directory) {
      fs::create_directories(target, ec);
      if (ec) return ioError(label + "cannot create the folder: " + ec.message());
      continue;
    }
    fs::create_directories(target.parent_path(), ec);
    if (ec) return ioError(label + "cannot create its folder: " + ec.message());
    if (fs::symlink_status(target, ec).type() != fs::file_type::not_found) {
      return invalidArgument(label + "a second entry with this name");
    }
    std::unique_ptr<zip_file_t, FileCloser> in(zip_fopen_index(z.get(), i, 0));
    if (!in) return invalidArgument(label + "cannot inflate: " + zip_strerror(z.get()));
    std::ofstream out(target, std::ios::binary | std::ios::trunc);
    if (!out) return ioError(label + "cannot write " + target.string());
    std::uint64_t written = 0;
    while (true) {
      const zip_int64_t n = zip_fread(in.get(), buffer.data(), buffer.size());
      if (n < 0) return invalidArgument(label + "corrupt data: " + zip_file_strerror(in.get()));
      if (n == 0) break;
      written += static_cast<std::uint64_t>(n);
      total += static_cast<std::uint64_t>(n);
      if (written > e.size) return invalidArgument(label + "inflates past its declared size (a zip bomb?)");
      if (total > limits.max_total_bytes) {
        return invalidArgument(label + "the archive inflates to more than " +
                               std::to_string(limits.max_total_bytes >> 20) + " MiB");
      }
      out.write(buffer.data(), static_cast<std::streamsize>(n));
    }
    if (written != e.size) return invalidArgument(label + "shorter than its declared size");
    if (!out.flush()) return ioError(label + "cannot write " + target.string());
  }
  return entries;
}

StatusOr<std::string> scanArchiveMesh(const std::vector<ScanArchiveEntry>& entries, const std::string& name) {
  std::vector<std::string> meshes;
  for (const ScanArchiveEntry& e : entries) {
    if (e.directory || e.name.rfind("__MACOSX/", 0) == 0) continue;
    std::string lower = e.name;
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (const char* ext : {".obj", ".ply", ".stl", ".gltf", ".glb"}) {
      const std::string_view x(ext);
      if (lower.size() > x.size() && lower.compare(lower.size() - x.size(), x.size(), x) == 0) meshes.push_back(e.name);
    }
  }
  if (meshes.size() == 1) return meshes[0];
  if (meshes.empty())
    return invalidArgument(name + ": no mesh in the archive (no .obj, .ply, .stl, .gltf or .glb entry)");
  std::string list;
  for (const std::string& m : meshes) list += (list.empty() ? "" : ", ") + quote(m);
  return invalidArgument(name + ": several meshes in the archive (" + list + "): upload one scan per archive");
}

}  // namespace patina::protocol
