// server/src/http_util.h: the helpers that read request bytes.
#include "http_util.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>

#include <nlohmann/json.hpp>

using namespace patina::server;

TEST(HttpUtil, parseRangeResolvesTheThreeForms) {
  ByteRange r;
  ASSERT_EQ(parseRange("bytes=0-9", 100, r), RangeResult::kSatisfiable);
  EXPECT_EQ(r.first, 0u);
  EXPECT_EQ(r.last, 9u);
  ASSERT_EQ(parseRange("bytes=90-", 100, r), RangeResult::kSatisfiable);
  EXPECT_EQ(r.first, 90u);
  EXPECT_EQ(r.last, 99u);
  ASSERT_EQ(parseRange("bytes=-10", 100, r), RangeResult::kSatisfiable);
  EXPECT_EQ(r.first, 90u);
  ASSERT_EQ(parseRange("bytes=50-500", 100, r), RangeResult::kSatisfiable);
  EXPECT_EQ(r.last, 99u) << "a last byte past the end is clamped";
}

TEST(HttpUtil, parseRangeRejectsUnsatisfiableAndIgnoresMalformed) {
  ByteRange r;
  EXPECT_EQ(parseRange("bytes=100-", 100, r), RangeResult::kUnsatisfiable);
  EXPECT_EQ(parseRange("bytes=-0", 100, r), RangeResult::kUnsatisfiable);
  EXPECT_EQ(parseRange("bytes=9-3", 100, r), RangeResult::kNone);
  EXPECT_EQ(parseRange("bytes=a-b", 100, r), RangeResult::kNone);
  EXPECT_EQ(parseRange("items=0-1", 100, r), RangeResult::kNone);
  EXPECT_EQ(parseRange("bytes=0-1,5-6", 100, r), RangeResult::kNone);
  EXPECT_EQ(parseRange("bytes=99999999999999999999-", 100, r), RangeResult::kNone);
}

TEST(HttpUtil, etagMatchesListsWildcardAndWeakForms) {
  EXPECT_TRUE(etagMatches("\"abc\"", "\"abc\""));
  EXPECT_TRUE(etagMatches("\"x\", \"abc\"", "\"abc\""));
  EXPECT_TRUE(etagMatches("W/\"abc\"", "\"abc\""));
  EXPECT_TRUE(etagMatches("*", "\"abc\""));
  EXPECT_FALSE(etagMatches("\"abcd\"", "\"abc\""));
  EXPECT_FALSE(etagMatches("", "\"abc\""));
}

TEST(HttpUtil, percentDecodeRejectsNulAndBadEscapes) {
  EXPECT_EQ(percentDecode("/%2e%2e/x", false), "/../x");
  EXPECT_EQ(percentDecode("a+b", true), "a b");
  EXPECT_EQ(percentDecode("a+b", false), "a+b");
  EXPECT_FALSE(percentDecode("/a%00b", false).has_value());
  EXPECT_FALSE(percentDecode("/a%zz", false).has_value());
  EXPECT_FALSE(percentDecode("/a%2", false).has_value());
}

TEST(HttpUtil, isValidUtf8RejectsOverlongsSurrogatesAndTruncation) {
  EXPECT_TRUE(isValidUtf8("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x8f\x9b"));
  EXPECT_FALSE(isValidUtf8("\xc0\xaf"));      // overlong '/'
  EXPECT_FALSE(isValidUtf8("\xed\xa0\x80"));  // surrogate
  EXPECT_FALSE(isValidUtf8("\xe2\x82"));      // truncated
  EXPECT_FALSE(isValidUtf8("\xff"));
  EXPECT_FALSE(isValidUtf8("\xf4\x90\x80\x80"));  // > U+10FFFF
}

TEST(HttpUtil, parseIdAcceptsOnlyPlainPositiveIntegers) {
  EXPECT_EQ(parseId("42"), 42);
  EXPECT_FALSE(parseId("0").has_value());
  EXPECT_FALSE(parseId("-1").has_value());
  EXPECT_FALSE(parseId("1 OR 1=1").has_value());
  EXPECT_FALSE(parseId("1'").has_value());
  EXPECT_FALSE(parseId("99999999999999999999").has_value());
  EXPECT_FALSE(parseId("").has_value());
}

