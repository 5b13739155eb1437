// Cuts, job inputs and keys of the exports: see model_export.h.
#include "patina/protocol/model_export.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "json_fields.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

ModelCut cutAtError(const ModelIndex& index, double error) {
  const std::size_t n = index.nodes.size();
  ModelCut cut;
  cut.selected.assign(n, false);
  std::vector<std::uint32_t> parent_count(n, 0), selected_parents(n, 0);
  std::vector<double> worst_parent(n, 0.0);
  for (const IndexNode& node : index.nodes)
    for (std::uint32_t c : node.children) ++parent_count[c];
  // Selection is closed upwards: visit a node once every parent is decided (selected ones push
  // their children), as the client's traversal does.
  std::vector<std::uint32_t> frontier;
  for (std::uint32_t r : index.roots) {
    if (r < n && !cut.selected[r]) {
      cut.selected[r] = true;
      frontier.push_back(r);
    }
  }
  while (!frontier.empty()) {
    const std::uint32_t id = frontier.back();
    frontier.pop_back();
    for (std::uint32_t c : index.nodes[id].children) {
      worst_parent[c] = std::max(worst_parent[c], index.nodes[id].error);
      if (++selected_parents[c] == parent_count[c] && !cut.selected[c] && worst_parent[c] > error) {
        cut.selected[c] = true;
        frontier.push_back(c);
      }
    }
  }
  for (const IndexNode& node : index.nodes) {
    if (!cut.selected[node.id]) continue;
    for (std::size_t p = 0; p < node.patches.size(); ++p) {
      const IndexPatch& patch = node.patches[p];
      if (patch.child && cut.selected[*patch.child]) continue;
      cut.patches.push_back({node.id, std::uint32_t(p)});
      cut.triangles += patch.triangles;
      cut.error = std::max(cut.error, node.error);
    }
  }
  return cut;
}

double canonicalCutError(const ModelIndex& index, double error) {
  double best = 0;
  for (const IndexNode& node : index.nodes)
    if (node.error <= error) best = std::max(best, node.error);
  return best;
}

std::string shortestDecimal(double value) {
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (ec != std::errc()) return "0";
  return std::string(buffer, end);
}

const char* exportFormatName(ExportFormat format) { return format == ExportFormat::kGlb ? "glb" : "3dtiles"; }

json ExportJobInputs::toJson() const {
  json spec = {{"format", exportFormatName(format)}};
  if (format == ExportFormat::kGlb) spec["error"] = error;
  return {{"export", spec}, {"version", {{"model", model}, {"version", version}, {"file", file}}}};
}

StatusOr<ExportJobInputs> ExportJobInputs::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(document, path, {"export", "version"}));
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "export"));
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "version"));
  ExportJobInputs inputs;
  const std::string spec_path = jf::member(path, "export");
  const json& spec = document["export"];
  PATINA_RETURN_IF_ERROR(jf::requireObject(spec, spec_path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(spec, spec_path, {"format", "error"}));
  PATINA_RETURN_IF_ERROR(jf::requireMember(spec, spec_path, "format"));
  std::string format;
  PATINA_RETURN_IF_ERROR(jf::readString(spec["format"], jf::member(spec_path, "format"), format));
  if (format == "glb") {
    inputs.format = ExportFormat::kGlb;
    PATINA_RETURN_IF_ERROR(jf::requireMember(spec, spec_path, "error"));
    PATINA_RETURN_IF_ERROR(jf::readNumber(spec["error"], jf::member(spec_path, "error"), inputs.error));
    if (inputs.error < 0) return jf::typeError(jf::member(spec_path, "error"), "a number >= 0", spec["error"]);
  } else if (format == "3dtiles") {
    inputs.format = ExportFormat::kTiles;
    if (spec.contains("error")) return invalidArgument(jf::member(spec_path, "error") + ": only a glb export has one");
  } else {
    return jf::typeError(jf::member(spec_path, "format"), "one of glb, 3dtiles", spec["format"]);
  }
  const std::string at = jf::member(path, "version");
  const json& version = document["version"];
  PATINA_RETURN_IF_ERROR(jf::requireObject(version, at));
  PATINA_RETURN_IF_ERROR(jf::checkFields(version, at, {"model", "version", "file"}));
  for (const char* member : {"model", "version", "file"})
    PATINA_RETURN_IF_ERROR(jf::requireMember(version, at, member));
  PATINA_RETURN_IF_ERROR(jf::readInt(version["model"], jf::member(at, "model"), 1, INT64_MAX, inputs.model));
  std::int64_t number = 0;
  PATINA_RETURN_IF_ERROR(jf::readInt(version["version"], jf::member(at, "version"), 1, INT32_MAX, number));
  inputs.version = int(number);
  const std::string file_path = jf::member(at, "file");
  PATINA_RETURN_IF_ERROR(jf::readString(version["file"], file_path, inputs.file));
  // The version's own file, never a path elsewhere (the worker opens it under DATA).
  const std::string prefix = "models/" + std::to_string(inputs.model) + "/";
  bool clean = inputs.file.starts_with(prefix) && inputs.file.size() > prefix.size();
  std::size_t start = 0;
  while (clean && start <= inputs.file.size()) {
    const std::size_t end = std::min(inputs.file.find('/', start), inputs.file.size());
    const std::string_view segment = std::string_view(inputs.file).substr(start, end - start);
    clean = !segment.empty() && segment != "." && segment != "..";
    start = end + 1;
  }
  if (!clean) return jf::typeError(file_path, "a path under " + prefix + " without . or .. segments", version["file"]);
  return inputs;
}

StatusOr<ExportJobInputs> ExportJobInputs::parse(std::string_view text, const std::string& path) {
  json document = json::parse(text, nullptr, false);
  if (document.is_discarded()) return invalidArgument(path + ": not valid JSON");
  return fromJson(document, path);
}

bool ExportJobInputs::isExportJob(std::string_view text) {
  const json document = json::parse(text, nullptr, false);
  return document.is_object() && document.contains("export");
}

std::string ExportJobInputs::key() const {
  if (format == ExportFormat::kTiles) return tilesPrefix(model, version) + "tileset.json";
  return exportPrefix(model, version) + "glb/cut-" + shortestDecimal(error) + ".glb";
}

std::string exportPrefix(std::int64_t model, int version) {
  return "exports/" + std::to_string(model) + "/" + std::to_string(version) + "/";
}

std::string tilesPrefix(std::int64_t model, int version) { return exportPrefix(model, version) + "tiles/"; }

}  // namespace patina::protocol
