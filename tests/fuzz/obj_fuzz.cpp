// libFuzzer target: the OBJ reader, then the whole ingest over what it accepts.
#include "ingest/obj_reader.h"
#include "ingest_fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto r = patina::bake::readObj(bytes, "fuzz.obj");
  patina::bake::fuzz::checkParsed(r);
  if (r.isOk()) patina::bake::fuzz::checkIngest(bytes, "fuzz.obj");
  return 0;
}
