// Hot-spot images and layouts against a real server (issue 15 items 4 and 5): images are typed by
// their first bytes and size-limited, stored through the blob store and served immutable with the
// model; a layout that fails the schema is refused naming the JSON path and leaves the stored one.
#include "server_fixture.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

const std::string kPng = std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16) + std::string(100, '\x01');
const std::string kJpeg = std::string("\xff\xd8\xff\xe0\0\x10JFIF\0", 11) + std::string(100, '\x02');
const std::string kWebp = std::string("RIFF\x70\0\0\0WEBPVP8 ", 16) + std::string(100, '\x03');

class AnnotationRoutesTest : public ServerFixture {
 protected:
  HttpResult upload(const std::string& bytes, const std::string& type, const std::string& token) {
    std::map<std::string, std::string> h = {{"Content-Type", type}};
    if (!token.empty()) h["Authorization"] = "Bearer " + token;
    return httpRequest(server_.port(), http::verb::post, modelPath() + "/images", bytes, h);
  }
};

}  // namespace

TEST_F(AnnotationRoutesTest, imageUploadIsTypedByContentStoredAsABlobAndServedImmutable) {
  startServer();
  auto png = upload(kPng, "application/octet-stream", staff_);
  ASSERT_EQ(png.status, 201) << png.body;
  std::string sha = patina::catalog::sha256Hex(kPng);
  std::string url = modelPath() + "/images/" + sha + ".png";
  EXPECT_EQ(png.json()["image"]["url"], url);
  EXPECT_EQ(png.json()["image"]["sha256"], sha);
  EXPECT_EQ(png.json()["image"]["size"], kPng.size());
  EXPECT_EQ(png.json()["image"]["type"], "image/png");
  EXPECT_EQ(png.header("location"), url);
  EXPECT_TRUE(fs::exists(dir_.path() / "images" / std::to_string(model_) / (sha + ".png"))) << "a blob under DATA";
  auto served = get(url);
  ASSERT_EQ(served.status, 200);
  EXPECT_EQ(served.body, kPng);
  EXPECT_EQ(served.header("content-type"), "image/png");
  EXPECT_EQ(served.header("etag"), "\"" + sha + "\"");
  EXPECT_EQ(served.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(served.header("x-content-type-options"), "nosniff");
  EXPECT_EQ(get(url, {{"If-None-Match", served.header("etag")}}).status, 304);
  // The same bytes again: the same name (content-addressed).
  EXPECT_EQ(upload(kPng, "image/png", staff_).json()["image"]["url"], url);
  // JPEG and WebP, whatever Content-Type says.
  auto jpeg = upload(kJpeg, "image/png", staff_);
  ASSERT_EQ(jpeg.status, 201) << jpeg.body;
  EXPECT_EQ(jpeg.json()["image"]["type"], "image/jpeg");
  EXPECT_EQ(get(jpeg.json()["image"]["url"].get<std::string>()).header("content-type"), "image/jpeg");
  auto webp = upload(kWebp, "image/webp", staff_);
  ASSERT_EQ(webp.status, 201) << webp.body;
  EXPECT_EQ(webp.json()["image"]["type"], "image/webp");
  // An image hot spot shows it.
  json spot = {{"position", {0, 0, 1}}, {"title", "detail"}, {"kind", "image"}, {"target", url}};
  auto created = httpRequest(server_.port(), http::verb::post, modelPath() + "/hotspots", spot.dump(), staffJson());
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.json()["target"], url);
}

