// The model index: see model_index.h.
#include "patina/protocol/model_index.h"

#include <algorithm>
#include <set>

#include "json_fields.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

namespace {

constexpr std::string_view kAttributeTypes[] = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "float32"};
constexpr std::uint64_t kMaxId = 0xffffffffull;

json vec3(const std::array<double, 3>& v) { return json::array({v[0], v[1], v[2]}); }

Status readId(const json& value, const std::string& path, std::uint32_t& out) {
  std::uint64_t v = 0;
  PATINA_RETURN_IF_ERROR(jf::readUint(value, path, kMaxId, v));
  out = static_cast<std::uint32_t>(v);
  return Status::ok();
}

Status readIds(const json& value, const std::string& path, std::vector<std::uint32_t>& out) {
  PATINA_RETURN_IF_ERROR(jf::requireArray(value, path));
  out.clear();
  for (std::size_t i = 0; i < value.size(); ++i) {
    std::uint32_t id = 0;
    PATINA_RETURN_IF_ERROR(readId(value[i], jf::element(path, i), id));
    out.push_back(id);
  }
  return Status::ok();
}

Status readCount(const json& object, const std::string& path, const char* name, std::uint64_t& out) {
  PATINA_RETURN_IF_ERROR(jf::requireMember(object, path, name));
  return jf::readUint(object[name], jf::member(path, name), UINT64_MAX, out);
}

Status readAttribute(const json& value, const std::string& path, IndexAttribute& out) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  for (const char* name : {"name", "dracoId", "type", "components"}) {
    PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, name));
  }
  PATINA_RETURN_IF_ERROR(jf::readString(value["name"], jf::member(path, "name"), out.name));
  if (out.name.empty()) return invalidArgument(jf::member(path, "name") + ": must not be empty");
  PATINA_RETURN_IF_ERROR(readId(value["dracoId"], jf::member(path, "dracoId"), out.draco_id));
  PATINA_RETURN_IF_ERROR(jf::readString(value["type"], jf::member(path, "type"), out.type));
  if (std::find(std::begin(kAttributeTypes), std::end(kAttributeTypes), out.type) == std::end(kAttributeTypes)) {
    return jf::typeError(jf::member(path, "type"), "one of int8, uint8, int16, uint16, int32, uint32, float32",
                         value["type"]);
  }
  std::int64_t components = 0;
  PATINA_RETURN_IF_ERROR(jf::readInt(value["components"], jf::member(path, "components"), 1, 16, components));
  out.components = static_cast<int>(components);
  out.encoding = json::object();
  for (const auto& [key, member] : value.items()) {
    if (key != "name" && key != "dracoId" && key != "type" && key != "components") out.encoding[key] = member;
  }
  return Status::ok();
}

Status readPatch(const json& value, const std::string& path, IndexPatch& out) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(value, path, {"child", "triangles", "offset", "size"}));
  PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, "child"));
  if (!value["child"].is_null()) {
    std::uint32_t child = 0;
    const std::string at = jf::member(path, "child");
    if (!value["child"].is_number_integer()) return jf::typeError(at, "null (the sink) or a node id", value["child"]);
    PATINA_RETURN_IF_ERROR(readId(value["child"], at, child));
    out.child = child;
  }
  PATINA_RETURN_IF_ERROR(readCount(value, path, "triangles", out.triangles));
  PATINA_RETURN_IF_ERROR(readCount(value, path, "offset", out.offset));
  PATINA_RETURN_IF_ERROR(readCount(value, path, "size", out.size));
  return Status::ok();
}

