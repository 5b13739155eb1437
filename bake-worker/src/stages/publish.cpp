// publish: the model file of this version (hierarchy/model_writer.h: a patina-model/2 folder, or a
// patina-model/1 file for an out ending in ".sqlite"), written under a temporary name and renamed
// into place, so a failed or killed bake never leaves a partial file.
#include <filesystem>

#include "hierarchy/model_writer.h"
#include "patina/protocol/stage_report.h"
#include "stages/stages.h"

namespace patina::bake {

nlohmann::json publish(BakeState& state, const StageContext& context) {
  ModelFileContents contents;
  contents.index = state.index;
  contents.scene = protocol::sceneToJson(state.inputs->scene);
  if (state.chunk_store) {
    contents.chunk_store = state.chunk_store.get();
  } else {
    contents.chunks = &state.chunks;
  }
  for (const StageReport& r : state.reports) {
    contents.stats.push_back(protocol::StageRecord{r.name, 1.0, r.seconds, r.metrics, r.reused}.toJson());
  }
  protocol::Status status = writeModelFile(state.inputs->out, contents);
  if (!status.isOk()) throw StageError(status);
  context.progress(1.0);
  std::error_code ec;
  std::uintmax_t bytes = 0;
  if (std::filesystem::is_directory(state.inputs->out, ec)) {
    for (const auto& entry : std::filesystem::directory_iterator(state.inputs->out, ec)) {
      std::error_code size_ec;
      const auto size = entry.file_size(size_ec);
      if (!size_ec) bytes += size;
    }
  } else {
    bytes = std::filesystem::file_size(state.inputs->out, ec);
    if (ec) bytes = 0;
  }
  return {{"file", state.inputs->out.string()}, {"bytes", bytes}, {"nodes", state.index.nodes.size()}};
}

}  // namespace patina::bake
