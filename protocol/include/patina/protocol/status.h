// Status and StatusOr<T>: the result of any function that reads untrusted input (uploads,
// chunk and camera parsers, JSON bodies). Such functions never assert on their input; they
// return a Status whose message names what failed, where and why
// (after Draco's Status/StatusOr and its *_RETURN_IF_ERROR macros).
#pragma once

#include <cassert>  // kept for the files that get assert() through this header
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace patina::protocol {

// Error classes. Each maps to one process exit code (bake-worker/README.md) and one HTTP status.
enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // malformed input: bad syntax, out-of-range value, inconsistent counts
  kUnsupported,         // well-formed but not something Patina reads (unknown format, property type)
  kNotFound,            // a named file, row or resource does not exist
  kIoError,             // the operating system failed a read or write
  kFailedPrecondition,  // state forbids the operation (e.g. a version already published)
  kResourceExhausted,   // a size or memory limit was hit
  kInternal,            // a bug: an internal invariant does not hold
};

// Returns a stable lower-case name for a code ("invalid_argument", ...), used in JSON errors.
const char* statusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }
  bool isOk() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid_argument: igea.ply: vertex 12: coordinate is NaN"
  std::string toString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status invalidArgument(std::string message) { return {StatusCode::kInvalidArgument, std::move(message)}; }
inline Status unsupported(std::string message) { return {StatusCode::kUnsupported, std::move(message)}; }
inline Status notFound(std::string message) { return {StatusCode::kNotFound, std::move(message)}; }
inline Status ioError(std::string message) { return {StatusCode::kIoError, std::move(message)}; }
inline Status failedPrecondition(std::string message) { return {StatusCode::kFailedPrecondition, std::move(message)}; }
inline Status resourceExhausted(std::string message) { return {StatusCode::kResourceExhausted, std::move(message)}; }
inline Status internalError(std::string message) { return {StatusCode::kInternal, std::move(message)}; }

// Writes "StatusOr::value() called on an error: <status.toString()>" to stderr and aborts: a
// caller that reads the value of a failed result is a bug, in every build type (NDEBUG too).
[[noreturn]] void abortOnErrorValue(const Status& status);

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  // An ok Status holds no value: it becomes kInternal, so the mistake surfaces as an error.
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT
    if (status_.isOk()) status_ = Status(StatusCode::kInternal, "StatusOr constructed from an ok Status");
  }
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT

  bool isOk() const { return status_.isOk(); }
  const Status& status() const { return status_; }
  // The value; aborts with the status's message when there is none (abortOnErrorValue).
  T& value() & {
    checkValue();
    return *value_;
  }
  const T& value() const& {
    checkValue();
    return *value_;
  }
  T&& value() && {
    checkValue();
    return std::move(*value_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  void checkValue() const {
    if (!status_.isOk()) abortOnErrorValue(status_);
  }

  Status status_;
  std::optional<T> value_;
};

}  // namespace patina::protocol

#define PATINA_CONCAT_INNER_(a, b) a##b
#define PATINA_CONCAT_(a, b) PATINA_CONCAT_INNER_(a, b)

// Returns the status from the enclosing function when `expr` is not ok.
#define PATINA_RETURN_IF_ERROR(expr)                    \
  do {                                                  \
    ::patina::protocol::Status patina_status_ = (expr); \
    if (!patina_status_.isOk()) return patina_status_;  \
  } while (false)

// `PATINA_ASSIGN_OR_RETURN(auto x, f());` declares x from f()'s value or returns its status.
#define PATINA_ASSIGN_OR_RETURN(lhs, expr) \
  PATINA_ASSIGN_OR_RETURN_IMPL_(PATINA_CONCAT_(patina_statusor_, __LINE__), lhs, expr)
#define PATINA_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                  \
  if (!tmp.isOk()) return tmp.status();               \
  lhs = std::move(tmp).value()
