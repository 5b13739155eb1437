// libFuzzer target: the PLY reader, then the whole ingest over what it accepts.
#include "ingest/ply_reader.h"
#include "ingest_fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto r = patina::bake::readPly(bytes, "fuzz.ply");
  patina::bake::fuzz::checkParsed(r);
  if (r.isOk()) patina::bake::fuzz::checkIngest(bytes, "fuzz.ply");
  return 0;
}