Status readNode(const json& value, const std::string& path, bool packed, IndexNode& out) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  if (packed) {
    PATINA_RETURN_IF_ERROR(jf::checkFields(
        value, path,
        {"id", "level", "error", "sphere", "triangles", "vertices", "bytes", "url", "children", "patches", "offset"}));
  } else {
    PATINA_RETURN_IF_ERROR(jf::checkFields(
        value, path,
        {"id", "level", "error", "sphere", "triangles", "vertices", "bytes", "url", "children", "patches"}));
  }
  for (const char* name : {"id", "level", "error", "sphere", "url", "children", "patches"}) {
    PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, name));
  }
  PATINA_RETURN_IF_ERROR(readId(value["id"], jf::member(path, "id"), out.id));
  std::int64_t level = 0;
  PATINA_RETURN_IF_ERROR(jf::readInt(value["level"], jf::member(path, "level"), 0, 255, level));
  out.level = static_cast<int>(level);
  PATINA_RETURN_IF_ERROR(jf::readNumber(value["error"], jf::member(path, "error"), out.error));
  if (out.error < 0) return jf::typeError(jf::member(path, "error"), "a finite number >= 0", value["error"]);
  PATINA_RETURN_IF_ERROR(jf::readNumbers(value["sphere"], jf::member(path, "sphere"), 4, out.sphere.data()));
  if (out.sphere[3] < 0) return invalidArgument(jf::member(path, "sphere") + ": the radius must be >= 0");
  PATINA_RETURN_IF_ERROR(readCount(value, path, "triangles", out.triangles));
  std::uint64_t vertices = 0;
  PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, "vertices"));
  PATINA_RETURN_IF_ERROR(jf::readUint(value["vertices"], jf::member(path, "vertices"), kMaxNodeVertices, vertices));
  out.vertices = static_cast<std::uint32_t>(vertices);
  PATINA_RETURN_IF_ERROR(readCount(value, path, "bytes", out.bytes));
  if (packed) {
    std::uint64_t offset = 0;
    PATINA_RETURN_IF_ERROR(readCount(value, path, "offset", offset));
    if (out.bytes > UINT64_MAX - offset) {
      return invalidArgument(jf::member(path, "offset") + ": offset + bytes overflows 64 bits");
    }
    out.offset = offset;
  }
  PATINA_RETURN_IF_ERROR(jf::readString(value["url"], jf::member(path, "url"), out.url));
  PATINA_RETURN_IF_ERROR(readIds(value["children"], jf::member(path, "children"), out.children));
  const std::string patches_at = jf::member(path, "patches");
  PATINA_RETURN_IF_ERROR(jf::requireArray(value["patches"], patches_at));
  if (value["patches"].empty()) return invalidArgument(patches_at + ": a node has at least one patch");
  std::uint64_t end = 0;
  std::uint64_t triangles = 0;
  for (std::size_t k = 0; k < value["patches"].size(); ++k) {
    const std::string at = jf::element(patches_at, k);
    IndexPatch patch;
    PATINA_RETURN_IF_ERROR(readPatch(value["patches"][k], at, patch));
    if (patch.child && std::find(out.children.begin(), out.children.end(), *patch.child) == out.children.end()) {
      return invalidArgument(at + ".child: node " + std::to_string(*patch.child) + " is not among the node's children");
    }
    if (patch.offset < end)
      return invalidArgument(at + ".offset: overlaps the previous patch (which ends at byte " + std::to_string(end) +
                             ")");
    if (patch.size > out.bytes || patch.offset > out.bytes - patch.size) {
      return invalidArgument(at + ": ends past the chunk's " + std::to_string(out.bytes) + " bytes");
    }
    end = patch.offset + patch.size;
    triangles += patch.triangles;
    out.patches.push_back(patch);
  }
  if (triangles != out.triangles) {
    return invalidArgument(jf::member(path, "triangles") + ": is " + std::to_string(out.triangles) +
                           ", but the patches hold " + std::to_string(triangles));
  }
  return Status::ok();
}

}  // namespace

