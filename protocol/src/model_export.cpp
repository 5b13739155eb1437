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
  return {{"export", spec}, {"version", jf::jobVersionJson(model, version, file)}};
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
  PATINA_RETURN_IF_ERROR(
      jf::readJobVersion(document["version"], jf::member(path, "version"), inputs.model, inputs.version, inputs.file));
  return inputs;
}

StatusOr<ExportJobInputs> ExportJobInputs::parse(std::string_view text, const std::string& path) {
  PATINA_ASSIGN_OR_RETURN(const json document, jf::parseDocument(text, path));
  return fromJson(document, path);
}

bool ExportJobInputs::isExportJob(std::string_view text) { return jf::isObjectWith(text, "export"); }

std::string ExportJobInputs::key() const {
  if (format == ExportFormat::kTiles) return tilesPrefix(model, version) + "tileset.json";
  return exportPrefix(model, version) + "glb/cut-" + shortestDecimal(error) + ".glb";
}

std::string exportPrefix(std::int64_t model, int version) {
  return "exports/" + std::to_string(model) + "/" + std::to_string(version) + "/";
}

std::string tilesPrefix(std::int64_t model, int version) { return exportPrefix(model, version) + "tiles/"; }

}  // namespace patina::protocol
