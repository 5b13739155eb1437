// libFuzzer target for the streaming multipart/form-data reader (server/src/multipart_reader.h)
// and what PUT /api/models/{id}/cameras makes of its parts (protocol::cameraUploadFromFiles, then
// parseCameraUpload). The first byte picks the piece size the body is fed in and which parts are
// skipped; the rest is the body, boundary "b". Any bytes must give parts or a Status with a
// message, never a crash, and the reader must see the same parts and contents, and the same
// verdict, whether the body comes whole or in pieces.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "multipart_reader.h"
#include "patina/protocol/camera.h"

namespace {

struct Outcome {
  std::vector<std::pair<std::string, std::string>> files;  // (part name / filename, content kept)
  std::string error;                                       // "" when the body was accepted
  bool operator==(const Outcome&) const = default;
};

Outcome read(std::string_view body, std::size_t piece, unsigned skip_mask) {
  using patina::server::MultipartReader;
  Outcome out;
  MultipartReader reader(
      "b",
      [&](const MultipartReader::Part& part) -> patina::protocol::StatusOr<bool> {
        out.files.emplace_back(part.filename.empty() ? part.name : part.filename, std::string());
        return ((skip_mask >> (part.number % 8)) & 1u) == 0;
      },
      [&](std::string_view data) {
        out.files.back().second.append(data);
        return patina::protocol::Status::ok();
      });
  patina::protocol::Status st = patina::protocol::Status::ok();
  for (std::size_t at = 0; st.isOk() && at < body.size(); at += piece) st = reader.write(body.substr(at, piece));
  if (st.isOk()) st = reader.finish();
  if (!st.isOk()) {
    if (st.message().empty()) std::abort();
    out.error = st.message();
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view body(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::size_t piece = 1 + data[0] % 13;
  const unsigned skip_mask = data[0] >> 4;
  const Outcome whole = read(body, body.size() + 1, skip_mask);
  const Outcome pieces = read(body, piece, skip_mask);
  if (!(whole == pieces)) {
    std::cerr << "whole: " << whole.files.size() << " parts, error \"" << whole.error << "\"\npieces of " << piece
              << ": " << pieces.files.size() << " parts, error \"" << pieces.error << "\"\n";
    std::abort();
  }
  if (!whole.error.empty()) return 0;
  auto upload = patina::protocol::cameraUploadFromFiles(whole.files);
  if (!upload.isOk()) {
    if (upload.status().message().empty()) std::abort();
    return 0;
  }
  auto parsed = patina::protocol::parseCameraUpload(*upload, "cameras", [](std::string_view) {
    return std::optional<std::array<int, 2>>({{64, 48}});
  });
  if (!parsed.isOk() && parsed.status().message().empty()) std::abort();
  return 0;
}
