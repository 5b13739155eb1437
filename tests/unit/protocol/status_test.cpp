#include "patina/protocol/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace patina::protocol {
namespace {

TEST(Status, defaultIsOk) {
  Status s;
  EXPECT_TRUE(s.isOk());
  EXPECT_EQ(s.code(), StatusCode::kOk);
  EXPECT_EQ(s.toString(), "ok");
}

TEST(Status, toStringPrefixesTheCodeName) {
  EXPECT_EQ(invalidArgument("igea.ply: vertex 12: coordinate is NaN").toString(),
            "invalid_argument: igea.ply: vertex 12: coordinate is NaN");
  EXPECT_EQ(unsupported("x").toString(), "unsupported: x");
  EXPECT_EQ(notFound("x").toString(), "not_found: x");
  EXPECT_EQ(ioError("x").toString(), "io_error: x");
  EXPECT_EQ(failedPrecondition("x").toString(), "failed_precondition: x");
  EXPECT_EQ(resourceExhausted("x").toString(), "resource_exhausted: x");
  EXPECT_EQ(internalError("x").toString(), "internal: x");
}

TEST(Status, everyCodeHasADistinctName) {
  const StatusCode codes[] = {
      StatusCode::kOk,      StatusCode::kInvalidArgument,    StatusCode::kUnsupported,       StatusCode::kNotFound,
      StatusCode::kIoError, StatusCode::kFailedPrecondition, StatusCode::kResourceExhausted, StatusCode::kInternal};
  for (StatusCode a : codes) {
    for (StatusCode b : codes) {
      if (a != b) EXPECT_STRNE(statusCodeName(a), statusCodeName(b));
    }
  }
}

StatusOr<int> half(int v) {
  if (v % 2 != 0) return invalidArgument("odd: " + std::to_string(v));
  return v / 2;
}

StatusOr<int> quarter(int v) {
  PATINA_ASSIGN_OR_RETURN(int h, half(v));
  PATINA_ASSIGN_OR_RETURN(int q, half(h));
  return q;
}

Status checkEven(int v) {
  PATINA_RETURN_IF_ERROR(half(v).status());
  return Status::ok();
}

TEST(StatusOr, holdsAValueOrAStatus) {
  StatusOr<int> ok = half(8);
  ASSERT_TRUE(ok.isOk());
  EXPECT_EQ(*ok, 4);
  StatusOr<int> bad = half(3);
  ASSERT_FALSE(bad.isOk());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message(), "odd: 3");
}

TEST(StatusOr, assignOrReturnPropagatesTheFirstError) {
  EXPECT_EQ(*quarter(12), 3);
  EXPECT_EQ(quarter(6).status().message(), "odd: 3");
  EXPECT_EQ(quarter(5).status().message(), "odd: 5");
}

TEST(StatusOr, returnIfErrorPropagates) {
  EXPECT_TRUE(checkEven(2).isOk());
  EXPECT_EQ(checkEven(7).message(), "odd: 7");
}

TEST(StatusOr, movesOutMoveOnlyValues) {
  StatusOr<std::unique_ptr<int>> p = std::make_unique<int>(5);
  ASSERT_TRUE(p.isOk());
  std::unique_ptr<int> taken = std::move(p).value();
  EXPECT_EQ(*taken, 5);
}

// Reading the value of an error is a bug the process must not survive, whatever the build type
// (this binary is built RelWithDebInfo, NDEBUG on: an assert() would let it through).
TEST(StatusOrDeathTest, valueOfAnErrorAbortsWithTheMessage) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const StatusOr<int> bad = half(3);
  EXPECT_DEATH((void)bad.value(), "StatusOr::value\\(\\) called on an error: invalid_argument: odd: 3");
  StatusOr<std::string> moved = invalidArgument("scene.json: line 2: unexpected '}'");
  EXPECT_DEATH((void)std::move(moved).value(),
               "StatusOr::value\\(\\) called on an error: invalid_argument: scene.json: line 2: unexpected '.'");
  StatusOr<std::string> deref = notFound("model 7");
  EXPECT_DEATH((void)deref->size(), "called on an error: not_found: model 7");
}

TEST(StatusOr, anOkStatusWithoutAValueBecomesAnInternalError) {
  const StatusOr<int> none = Status::ok();
  ASSERT_FALSE(none.isOk());
  EXPECT_EQ(none.status().code(), StatusCode::kInternal);
  EXPECT_EQ(none.status().message(), "StatusOr constructed from an ok Status");
}

}  // namespace
}  // namespace patina::protocol