TEST_F(AnnotationRoutesTest, imageUploadRejectsNonImagesOversizedFilesAndLowerRoles) {
  startServer();
  for (const std::string& bytes : {std::string("plain text, not an image"), std::string("GIF89a\x01\0\x01\0", 10),
                                   std::string("\x89PNG", 4), std::string("RIFF\0\0\0\0WAVEfmt ", 16), std::string()}) {
    auto r = upload(bytes, "image/png", staff_);
    EXPECT_EQ(r.status, 400) << bytes;
    EXPECT_EQ(r.json()["error"]["message"], "image: not a PNG, JPEG or WebP file (by its first bytes)");
  }
  std::string oversized = kPng + std::string((8u << 20) - kPng.size() + 1, '\0');
  auto big = upload(oversized, "image/png", staff_);
  EXPECT_EQ(big.status, 413);
  EXPECT_EQ(big.json()["error"]["message"], "request body exceeds 8388608 bytes");
  std::string at_limit = kPng + std::string((8u << 20) - kPng.size(), '\0');
  EXPECT_EQ(upload(at_limit, "image/png", staff_).status, 201);
  EXPECT_EQ(upload(kPng, "image/png", viewer_).status, 403);
  EXPECT_EQ(upload(kPng, "image/png", "").status, 401);
  auto no_model = httpRequest(server_.port(), http::verb::post, "/api/models/99/images", kPng,
                              as(staff_, {{"Content-Type", "image/png"}}));
  EXPECT_EQ(no_model.status, 404);
  EXPECT_EQ(no_model.json()["error"]["message"], "model 99 not found");
  // Only uploaded images under their content names are served.
  std::string missing = std::string(64, '0') + ".png";
  auto absent = get(modelPath() + "/images/" + missing);
  EXPECT_EQ(absent.status, 404);
  EXPECT_EQ(absent.json()["error"]["message"], "image '" + missing + "' not found");
  EXPECT_EQ(get(modelPath() + "/images/patina.sqlite").status, 404);
  EXPECT_EQ(get(modelPath() + "/images/" + std::string(64, 'a') + ".gif").status, 404);
  // A private model's data, anonymously: as for a model that is not there (requireViewable).
  auto hidden = get("/api/models/" + std::to_string(hidden_) + "/images/" + missing);
  EXPECT_EQ(hidden.status, 404);
  EXPECT_EQ(hidden.json()["error"]["message"], "model " + std::to_string(hidden_) + " not found");
  // A hot-spot image target names an uploaded image or an http(s) URL, nothing else.
  json spot = {{"position", {0, 0, 1}}, {"title", "x"}, {"kind", "image"}, {"target", "/etc/passwd"}};
  auto bad = httpRequest(server_.port(), http::verb::post, modelPath() + "/hotspots", spot.dump(), staffJson());
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(bad.json()["error"]["message"], "hotspot.target: must be an http or https URL or an uploaded image "
                                            "(/api/models/{id}/images/{sha256}.png|jpg|webp)");
}

TEST_F(AnnotationRoutesTest, aLayoutFailingTheSchemaIs400NamingThePathAndLeavesTheStoredOne) {
  startServer();
  std::string url = modelPath() + "/layout";
  json layout = {{"version", 1},
                 {"title", "Minerva"},
                 {"controls", {{"stats", false}, {"hotspotList", true}}},
                 {"camera", {{"target", {0, 0, 0}}, {"distance", 2.5}, {"orientation", {0, 0, 0, 1}}}},
                 {"kiosk", {{"enabled", true}, {"idleResetSeconds", 30}}}};
  // No layout yet: ?default=1 answers the default document with the ETag of revision 0, which a
  // PUT may send as If-Match while nothing is stored.
  EXPECT_EQ(get(url).status, 404);
  auto fallback = get(url + "?default=1");
  ASSERT_EQ(fallback.status, 200);
  EXPECT_EQ(fallback.json(), json({{"version", 1}}));
  EXPECT_EQ(fallback.header("etag"), "\"l1-r0\"");
  auto first = httpRequest(server_.port(), http::verb::put, url, layout.dump(),
                           as(staff_, {{"Content-Type", "application/json"}, {"If-Match", "\"l1-r0\""}}));
  ASSERT_EQ(first.status, 200) << first.body;
  std::string etag = first.header("etag");
  EXPECT_EQ(etag, "\"l1-r1\"");
  auto stale = httpRequest(server_.port(), http::verb::put, url, layout.dump(),
                           as(staff_, {{"Content-Type", "application/json"}, {"If-Match", "\"l1-r0\""}}));
  EXPECT_EQ(stale.status, 412);
  EXPECT_EQ(get(url + "?default=1").header("etag"), etag) << "a stored layout is answered as it is";
  std::string stored = get(url).body;
  struct Case {
    json doc;
    std::string message;
  };
  for (const Case& c : std::vector<Case>{
           {{{"kiosk", {{"enabled", true}, {"idleResetSeconds", 2}}}},
            "layout.kiosk.idleResetSeconds: must be an integer in [5, 86400]"},
           {{{"controls", {{"stats", "no"}}}}, "layout.controls.stats: must be a boolean"},
           {{{"camera", {{"target", {0, 0}}, {"distance", 1}, {"orientation", {0, 0, 0, 1}}}}},
            "layout.camera.target: must be an array of 3 numbers"},
           {{{"background", "red"}}, "layout.background: must be a colour \"#rrggbb\""},
       }) {
    auto r = httpRequest(server_.port(), http::verb::put, url, c.doc.dump(),
                         as(staff_, {{"Content-Type", "application/json"}, {"If-Match", etag}}));
    EXPECT_EQ(r.status, 400) << c.doc.dump();
    EXPECT_EQ(r.json()["error"]["message"], c.message);
    auto after = get(url);
    EXPECT_EQ(after.body, stored) << "the stored layout is unchanged";
    EXPECT_EQ(after.header("etag"), etag);
  }
}