const IndexAttribute* ModelIndex::attribute(std::string_view name) const {
  for (const IndexAttribute& a : attributes) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

std::uint64_t ModelIndex::totalBytes() const {
  std::uint64_t total = 0;
  for (const IndexNode& n : nodes) total += n.bytes;
  return total;
}

std::uint64_t ModelIndex::finestTriangles() const {
  std::uint64_t total = 0;
  for (const IndexNode& n : nodes) {
    for (const IndexPatch& p : n.patches) {
      if (!p.child) total += p.triangles;
    }
  }
  return total;
}

json ModelIndex::attributesJson() const {
  json out = json::array();
  for (const IndexAttribute& a : attributes) {
    json entry = a.encoding.is_object() ? a.encoding : json::object();
    entry["name"] = a.name;
    entry["dracoId"] = a.draco_id;
    entry["type"] = a.type;
    entry["components"] = a.components;
    out.push_back(std::move(entry));
  }
  return out;
}

json ModelIndex::toJson() const {
  json out = extensions.is_object() ? extensions : json::object();
  json node_list = json::array();
  for (const IndexNode& n : nodes) {
    json patches = json::array();
    for (const IndexPatch& p : n.patches) {
      patches.push_back({{"child", p.child ? json(*p.child) : json(nullptr)},
                         {"triangles", p.triangles},
                         {"offset", p.offset},
                         {"size", p.size}});
    }
    json node = {{"id", n.id},
                 {"level", n.level},
                 {"error", n.error},
                 {"sphere", {n.sphere[0], n.sphere[1], n.sphere[2], n.sphere[3]}},
                 {"triangles", n.triangles},
                 {"vertices", n.vertices},
                 {"bytes", n.bytes},
                 {"url", n.url},
                 {"children", n.children},
                 {"patches", std::move(patches)}};
    if (n.offset) node["offset"] = *n.offset;
    node_list.push_back(std::move(node));
  }
  out["version"] = version;
  out["format"] = format;
  if (format == kModelPackFormat) out["pack"] = pack;
  out["units"] = units;
  out["origin"] = vec3(origin);
  out["bounds"] = {{"min", vec3(bounds_min)}, {"max", vec3(bounds_max)}};
  out["grid"] = {{"bits", grid.bits}, {"origin", vec3(grid.origin)}, {"range", grid.range}, {"step", grid.step}};
  out["attributes"] = attributesJson();
  out["roots"] = roots;
  out["triangles"] = triangles;
  out["nodes"] = std::move(node_list);
  return out;
}

StatusOr<ModelIndex> ModelIndex::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  for (const char* name :
       {"version", "format", "units", "origin", "bounds", "grid", "attributes", "roots", "triangles", "nodes"}) {
    PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, name));
  }
  ModelIndex index;
  std::int64_t version = 0;
  PATINA_RETURN_IF_ERROR(jf::readInt(document["version"], jf::member(path, "version"), 0, 1 << 30, version));
  if (version != kModelIndexVersion) {
    return unsupported(jf::member(path, "version") + ": version " + std::to_string(version) +
                       " is not supported (this build reads version " + std::to_string(kModelIndexVersion) + ")");
  }
  PATINA_RETURN_IF_ERROR(jf::readString(document["format"], jf::member(path, "format"), index.format));
  if (index.format != kModelFileFormat && index.format != kModelPackFormat) {
    return unsupported(jf::member(path, "format") + ": '" + index.format + "' is not " + kModelFileFormat + " or " +
                       kModelPackFormat);
  }
  const bool packed = index.format == kModelPackFormat;
  if (packed) {
    const std::string at = jf::member(path, "pack");
    PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "pack"));
    PATINA_RETURN_IF_ERROR(jf::readString(document["pack"], at, index.pack));
    // A relative path below the index's folder: a static server resolves it next to the index.
    if (index.pack.empty() || index.pack.front() == '/' || index.pack.find(':') != std::string::npos ||
        index.pack.find('?') != std::string::npos || index.pack.find('#') != std::string::npos || index.pack == ".." ||
        index.pack.starts_with("../") || index.pack.find("/../") != std::string::npos) {
      return invalidArgument(at + ": '" + index.pack + "' is not a relative path below the index");
    }
  }
  PATINA_RETURN_IF_ERROR(jf::readString(document["units"], jf::member(path, "units"), index.units));
  PATINA_RETURN_IF_ERROR(jf::readNumbers(document["origin"], jf::member(path, "origin"), 3, index.origin.data()));
  {
    const std::string at = jf::member(path, "bounds");
    const json& b = document["bounds"];
    PATINA_RETURN_IF_ERROR(jf::requireObject(b, at));
    PATINA_RETURN_IF_ERROR(jf::checkFields(b, at, {"min", "max"}));
    PATINA_RETURN_IF_ERROR(jf::requireMember(b, at, "min"));
    PATINA_RETURN_IF_ERROR(jf::requireMember(b, at, "max"));
    PATINA_RETURN_IF_ERROR(jf::readNumbers(b["min"], jf::member(at, "min"), 3, index.bounds_min.data()));
    PATINA_RETURN_IF_ERROR(jf::readNumbers(b["max"], jf::member(at, "max"), 3, index.bounds_max.data()));
  }
  {
    const std::string at = jf::member(path, "grid");
    const json& g = document["grid"];
    PATINA_RETURN_IF_ERROR(jf::requireObject(g, at));
    PATINA_RETURN_IF_ERROR(jf::checkFields(g, at, {"bits", "origin", "range", "step"}));
    for (const char* name : {"bits", "origin", "range", "step"}) PATINA_RETURN_IF_ERROR(jf::requireMember(g, at, name));
    std::int64_t bits = 0;
    PATINA_RETURN_IF_ERROR(jf::readInt(g["bits"], jf::member(at, "bits"), 1, 30, bits));
    index.grid.bits = static_cast<int>(bits);
    PATINA_RETURN_IF_ERROR(jf::readNumbers(g["origin"], jf::member(at, "origin"), 3, index.grid.origin.data()));
    PATINA_RETURN_IF_ERROR(jf::readNumber(g["range"], jf::member(at, "range"), index.grid.range));
    PATINA_RETURN_IF_ERROR(jf::readNumber(g["step"], jf::member(at, "step"), index.grid.step));
    if (!(index.grid.range > 0)) return jf::typeError(jf::member(at, "range"), "a number > 0", g["range"]);
  }
  {
    const std::string at = jf::member(path, "attributes");
    PATINA_RETURN_IF_ERROR(jf::requireArray(document["attributes"], at));
    std::set<std::string> names;
    std::set<std::uint32_t> ids;
    for (std::size_t i = 0; i < document["attributes"].size(); ++i) {
      IndexAttribute a;
      const std::string element = jf::element(at, i);
      PATINA_RETURN_IF_ERROR(readAttribute(document["attributes"][i], element, a));
      if (!names.insert(a.name).second)
        return invalidArgument(element + ".name: duplicate attribute \"" + a.name + "\"");
      if (!ids.insert(a.draco_id).second) {
        return invalidArgument(element + ".dracoId: duplicate Draco id " + std::to_string(a.draco_id));
      }
      index.attributes.push_back(std::move(a));
    }
    if (!index.attribute("position")) return invalidArgument(at + ": has no \"position\" attribute");
  }
  PATINA_RETURN_IF_ERROR(readCount(document, path, "triangles", index.triangles));
  {
    const std::string at = jf::member(path, "nodes");
    PATINA_RETURN_IF_ERROR(jf::requireArray(document["nodes"], at));
    if (document["nodes"].empty()) return invalidArgument(at + ": has no nodes");
    for (std::size_t i = 0; i < document["nodes"].size(); ++i) {
      IndexNode node;
      const std::string element = jf::element(at, i);
      PATINA_RETURN_IF_ERROR(readNode(document["nodes"][i], element, packed, node));
      if (node.id != i)
        return invalidArgument(element + ".id: is " + std::to_string(node.id) + ", expected " + std::to_string(i) +
                               " (ids are positions)");
      index.nodes.push_back(std::move(node));
    }
    if (packed) {
      // Each chunk is its own range of the pack: sorted by offset, no node starts before the
      // previous one ends.
      std::vector<const IndexNode*> by_offset;
      for (const IndexNode& node : index.nodes) by_offset.push_back(&node);
      std::sort(by_offset.begin(), by_offset.end(),
                [](const IndexNode* a, const IndexNode* b) { return *a->offset < *b->offset; });
      for (std::size_t k = 1; k < by_offset.size(); ++k) {
        const IndexNode& before = *by_offset[k - 1];
        if (*by_offset[k]->offset < *before.offset + before.bytes) {
          return invalidArgument(jf::element(at, by_offset[k]->id) + ".offset: overlaps node " +
                                 std::to_string(before.id) + " (which ends at byte " +
                                 std::to_string(*before.offset + before.bytes) + " of the pack)");
        }
      }
    }
    for (const IndexNode& node : index.nodes) {
      for (std::uint32_t c : node.children) {
        if (c >= index.nodes.size()) {
          return invalidArgument(jf::element(at, node.id) + ".children: node " + std::to_string(c) + " does not exist");
        }
        if (c == node.id) return invalidArgument(jf::element(at, node.id) + ".children: the node is its own child");
      }
    }
  }
  PATINA_RETURN_IF_ERROR(readIds(document["roots"], jf::member(path, "roots"), index.roots));
  for (std::size_t i = 0; i < index.roots.size(); ++i) {
    if (index.roots[i] >= index.nodes.size()) {
      return invalidArgument(jf::element(jf::member(path, "roots"), i) + ": node " + std::to_string(index.roots[i]) +
                             " does not exist");
    }
  }
  for (const auto& [key, member] : document.items()) {
    static constexpr std::string_view kKnown[] = {"version", "format",     "units", "origin",    "bounds",
                                                  "grid",    "attributes", "roots", "triangles", "nodes"};
    if (packed && key == "pack") continue;
    if (std::find(std::begin(kKnown), std::end(kKnown), key) == std::end(kKnown)) index.extensions[key] = member;
  }
  return index;
}

StatusOr<ModelIndex> ModelIndex::parse(std::string_view text, const std::string& path) {
  json document = json::parse(text, nullptr, false);
  if (document.is_discarded()) return invalidArgument(path + ": not valid JSON");
  return fromJson(document, path);
}

}  // namespace patina::protocol
