#include "ingest/stl_reader.h"

#include <bit>
#include <cstdint>
#include <limits>

namespace patina::bake {
namespace {

using protocol::Status;
using protocol::StatusOr;

constexpr std::size_t kHeaderBytes = 84;
constexpr std::size_t kTriangleBytes = 50;

std::uint32_t loadU32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap32(v);
  return v;
}

float loadF32(const char* p) {
  const std::uint32_t u = loadU32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

}  // namespace

bool looksLikeBinaryStl(std::string_view bytes, bool named_stl) {
  if (bytes.size() < kHeaderBytes) return false;
  const std::uint64_t count = loadU32(bytes.data() + 80);
  if (kHeaderBytes + kTriangleBytes * count == bytes.size()) return true;
  return named_stl && !looksLikeAsciiStl(bytes);
}

bool looksLikeAsciiStl(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && isSpace(bytes[i])) ++i;
  if (bytes.substr(i, 5) != "solid") return false;
  const std::string_view head = bytes.substr(i, 4096);
  for (char c : head) {
    if (c == 0) return false;
  }
  return head.find("facet") != std::string_view::npos || head.find("endsolid") != std::string_view::npos;
}

StatusOr<ParsedMesh> readBinaryStl(std::string_view bytes, const std::string& name, const ReadOptions& options) {
  if (bytes.size() < kHeaderBytes) {
    return protocol::invalidArgument(name + ": binary STL shorter than its 84-byte header");
  }
  const std::uint64_t count = loadU32(bytes.data() + 80);
  const std::uint64_t fits = (bytes.size() - kHeaderBytes) / kTriangleBytes;
  if (count > fits) {
    return protocol::invalidArgument(name + ": triangle " + std::to_string(fits) +
                                     ": file truncated (header declares " + std::to_string(count) +
                                     " triangles, the file holds " + std::to_string(fits) + ")");
  }
  if (count * 3 > 0xffffffffull) {
    return protocol::resourceExhausted(name + ": more than 4294967295 vertices");
  }
  ParsedMesh out;
  out.format = "stl-binary";
  out.is_soup = true;
  out.mesh.positions.reserve(count * 3);
  out.mesh.triangles.reserve(count);
  PositionSink sink(out);
  const char* p = bytes.data() + kHeaderBytes;
  for (std::uint64_t i = 0; i < count; ++i, p += kTriangleBytes) {
    for (int k = 0; k < 3; ++k) {
      const char* v = p + 12 + 12 * k;
      const double x = loadF32(v), y = loadF32(v + 4), z = loadF32(v + 8);
      if (const char* axis = sink.add(x, y, z)) {
        const double bad = axis[0] == 'x' ? x : axis[0] == 'y' ? y : z;
        return protocol::invalidArgument(name + ": triangle " + std::to_string(i) + ": coordinate " + axis + " is " +
                                         describeNonFinite(bad));
      }
    }
    const auto base = static_cast<std::uint32_t>(i * 3);
    out.mesh.triangles.push_back({base, base + 1, base + 2});
    if ((i & 0x3ffff) == 0 && options.consumed) options.consumed(static_cast<std::size_t>(p - bytes.data()));
  }
  return out;
}

StatusOr<ParsedMesh> readAsciiStl(std::string_view bytes, const std::string& name, const ReadOptions& options) {
  ParsedMesh out;
  out.format = "stl-ascii";
  out.is_soup = true;
  PositionSink sink(out);
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  std::uint64_t line = 1;
  auto fail = [&](const std::string& why) {
    return protocol::invalidArgument(name + ": line " + std::to_string(line) + ": " + why);
  };
  // Next whitespace-separated word, counting lines.
  auto word = [&]() -> std::string_view {
    while (p < end && isSpace(*p)) {
      if (*p == '\n') ++line;
      ++p;
    }
    const char* s = p;
    while (p < end && !isSpace(*p)) ++p;
    return {s, static_cast<std::size_t>(p - s)};
  };
  auto restOfLine = [&]() {
    while (p < end && *p != '\n') ++p;
  };
  auto expect = [&](std::string_view w) -> Status {
    const std::string_view got = word();
    if (got != w) {
      return fail("expected '" + std::string(w) + "', found " +
                  (got.empty() ? std::string("end of file") : quoteToken(got)));
    }
    return Status::ok();
  };
  PATINA_RETURN_IF_ERROR(expect("solid"));
  restOfLine();  // the solid's name
  while (true) {
    const std::string_view w = word();
    if (w == "endsolid") break;
    if (w.empty()) return fail("expected 'facet' or 'endsolid', found end of file");
    if (w != "facet") return fail("expected 'facet' or 'endsolid', found " + quoteToken(w));
    restOfLine();  // "normal nx ny nz": not used
    PATINA_RETURN_IF_ERROR(expect("outer"));
    PATINA_RETURN_IF_ERROR(expect("loop"));
    if (out.mesh.positions.size() + 3 > 0xffffffffull) {
      return protocol::resourceExhausted(name + ": more than 4294967295 vertices");
    }
    const auto base = static_cast<std::uint32_t>(out.mesh.positions.size());
    for (int k = 0; k < 3; ++k) {
      PATINA_RETURN_IF_ERROR(expect("vertex"));
      double v[3];
      for (double& c : v) {
        const std::string_view t = word();
        const char* e = t.empty() ? nullptr : parseDouble(t.data(), t.data() + t.size(), c);
        if (e != t.data() + t.size() || t.empty())
          return fail("bad number " + (t.empty() ? std::string("(end of file)") : quoteToken(t)));
      }
      if (const char* axis = sink.add(v[0], v[1], v[2])) {
        return fail("coordinate " + std::string(axis) + " is " + describeNonFinite(v[axis[0] - 'x']));
      }
    }
    PATINA_RETURN_IF_ERROR(expect("endloop"));
    PATINA_RETURN_IF_ERROR(expect("endfacet"));
    out.mesh.triangles.push_back({base, base + 1, base + 2});
    if ((out.mesh.triangles.size() & 0xffff) == 0 && options.consumed) {
      options.consumed(static_cast<std::size_t>(p - bytes.data()));
    }
  }
  return out;
}

}  // namespace patina::bake
