// libFuzzer target for parseScene(): any bytes must give a Scene or a Status, never a crash,
// and every accepted scene must survive its canonical JSON round trip unchanged.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string_view>

#include "patina/protocol/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace patina::protocol;
  StatusOr<Scene> scene = parseScene(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!scene.isOk()) {
    if (scene.status().message().empty()) std::abort();  // every rejection explains itself
    // Messages go into JSON error bodies: they must serialise.
    (void)nlohmann::json(scene.status().message()).dump();
    return 0;
  }
  StatusOr<Scene> again = sceneFromJson(sceneToJson(*scene));
  if (!again.isOk() || !(*again == *scene)) std::abort();
  return 0;
}
