// Streaming multipart/form-data (RFC 7578; syntax of RFC 2046 §5.1.1). The reader keeps only
// what it has not consumed: a part's header block (at most kMaxHeaderBytes) or the last
// delimiter-length bytes of its content, which may be the start of the next delimiter.
#include "multipart_reader.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <utility>

namespace patina::server {
namespace {

using protocol::invalidArgument;
using protocol::Status;
using protocol::StatusOr;

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// A short, printable rendering of untrusted text for messages.
std::string printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 60)) {
    auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : '?';
  }
  if (text.size() > 60) out += "...";
  return out;
}

// `; key=value; key="quoted \" value"` after a header's first token: keys lower-cased. `what`
// names the header in messages.
StatusOr<std::map<std::string, std::string>> parseParameters(std::string_view rest, const std::string& what) {
  std::map<std::string, std::string> out;
  std::size_t i = 0;
  auto skipSpace = [&] {
    while (i < rest.size() && (rest[i] == ' ' || rest[i] == '\t')) ++i;
  };
  while (true) {
    skipSpace();
    if (i == rest.size()) return out;
    if (rest[i] != ';') return invalidArgument(what + ": expected ';' before \"" + printable(rest.substr(i)) + "\"");
    ++i;
    skipSpace();
    if (i == rest.size()) return out;  // a trailing ';'
    std::size_t key_end = i;
    while (key_end < rest.size() && rest[key_end] != '=' && rest[key_end] != ';' && rest[key_end] != ' ' &&
           rest[key_end] != '\t')
      ++key_end;
    const std::string key = lower(rest.substr(i, key_end - i));
    i = key_end;
    skipSpace();
    if (key.empty() || i == rest.size() || rest[i] != '=') {
      return invalidArgument(what + ": parameter \"" + printable(key) + "\" has no value");
    }
    ++i;
    skipSpace();
    std::string value;
    if (i < rest.size() && rest[i] == '"') {
      ++i;
      bool closed = false;
      while (i < rest.size()) {
        char c = rest[i++];
        if (c == '"') {
          closed = true;
          break;
        }
        if (c == '\\' && i < rest.size()) c = rest[i++];
        value += c;
      }
      if (!closed) {
        std::string message = what;
        message.append(": parameter ").append(key).append(" has an unterminated quoted value");
        return invalidArgument(message);
      }
    } else {
      std::size_t end = i;
      while (end < rest.size() && rest[end] != ';' && rest[end] != ' ' && rest[end] != '\t') ++end;
      value = std::string(rest.substr(i, end - i));
      i = end;
    }
    out[key] = std::move(value);
  }
}

}  // namespace

MultipartReader::MultipartReader(const std::string& boundary, PartHandler on_part, DataHandler on_data)
    : delimiter_("\r\n--" + boundary), on_part_(std::move(on_part)), on_data_(std::move(on_data)),
      // The first delimiter may open the body without the CRLF that precedes every other one.
      buffer_("\r\n") {}

StatusOr<std::string> MultipartReader::boundaryOf(std::string_view content_type) {
  const std::size_t semicolon = content_type.find(';');
  const std::string type = lower(trim(content_type.substr(0, semicolon)));
  if (type != "multipart/form-data") {
    return invalidArgument("Content-Type: expected multipart/form-data, got \"" + printable(type) + "\"");
  }
  if (semicolon == std::string_view::npos) {
    return invalidArgument("Content-Type: multipart/form-data needs a boundary parameter");
  }
  PATINA_ASSIGN_OR_RETURN(auto parameters, parseParameters(content_type.substr(semicolon), "Content-Type"));
  auto it = parameters.find("boundary");
  if (it == parameters.end()) return invalidArgument("Content-Type: multipart/form-data needs a boundary parameter");
  const std::string& boundary = it->second;
  const bool printable_ascii = std::all_of(boundary.begin(), boundary.end(), [](char c) {
    return static_cast<unsigned char>(c) >= 0x20 && static_cast<unsigned char>(c) < 0x7f;
  });
  if (boundary.empty() || boundary.size() > 70 || !printable_ascii) {
    return invalidArgument("Content-Type: the boundary must be 1 to 70 printable ASCII characters (RFC 2046)");
  }
  return boundary;
}

Status MultipartReader::write(std::string_view data) {
  buffer_.append(data);
  bool progressed = true;
  while (progressed) {
    progressed = false;
    PATINA_RETURN_IF_ERROR(step(progressed));
  }
  return Status::ok();
}

Status MultipartReader::finish() const {
  if (state_ == State::kDone) return Status::ok();
  if (parts_ == 0 && state_ == State::kPreamble) {
    return invalidArgument("multipart body: no part (no line --" + printable(delimiter_.substr(4)) + ")");
  }
  return invalidArgument("multipart body: part " + std::to_string(parts_) +
                         " is cut off (the body ends before the closing --" + printable(delimiter_.substr(4)) + "--)");
}

Status MultipartReader::emit(std::size_t count) {
  if (!keep_ || count == 0) return Status::ok();
  return on_data_(std::string_view(buffer_.data(), count));
}

