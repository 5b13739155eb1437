// The streaming multipart/form-data reader (server/src/multipart_reader.h): what curl -F and
// browsers send, fed whole or cut anywhere, parts kept or skipped, and the malformed bodies it
// refuses with their exact messages.
#include "multipart_reader.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace patina::server {
namespace {

struct Received {
  std::vector<MultipartReader::Part> parts;
  std::vector<std::string> contents;  // of the parts kept, in order
};

// Reads `body` fed in pieces of `piece` bytes (0: whole); parts named "skip" are skipped.
protocol::StatusOr<Received> readBody(const std::string& body, std::size_t piece = 0,
                                      const std::string& boundary = "XyZ-42") {
  Received got;
  MultipartReader reader(
      boundary,
      [&](const MultipartReader::Part& part) -> protocol::StatusOr<bool> {
        got.parts.push_back(part);
        if (part.name == "skip") return false;
        got.contents.emplace_back();
        return true;
      },
      [&](std::string_view data) {
        got.contents.back().append(data);
        return protocol::Status::ok();
      });
  if (piece == 0) piece = body.size() + 1;
  for (std::size_t at = 0; at < body.size(); at += piece) {
    PATINA_RETURN_IF_ERROR(reader.write(std::string_view(body).substr(at, piece)));
  }
  PATINA_RETURN_IF_ERROR(reader.finish());
  return got;
}

// A body as curl -F writes it: a part per file, CRLF line ends, content that holds CRLFs, dashes
// and a near-boundary, and one part to skip.
const std::string kBody = "--XyZ-42\r\n"
                          "Content-Disposition: form-data; name=\"f\"; filename=\"sparse/0/cameras.txt\"\r\n"
                          "Content-Type: text/plain\r\n"
                          "\r\n"
                          "# Camera list\r\n1 PINHOLE 100 80 90 90 50 40\n--XyZ-4 not the boundary\r\n--\r\n"
                          "\r\n--XyZ-42\r\n"
                          "content-disposition: form-data; name=skip; filename=\"points3D.txt\"\r\n"
                          "\r\n"
                          "1 0 0 0 255 0 0 0.5\n"
                          "\r\n--XyZ-42   \r\n"
                          "Content-Disposition: form-data; name=\"images.txt\"\r\n"
                          "\r\n"
                          "\r\n--XyZ-42--\r\nepilogue, ignored\r\n";

TEST(MultipartReader, readsEveryPartWhetherFedWholeOrCutAnywhere) {
  for (std::size_t piece : {std::size_t{0}, std::size_t{1}, std::size_t{2}, std::size_t{3}, std::size_t{7},
                            std::size_t{11}, std::size_t{64}}) {
    auto got = readBody(kBody, piece);
    ASSERT_TRUE(got.isOk()) << "piece " << piece << ": " << got.status().toString();
    ASSERT_EQ(got->parts.size(), 3u) << piece;
    EXPECT_EQ(got->parts[0].number, 1u);
    EXPECT_EQ(got->parts[0].name, "f");
    EXPECT_EQ(got->parts[0].filename, "sparse/0/cameras.txt");
    EXPECT_EQ(got->parts[0].content_type, "text/plain");
    EXPECT_EQ(got->parts[1].name, "skip");
    EXPECT_EQ(got->parts[1].filename, "points3D.txt");
    EXPECT_EQ(got->parts[2].name, "images.txt");
    EXPECT_EQ(got->parts[2].filename, "");
    ASSERT_EQ(got->contents.size(), 2u) << "the skipped part is not handed over";
    EXPECT_EQ(got->contents[0], "# Camera list\r\n1 PINHOLE 100 80 90 90 50 40\n--XyZ-4 not the boundary\r\n--\r\n")
        << piece;
    EXPECT_EQ(got->contents[1], "") << piece;
  }
}

TEST(MultipartReader, ignoresThePreambleAndReadsQuotedParameters) {
  const std::string body =
      "This is the preamble.\r\n--b\r\n"
      "Content-Disposition: form-data ; NAME=\"a \\\"quoted\\\" name\";filename=\"c:\\\\dir\\\\list.txt\"\r\n\r\n"
      "x\r\n--b--";
  auto got = readBody(body, 0, "b");
  ASSERT_TRUE(got.isOk()) << got.status().toString();
  ASSERT_EQ(got->parts.size(), 1u);
  EXPECT_EQ(got->parts[0].name, "a \"quoted\" name");
  EXPECT_EQ(got->parts[0].filename, "c:\\dir\\list.txt");
  EXPECT_EQ(got->contents[0], "x");
}

TEST(MultipartReader, refusesMalformedBodiesNamingThePart) {
  auto message = [](const std::string& body) {
    auto got = readBody(body);
    return got.isOk() ? std::string("accepted") : got.status().message();
  };
  const std::string head = "--XyZ-42\r\nContent-Disposition: form-data; name=\"a\"\r\n\r\n";
  EXPECT_EQ(message(""), "multipart body: no part (no line --XyZ-42)");
  EXPECT_EQ(message("cameras.txt text sent raw"), "multipart body: no part (no line --XyZ-42)");
  EXPECT_EQ(message(head + "text, and the body stops"),
            "multipart body: part 1 is cut off (the body ends before the closing --XyZ-42--)");
  EXPECT_EQ(message(head + "x\r\n--XyZ-42"),
            "multipart body: part 1 is cut off (the body ends before the closing --XyZ-42--)");
  EXPECT_EQ(message(head + "x\r\n--XyZ-42junk\r\n"),
            "multipart body: after part 1, a boundary line is followed by \"junk\" (expected CRLF or --)");
  EXPECT_EQ(message("--XyZ-42\r\nContent-Type: text/plain\r\n\r\nx\r\n--XyZ-42--"),
            "multipart body: part 1: no Content-Disposition header");
  EXPECT_EQ(message("--XyZ-42\r\nContent-Disposition form-data\r\n\r\nx\r\n--XyZ-42--"),
            "multipart body: part 1: header line \"Content-Disposition form-data\" has no ':'");
  EXPECT_EQ(message("--XyZ-42\r\nContent-Disposition: attachment; name=a\r\n\r\nx\r\n--XyZ-42--"),
            "multipart body: part 1: Content-Disposition is \"attachment; name=a\" (expected form-data)");
  EXPECT_EQ(message("--XyZ-42\r\nContent-Disposition: form-data; filename=a\r\n\r\nx\r\n--XyZ-42--"),
            "multipart body: part 1: Content-Disposition has no name parameter");
  EXPECT_EQ(message("--XyZ-42\r\nContent-Disposition: form-data; name=\"a\r\n\r\nx\r\n--XyZ-42--"),
            "multipart body: part 1: Content-Disposition: parameter name has an unterminated quoted value");
  EXPECT_EQ(message("--XyZ-42\r\nContent-Disposition: form-data; name\r\n\r\nx\r\n--XyZ-42--"),
            "multipart body: part 1: Content-Disposition: parameter \"name\" has no value");
  EXPECT_EQ(message("--XyZ-42\r\n" + std::string(MultipartReader::kMaxHeaderBytes + 1, 'h')),
            "multipart body: part 1: headers over 16 KiB");
  std::string many;
  for (std::size_t i = 0; i <= MultipartReader::kMaxParts; ++i) {
    many += "--XyZ-42\r\nContent-Disposition: form-data; name=\"p\"\r\n\r\n\r\n";
  }
  EXPECT_EQ(message(many + "--XyZ-42--"), "multipart body: part 65: more than 64 parts");
}

TEST(MultipartReader, boundaryComesFromTheContentType) {
  EXPECT_EQ(
      MultipartReader::boundaryOf("multipart/form-data; boundary=------------------------d74496d66958873e").value(),
      "------------------------d74496d66958873e");
  EXPECT_EQ(MultipartReader::boundaryOf("Multipart/Form-Data;charset=utf-8; boundary=\"a b:c\"").value(), "a b:c");
  auto message = [](std::string_view type) {
    auto b = MultipartReader::boundaryOf(type);
    return b.isOk() ? std::string("accepted") : b.status().message();
  };
  EXPECT_EQ(message("multipart/form-data"), "Content-Type: multipart/form-data needs a boundary parameter");
  EXPECT_EQ(message("multipart/form-data; charset=utf-8"),
            "Content-Type: multipart/form-data needs a boundary parameter");
  EXPECT_EQ(message("multipart/mixed; boundary=x"),
            "Content-Type: expected multipart/form-data, got \"multipart/mixed\"");
  EXPECT_EQ(message("multipart/form-data; boundary=\"\""),
            "Content-Type: the boundary must be 1 to 70 printable ASCII characters (RFC 2046)");
  EXPECT_EQ(message("multipart/form-data; boundary=" + std::string(71, 'b')),
            "Content-Type: the boundary must be 1 to 70 printable ASCII characters (RFC 2046)");
}

}  // namespace
}  // namespace patina::server
