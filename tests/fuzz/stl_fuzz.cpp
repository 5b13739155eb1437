// libFuzzer target: both STL readers (ASCII when the bytes look like it, binary otherwise),
// then the whole ingest (sniffing and welding) over what they accept.
#include "ingest/stl_reader.h"
#include "ingest_fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto r = patina::bake::looksLikeAsciiStl(bytes) ? patina::bake::readAsciiStl(bytes, "fuzz.stl")
                                                  : patina::bake::readBinaryStl(bytes, "fuzz.stl");
  patina::bake::fuzz::checkParsed(r);
  if (r.isOk()) patina::bake::fuzz::checkIngest(bytes, "fuzz.stl");
  return 0;
}