Status MultipartReader::step(bool& progressed) {
  switch (state_) {
    case State::kPreamble: {
      // Text before the first delimiter is ignored (RFC 2046).
      const std::size_t at = buffer_.find(delimiter_);
      if (at == std::string::npos) {
        if (buffer_.size() >= delimiter_.size()) buffer_.erase(0, buffer_.size() - (delimiter_.size() - 1));
        return Status::ok();
      }
      buffer_.erase(0, at + delimiter_.size());
      state_ = State::kAfterDelimiter;
      progressed = true;
      return Status::ok();
    }
    case State::kAfterDelimiter: {
      if (buffer_.size() < 2) return Status::ok();
      if (buffer_.compare(0, 2, "--") == 0) {
        state_ = State::kDone;
        buffer_.clear();
        return Status::ok();
      }
      // Transport padding (spaces, tabs) may follow a delimiter before its CRLF.
      std::size_t i = 0;
      while (i < buffer_.size() && (buffer_[i] == ' ' || buffer_[i] == '\t')) ++i;
      if (i > 256) return invalidArgument("multipart body: a boundary line goes on past 256 spaces");
      if (i + 2 > buffer_.size()) return Status::ok();
      if (buffer_.compare(i, 2, "\r\n") != 0) {
        // The message quotes up to 20 bytes of the line, so it waits for them (or the line's end):
        // the same body says the same however it was cut into pieces.
        const std::size_t eol = buffer_.find("\r\n", i);
        if (eol == std::string::npos && buffer_.size() - i < 22) return Status::ok();
        const std::string rest = buffer_.substr(i, std::min<std::size_t>(eol == std::string::npos ? 20 : eol - i, 20));
        return invalidArgument("multipart body: after part " + std::to_string(parts_) +
                               ", a boundary line is followed by \"" + printable(rest) + "\" (expected CRLF or --)");
      }
      buffer_.erase(0, i + 2);
      state_ = State::kHeaders;
      progressed = true;
      return Status::ok();
    }
    case State::kHeaders: {
      std::string_view headers;
      std::size_t consumed = 0;
      if (buffer_.size() >= 2 && buffer_.compare(0, 2, "\r\n") == 0) {
        consumed = 2;  // no header at all
      } else {
        const std::size_t end = buffer_.find("\r\n\r\n");
        if (end == std::string::npos || end > kMaxHeaderBytes) {
          if (buffer_.size() > kMaxHeaderBytes) {
            return invalidArgument("multipart body: part " + std::to_string(parts_ + 1) + ": headers over " +
                                   std::to_string(kMaxHeaderBytes / 1024) + " KiB");
          }
          return Status::ok();
        }
        headers = std::string_view(buffer_).substr(0, end);
        consumed = end + 4;
      }
      PATINA_RETURN_IF_ERROR(startPart(headers));
      buffer_.erase(0, consumed);
      state_ = State::kBody;
      progressed = true;
      return Status::ok();
    }
    case State::kBody: {
      const std::size_t at = buffer_.find(delimiter_);
      if (at == std::string::npos) {
        // All but what may be the start of the delimiter.
        if (buffer_.size() >= delimiter_.size()) {
          const std::size_t safe = buffer_.size() - (delimiter_.size() - 1);
          PATINA_RETURN_IF_ERROR(emit(safe));
          buffer_.erase(0, safe);
        }
        return Status::ok();
      }
      PATINA_RETURN_IF_ERROR(emit(at));
      buffer_.erase(0, at + delimiter_.size());
      state_ = State::kAfterDelimiter;
      progressed = true;
      return Status::ok();
    }
    case State::kDone:
      buffer_.clear();  // the epilogue is ignored
      return Status::ok();
  }
  return Status::ok();
}

Status MultipartReader::startPart(std::string_view headers) {
  ++parts_;
  const std::string what = "multipart body: part " + std::to_string(parts_);
  if (parts_ > kMaxParts) return invalidArgument(what + ": more than " + std::to_string(kMaxParts) + " parts");
  Part part;
  part.number = parts_;
  bool disposition = false;
  while (!headers.empty()) {
    const std::size_t eol = headers.find("\r\n");
    const std::string_view line = headers.substr(0, eol);
    headers = eol == std::string_view::npos ? std::string_view() : headers.substr(eol + 2);
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) {
      return invalidArgument(what + ": header line \"" + printable(line) + "\" has no ':'");
    }
    const std::string name = lower(trim(line.substr(0, colon)));
    const std::string_view value = trim(line.substr(colon + 1));
    if (name == "content-type") {
      part.content_type = std::string(value);
    } else if (name == "content-disposition") {
      const std::size_t semicolon = value.find(';');
      if (lower(trim(value.substr(0, semicolon))) != "form-data") {
        return invalidArgument(what + ": Content-Disposition is \"" + printable(value) + "\" (expected form-data)");
      }
      std::map<std::string, std::string> parameters;
      if (semicolon != std::string_view::npos) {
        PATINA_ASSIGN_OR_RETURN(parameters, parseParameters(value.substr(semicolon), what + ": Content-Disposition"));
      }
      if (!parameters.count("name")) return invalidArgument(what + ": Content-Disposition has no name parameter");
      part.name = parameters["name"];
      part.filename = parameters.count("filename") ? parameters["filename"] : "";
      disposition = true;
    }
  }
  if (!disposition) return invalidArgument(what + ": no Content-Disposition header");
  PATINA_ASSIGN_OR_RETURN(keep_, on_part_(part));
  return Status::ok();
}

}  // namespace patina::server
