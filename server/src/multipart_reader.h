// A streaming reader of multipart/form-data request bodies (RFC 7578 over the multipart syntax of
// RFC 2046 §5.1), for uploads that send several files in one request (PUT
// /api/models/{id}/cameras with a COLMAP model's files). The body is fed in pieces as it arrives;
// each part's headers are parsed at its start and the caller says whether it wants the part's
// content, which is then handed over piece by piece — a part it skips costs no memory, whatever
// its size. Safe for untrusted input: a malformed body is invalidArgument naming what is wrong and
// the part (counted from 1), never an assert.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>

#include "patina/protocol/status.h"

namespace patina::server {

class MultipartReader {
 public:
  struct Part {
    std::size_t number = 0;    // 1-based, in body order
    std::string name;          // Content-Disposition name="…"
    std::string filename;      // Content-Disposition filename="…", as sent (may hold a path); "" if absent
    std::string content_type;  // Content-Type of the part, "" if absent
  };
  // Called at the start of each part: true to receive its content through DataHandler, false to
  // skip it; an error stops the reader with that error.
  using PartHandler = std::function<protocol::StatusOr<bool>(const Part&)>;
  // A piece of the current part's content (pieces in order; a part may come in many).
  using DataHandler = std::function<protocol::Status(std::string_view)>;

  // Limits on what the reader buffers: one part's header block, the parts of one body.
  static constexpr std::size_t kMaxHeaderBytes = 16 * 1024;
  static constexpr std::size_t kMaxParts = 64;

  // `boundary` as boundaryOf returns it.
  MultipartReader(const std::string& boundary, PartHandler on_part, DataHandler on_data);

  // The boundary parameter of a multipart/form-data Content-Type (1 to 70 characters, quoted or
  // not), or invalidArgument when the type is not multipart/form-data or has no valid boundary.
  static protocol::StatusOr<std::string> boundaryOf(std::string_view content_type);

  // The next bytes of the body.
  protocol::Status write(std::string_view data);
  // The body ended: ok only when the closing delimiter ("--boundary--") was read.
  protocol::Status finish() const;

 private:
  enum class State { kPreamble, kAfterDelimiter, kHeaders, kBody, kDone };
  protocol::Status step(bool& progressed);
  protocol::Status startPart(std::string_view headers);
  protocol::Status emit(std::size_t count);

  std::string delimiter_;  // "\r\n--" + boundary
  PartHandler on_part_;
  DataHandler on_data_;
  std::string buffer_;  // bytes received and not yet consumed
  State state_ = State::kPreamble;
  std::size_t parts_ = 0;
  bool keep_ = false;  // the current part's content goes to on_data_
};

}  // namespace patina::server
