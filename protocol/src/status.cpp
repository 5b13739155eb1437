#include "patina/protocol/status.h"

#include <cstdio>
#include <cstdlib>

namespace patina::protocol {

const char* statusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid_argument";
    case StatusCode::kUnsupported: return "unsupported";
    case StatusCode::kNotFound: return "not_found";
    case StatusCode::kIoError: return "io_error";
    case StatusCode::kFailedPrecondition: return "failed_precondition";
    case StatusCode::kResourceExhausted: return "resource_exhausted";
    case StatusCode::kInternal: return "internal";
  }
  return "unknown";
}

std::string Status::toString() const {
  if (isOk()) return "ok";
  return std::string(statusCodeName(code_)) + ": " + message_;
}

void abortOnErrorValue(const Status& status) {
  std::fprintf(stderr, "StatusOr::value() called on an error: %s\n", status.toString().c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace patina::protocol