TEST(HttpUtil, gzipRoundTripsThroughZlib) {
  std::string text(10000, 'a');
  std::string gz = gzipCompress(text);
  ASSERT_FALSE(gz.empty());
  EXPECT_LT(gz.size(), text.size() / 10);
  EXPECT_EQ(static_cast<unsigned char>(gz[0]), 0x1f);
  EXPECT_EQ(static_cast<unsigned char>(gz[1]), 0x8b);
  EXPECT_TRUE(acceptsGzip("gzip, deflate, br"));
  EXPECT_FALSE(acceptsGzip("gzip;q=0"));
  EXPECT_FALSE(acceptsGzip("identity"));
}

TEST(HttpUtil, mimeTypesOfTheWebClientFiles) {
  EXPECT_EQ(mimeTypeFor("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(mimeTypeFor("assets/app-1234.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(mimeTypeFor("draco_decoder.wasm"), "application/wasm");
  EXPECT_EQ(mimeTypeFor("style.CSS"), "text/css; charset=utf-8");
  EXPECT_EQ(mimeTypeFor("noext"), "application/octet-stream");
}

TEST(HttpUtil, jsonDepthWithinCountsArraysAndObjectsOutsideStrings) {
  EXPECT_TRUE(jsonDepthWithin("{}", 1));
  EXPECT_FALSE(jsonDepthWithin("{\"a\":[]}", 1));
  EXPECT_TRUE(jsonDepthWithin("{\"a\":[]}", 2));
  EXPECT_TRUE(jsonDepthWithin("[1,[2],[3],{\"b\":4}]", 2)) << "siblings do not add up";
  EXPECT_TRUE(jsonDepthWithin("{\"a\":\"[[[[{{{{\"}", 1)) << "brackets in strings are text";
  EXPECT_TRUE(jsonDepthWithin("{\"a\":\"\\\"[[[[\"}", 1)) << "an escaped quote does not end the string";
  EXPECT_FALSE(jsonDepthWithin(std::string(100000, '['), 64));
  EXPECT_TRUE(jsonDepthWithin(std::string(64, '[') + std::string(64, ']'), 64));
  EXPECT_FALSE(jsonDepthWithin(std::string(65, '[') + std::string(65, ']'), 64));
  EXPECT_TRUE(jsonDepthWithin("", 0));
}

// A full disk is 507 Insufficient Storage from either class a store's failure has (the blob
// store reports ENOSPC as resource_exhausted, an fsync as io_error, SQLite as its own text); a
// size limit stays 413.
TEST(HttpUtil, aFullDiskIs507AndASizeLimitStays413) {
  using patina::protocol::ioError;
  using patina::protocol::resourceExhausted;
  const std::string enospc = std::string("uploads/partial/put-1: cannot write: ") + std::strerror(ENOSPC);
  Response full = jsonError(resourceExhausted(enospc));
  EXPECT_EQ(full.result_int(), 507);
  EXPECT_EQ(nlohmann::json::parse(full.body())["error"]["code"], "insufficient_storage");
  EXPECT_EQ(nlohmann::json::parse(full.body())["error"]["message"], enospc);
  EXPECT_EQ(jsonError(ioError(std::string("cannot fsync: ") + std::strerror(EDQUOT))).result_int(), 507);
  EXPECT_EQ(jsonError(ioError("catalog: database or disk is full")).result_int(), 507);
  EXPECT_EQ(jsonError(resourceExhausted("upload exceeds the limit of 10 bytes")).result_int(), 413);
  EXPECT_EQ(jsonError(ioError("cannot open x")).result_int(), 500);
}

// The words of a full disk inside a message that quotes the caller (a field's name, a file's
// name) are not a full disk: the route fuzzer's input {"scenedatabase or disk is full": ...}
// was answered 507 where its field is unknown (400).
TEST(HttpUtil, theWordsOfAFullDiskInTheCallersInputAreNot507) {
  using patina::protocol::invalidArgument;
  using patina::protocol::ioError;
  using patina::protocol::notFound;
  EXPECT_EQ(jsonError(invalidArgument("model[\"scenedatabase or disk is full\"]: unknown field")).result_int(), 400);
  EXPECT_EQ(jsonError(invalidArgument(std::string("name: ") + std::strerror(ENOSPC))).result_int(), 400);
  EXPECT_EQ(jsonError(notFound(std::string("photos/") + std::strerror(EDQUOT))).result_int(), 404);
  EXPECT_EQ(
      jsonError(ioError(std::string("cannot open ") + std::strerror(ENOSPC) + ".ply: Permission denied")).result_int(),
      500);
}
