// libFuzzer target: the MTL reader (the material libraries an OBJ names: newmtl + map_Kd).
#include <cstdlib>

#include "ingest/obj_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto r = patina::bake::readMtl(bytes, "fuzz.mtl");
  if (!r.isOk()) {
    if (r.status().message().rfind("fuzz.mtl: ", 0) != 0) std::abort();  // errors name the file
    return 0;
  }
  for (const auto& m : *r) {
    if (!m.map_kd.empty() && m.map_kd_line == 0) std::abort();
  }
  return 0;
}
