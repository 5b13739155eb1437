// The upload routes' documents (protocol/upload_requests.h): the attach body and the tus
// Upload-Metadata the catalog stores.
#include "patina/protocol/upload_requests.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace patina::protocol {
namespace {

using nlohmann::json;

std::string refusal(const json& body) {
  auto request = AttachRequest::fromJson(body);
  EXPECT_FALSE(request.isOk()) << body.dump();
  return request.isOk() ? std::string() : request.status().message();
}

TEST(AttachRequest, aMeshIsTheDefaultAndTakesItsFileName) {
  auto request = AttachRequest::fromJson({{"upload", "u1"}});
  ASSERT_TRUE(request.isOk()) << request.status().message();
  EXPECT_EQ(request->upload, "u1");
  EXPECT_EQ(request->as, AttachRequest::As::kMesh);
  EXPECT_EQ(request->meshFileName("igea.ply"), "igea.ply");
  EXPECT_EQ(request->meshFileName(""), "mesh");
  auto named = AttachRequest::fromJson({{"upload", "u1"}, {"as", "mesh"}, {"filename", "spot.obj"}});
  ASSERT_TRUE(named.isOk());
  EXPECT_EQ(named->meshFileName("igea.ply"), "spot.obj");
}

TEST(AttachRequest, aPhotoNeedsASafeName) {
  auto request = AttachRequest::fromJson({{"upload", "u1"}, {"as", "photo"}});
  ASSERT_TRUE(request.isOk());
  EXPECT_EQ(request->as, AttachRequest::As::kPhoto);
  EXPECT_EQ(*request->photoName("IMG_1.jpg"), "IMG_1.jpg");
  EXPECT_EQ(request->photoName(".hidden").status().message(),
            "attach.name: must be a file name of letters, digits, '.', '-', '_'");
  auto named = AttachRequest::fromJson({{"upload", "u1"}, {"as", "photo"}, {"name", "a b.jpg"}});
  ASSERT_TRUE(named.isOk());
  EXPECT_EQ(named->photoName("IMG_1.jpg").status().message(),
            "attach.name: must be a file name of letters, digits, '.', '-', '_'");
  EXPECT_EQ(AttachRequest::fromJson({{"upload", "u1"}, {"as", "cameras"}})->as, AttachRequest::As::kCameras);
}

TEST(AttachRequest, rejectsEachBadMemberNamingItsPath) {
  EXPECT_EQ(refusal({{"upload", 7}}), "attach.upload: must be an upload id");
  EXPECT_EQ(refusal({{"as", "mesh"}}), "attach.upload: must be an upload id");
  EXPECT_EQ(refusal({{"upload", "u"}, {"as", 5}}), "attach.as: must be a string");
  EXPECT_EQ(refusal({{"upload", "u"}, {"as", nullptr}}), "attach.as: must be a string");
  EXPECT_EQ(refusal({{"upload", "u"}, {"as", "texture"}}), "attach.as: must be one of mesh, photo, cameras");
  EXPECT_EQ(refusal({{"upload", "u"}, {"filename", 5}}), "attach.filename: must be a string");
  EXPECT_EQ(refusal({{"upload", "u"}, {"as", "photo"}, {"name", 5}}), "attach.name: must be a string");
  // A member that does not apply to the kind is not read (the body is open).
  EXPECT_TRUE(AttachRequest::fromJson({{"upload", "u"}, {"as", "photo"}, {"filename", 5}}).isOk());
  EXPECT_TRUE(AttachRequest::fromJson({{"upload", "u"}, {"note", "x"}}).isOk());
}

TEST(UploadMetadata, theFileNameIsTheLastSegmentWhenSafe) {
  EXPECT_EQ((UploadMetadata{{{"filename", "igea.ply"}}}).fileName(), "igea.ply");
  EXPECT_EQ((UploadMetadata{{{"filename", "../../etc/passwd"}}}).fileName(), "passwd");
  EXPECT_EQ((UploadMetadata{{{"filename", "a b.ply"}}}).fileName(), "upload");
  EXPECT_EQ((UploadMetadata{{{"filename", ""}}}).fileName(), "upload");
  EXPECT_EQ(UploadMetadata{}.fileName(), "upload");
}

TEST(UploadMetadata, roundTripsAndRejectsNonStrings) {
  const UploadMetadata metadata{{{"filename", "igea.ply"}, {"kind", "mesh"}}};
  EXPECT_EQ(metadata.toJsonText(), R"({"filename":"igea.ply","kind":"mesh"})");
  auto back = UploadMetadata::fromJson(metadata.toJson());
  ASSERT_TRUE(back.isOk()) << back.status().message();
  EXPECT_EQ(back->values, metadata.values);
  EXPECT_EQ(UploadMetadata::fromJson({{"size", 5}}).status().message(), "metadata.size: must be a string, got 5");
  EXPECT_EQ(UploadMetadata::fromJson({{"", "x"}}).status().message(), R"(metadata[""]: a key must not be empty)");
  EXPECT_EQ(UploadMetadata::fromJson(json::array()).status().message(), "metadata: must be an object, got []");
}

}  // namespace
}  // namespace patina::protocol
