// Uploads: whole-file PUTs of a model's mesh, photos, cameras and sky probes (hashed while
// streamed), the list and removal of its sky probes, the tus 1.0 uploads (core + creation +
// termination) and POST /api/models/{id}/attach of a tus upload to a model.
#include <boost/beast/core/detail/base64.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "multipart_reader.h"
#include "patina/protocol/camera.h"
#include "patina/protocol/scan_archive.h"
#include "patina/protocol/upload_requests.h"
#include "patina/skyprobe/probe_image.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"
#include "upload_store.h"

namespace patina::server {

namespace fs = std::filesystem;

namespace {

StatusOr<catalog::Job> attachMesh(ServerContext& server, const catalog::Model& model, const std::string& sha256,
                                  std::uint64_t size, const std::string& filename) {
  protocol::JobInputs inputs = modelInputs(model);
  inputs.mesh = protocol::UploadRef{sha256, size, filename};
  PATINA_RETURN_IF_ERROR(server.catalog->setModelInputs(model.id, inputs.toJsonText()));
  PATINA_ASSIGN_OR_RETURN(catalog::Model updated, server.catalog->model(model.id));
  return enqueueBake(server, updated);
}

constexpr std::size_t kMaxCamerasBytes = std::size_t{64} << 20;

// A camera registration is checked when it arrives, not at bake time (issue 17): Patina JSON or
// a COLMAP / Bundler envelope (protocol::parseCameraUpload); invalidArgument naming the file
// inside it and the line. Bundler's image sizes come from the photos' headers at bake time, so
// any size passes here. Returns what the 201 says: the format, the number of cameras, the
// photos they name, present among the model's photos or missing, and the model's photos no
// camera names (extra: the colour bake fails on them until a registration names them).
StatusOr<json> checkRegistration(const catalog::Model& model, std::string_view text) {
  PATINA_ASSIGN_OR_RETURN(protocol::CameraUpload parsed,
                          protocol::parseCameraUpload(text, "cameras", [](std::string_view) {
                            return std::optional<std::array<int, 2>>({{1, 1}});
                          }));
  const protocol::JobInputs inputs = modelInputs(model);
  json present = json::array(), missing = json::array(), extra = json::array();
  std::set<std::string> named;
  for (const protocol::Camera& camera : parsed.rig.cameras) {
    const std::string file = fs::path(camera.image).filename().string();
    named.insert(camera.image);
    named.insert(file);
    (inputs.photos.count(camera.image) || inputs.photos.count(file) ? present : missing).push_back(camera.image);
  }
  for (const auto& [photo, sha256] : inputs.photos) {
    if (!named.count(photo)) extra.push_back(photo);
  }
  return json{{"format", parsed.format},
              {"cameras", parsed.rig.cameras.size()},
              {"photos", {{"present", present}, {"missing", missing}, {"extra", extra}}}};
}

// A sky probe is checked when it arrives (issue 18 item 6) with the reader encodeSky uses
// (skyprobe/probe_image.h): OpenImageIO reads files, so the body is also written to a temporary
// file named like the probe (its extension picks the format), removed once checked.
class ProbeCheckFile {
 public:
  explicit ProbeCheckFile(const std::string& name) {
    std::random_device random;
    const std::string tag = std::to_string(random()) + std::to_string(random());
    path_ = fs::temp_directory_path() / ("patina-probe-" + tag + "-" + name);
    out_.open(path_, std::ios::binary | std::ios::trunc);
  }
  ~ProbeCheckFile() {
    out_.close();
    std::error_code ec;
    fs::remove(path_, ec);
  }
  ProbeCheckFile(const ProbeCheckFile&) = delete;
  ProbeCheckFile& operator=(const ProbeCheckFile&) = delete;

  Status write(const char* data, std::size_t size) {
    out_.write(data, static_cast<std::streamsize>(size));
    if (!out_) return protocol::ioError("cannot write the probe's temporary file " + path_.string());
    return Status::ok();
  }
  // The probe as read back, or why it is refused: every refusal is a 400 naming `name` (a file
  // OpenImageIO does not read is as bad a probe as one with NaN pixels).
  StatusOr<skyprobe::ProbeImage> check(const std::string& name) {
    out_.close();
    if (out_.fail()) return protocol::ioError("cannot write the probe's temporary file " + path_.string());
    auto probe = skyprobe::readProbeImage(path_, skyprobe::kMaxProbePixels, name);
    if (!probe.isOk() && probe.status().code() == protocol::StatusCode::kUnsupported) {
      return protocol::invalidArgument(probe.status().message());
    }
    return probe;
  }

 private:
  fs::path path_;
  std::ofstream out_;
};

// A mesh upload that is a ZIP (a scan of several files, issue 16) is checked when it ends with
// the worker's own rules (protocol/scan_archive.h: traversal names, symlinks, zip-bomb limits,
// exactly one mesh), so a bad archive is a 400 naming the entry and nothing is stored. The body
// is copied to a temporary file as it streams, only once its first bytes say "ZIP".
class ScanZipCheck {
 public:
  ~ScanZipCheck() {
    out_.close();
    std::error_code ec;
    if (!path_.empty()) fs::remove(path_, ec);
  }
  ScanZipCheck() = default;
  ScanZipCheck(const ScanZipCheck&) = delete;
  ScanZipCheck& operator=(const ScanZipCheck&) = delete;

  Status write(const char* data, std::size_t size) {
    if (!decided_) {
      head_.append(data, size);  // the first bytes, until there are 4 to sniff
      if (head_.size() < 4) return Status::ok();
      decided_ = true;
      if (!protocol::looksLikeZip(head_)) return Status::ok();
      std::random_device random;
      path_ =
          fs::temp_directory_path() / ("patina-scan-" + std::to_string(random()) + std::to_string(random()) + ".zip");
      out_.open(path_, std::ios::binary | std::ios::trunc);
      out_.write(head_.data(), static_cast<std::streamsize>(head_.size()));
      head_.clear();
    } else if (!path_.empty()) {
      out_.write(data, static_cast<std::streamsize>(size));
    }
    if (!path_.empty() && !out_)
      return protocol::ioError("cannot write the archive's temporary file " + path_.string());
    return Status::ok();
  }

  // OK when the upload is no ZIP, or a ZIP that passes; else invalidArgument naming the entry.
  Status check(const std::string& name) {
    if (path_.empty()) return Status::ok();
    out_.close();
    if (out_.fail()) return protocol::ioError("cannot write the archive's temporary file " + path_.string());
    return checkFile(path_, name);
  }

  static Status checkFile(const fs::path& file, const std::string& name) {
    PATINA_ASSIGN_OR_RETURN(auto entries, protocol::checkScanArchive(file, name));
    return protocol::scanArchiveMesh(entries, name).status();
  }

 private:
  bool decided_ = false;
  std::string head_;
  fs::path path_;
  std::ofstream out_;
};

// ---------------------------------------------------------------------------------------------
// Streamed bodies

// PUT of a whole file: hashed while streamed, then attached to the model.
class PutUploadSink : public BodySink {
 public:
  enum class Kind { kMesh, kPhoto, kCameras, kProbe, kScanFile };
  PutUploadSink(std::unique_ptr<StreamingUpload> upload, Kind kind, std::int64_t model_id, std::string name,
                std::string probe_time = "")
      : upload_(std::move(upload)), kind_(kind), model_id_(model_id), name_(std::move(name)),
        probe_time_(std::move(probe_time)) {
    if (kind_ == Kind::kProbe) probe_file_ = std::make_unique<ProbeCheckFile>(name_);
  }

  Status write(const char* data, std::size_t size) override {
    if (kind_ == Kind::kCameras) {
      // A registration is parsed at upload (below): it is text of at most kMaxCamerasBytes.
      if (text_.size() + size > kMaxCamerasBytes) {
        return protocol::resourceExhausted("a camera registration is at most " +
                                           std::to_string(kMaxCamerasBytes >> 20) + " MiB");
      }
      text_.append(data, size);
    }
    if (probe_file_) PATINA_RETURN_IF_ERROR(probe_file_->write(data, size));
    if (kind_ == Kind::kMesh) PATINA_RETURN_IF_ERROR(zip_check_.write(data, size));
    return upload_->write(data, size);
  }
  void abort() override { upload_->abort(); }

  Response finish(RequestContext& ctx) override {
    ServerContext& server = ctx.server;
    if (upload_->size() == 0) {
      upload_->abort();
      return jsonError(http::status::bad_request, "invalid_argument", "upload is empty");
    }
    json registration;
    if (kind_ == Kind::kCameras) {
      PATINA_TRY_HTTP(auto model, server.catalog->model(model_id_));
      auto checked = checkRegistration(model, text_);
      if (!checked.isOk()) {
        upload_->abort();
        return jsonError(checked.status());
      }
      registration = std::move(checked).value();
      name_ = "cameras.json";  // what the worker reads: the registration as uploaded (JSON)
    }
    if (kind_ == Kind::kMesh) {
      Status archive = zip_check_.check(name_);
      if (!archive.isOk()) {
        upload_->abort();
        return jsonError(archive);
      }
    }
    json probe;
    if (kind_ == Kind::kProbe) {
      auto checked = probe_file_->check(name_);
      probe_file_.reset();
      if (!checked.isOk()) {
        upload_->abort();
        return jsonError(checked.status());
      }
      probe = {{"name", name_}, {"time", probe_time_}, {"width", checked->width}, {"height", checked->height}};
    }
    Status committed = upload_->commit();
    if (!committed.isOk()) return jsonError(committed);
    auto recorded =
        server.catalog->recordCompleteUpload(upload_->sha256(), static_cast<std::int64_t>(upload_->size()), name_);
    if (!recorded.isOk()) return jsonError(recorded.status());
    auto model = server.catalog->model(model_id_);
    if (!model.isOk()) return jsonError(model.status());
    json upload = {{"id", recorded->id}, {"sha256", upload_->sha256()}, {"size", upload_->size()}};
    if (kind_ == Kind::kMesh) {
      auto job = attachMesh(server, *model, upload_->sha256(), upload_->size(), name_);
      if (!job.isOk()) return jsonError(job.status());
      return jsonResponse(http::status::accepted, {{"job", job->id}, {"upload", upload}});
    }
    protocol::JobInputs inputs = modelInputs(*model);
    if (kind_ == Kind::kPhoto) {
      inputs.photos[name_] = upload_->sha256();
    } else if (kind_ == Kind::kScanFile) {
      inputs.scan_files[name_] = upload_->sha256();
    } else if (kind_ == Kind::kProbe) {
      inputs.probes[name_] = protocol::SkyProbeRef{upload_->sha256(), probe_time_};
    } else {
      inputs.cameras = protocol::UploadRef{upload_->sha256(), std::nullopt, name_};
    }
    Status st = server.catalog->setModelInputs(model_id_, inputs.toJsonText());
    if (!st.isOk()) return jsonError(st);
    json body = {{"upload", upload}};
    if (kind_ == Kind::kCameras) body["registration"] = registration;
    if (kind_ == Kind::kProbe) body["probe"] = probe;
    return jsonResponse(http::status::created, body);
  }

 private:
  std::unique_ptr<StreamingUpload> upload_;
  Kind kind_;
  std::int64_t model_id_;
  std::string name_;
  std::string probe_time_;                      // a sky probe's local time, from its name
  std::unique_ptr<ProbeCheckFile> probe_file_;  // a sky probe's bytes, to check them
  std::string text_;                            // a camera registration's bytes
  ScanZipCheck zip_check_;                      // a mesh that is a ZIP: its copy, to check
};

// PUT /cameras as multipart/form-data: a COLMAP model or a Bundler pair sent as its own files, one
// part each, known by its file name (`curl -F f=@sparse/0/cameras.txt -F f=@sparse/0/images.txt`;
// the part's name when it has no file name). The parts become the envelope parseCameraUpload
// reads (protocol::cameraUploadFromFiles), which is what is checked and stored, as if it had been
// sent; points3D.txt, not read and often most of the body, is skipped as it streams.
class CameraPartsSink : public BodySink {
 public:
  CameraPartsSink(std::unique_ptr<PutUploadSink> stored, const std::string& boundary, std::uint64_t body_limit)
      : stored_(std::move(stored)), body_limit_(body_limit),
        reader_(
            boundary, [this](const MultipartReader::Part& part) { return onPart(part); },
            [this](std::string_view data) { return onData(data); }) {}

  Status write(const char* data, std::size_t size) override {
    // What a PUT may send, skipped parts included.
    body_ += size;
    if (body_ > body_limit_) {
      return protocol::resourceExhausted("upload exceeds the limit of " + std::to_string(body_limit_) + " bytes");
    }
    return reader_.write(std::string_view(data, size));
  }
  void abort() override { stored_->abort(); }

  Response finish(RequestContext& ctx) override {
    Status ended = reader_.finish();
    auto envelope = ended.isOk() ? protocol::cameraUploadFromFiles(files_) : StatusOr<std::string>(ended);
    if (!envelope.isOk()) {
      stored_->abort();
      return jsonError(envelope.status());
    }
    Status written = stored_->write(envelope->data(), envelope->size());
    if (!written.isOk()) {
      stored_->abort();
      return jsonError(written);
    }
    return stored_->finish(ctx);
  }

 private:
  StatusOr<bool> onPart(const MultipartReader::Part& part) {
    // A file name may come with the client's folders (sparse/0/cameras.txt): its last component.
    std::string name = part.filename.empty() ? part.name : part.filename;
    const std::size_t slash = name.find_last_of("/\\");
    if (slash != std::string::npos) name.erase(0, slash + 1);
    files_.emplace_back(name, std::string());
    return name != "points3D.txt";
  }
  Status onData(std::string_view data) {
    received_ += data.size();
    if (received_ > kMaxCamerasBytes) {
      return protocol::resourceExhausted("a camera registration is at most " + std::to_string(kMaxCamerasBytes >> 20) +
                                         " MiB (points3D.txt aside)");
    }
    files_.back().second.append(data);
    return Status::ok();
  }

  std::unique_ptr<PutUploadSink> stored_;
  std::uint64_t body_limit_;
  std::uint64_t body_ = 0;
  MultipartReader reader_;
  std::vector<std::pair<std::string, std::string>> files_;  // by file name, in body order
  std::size_t received_ = 0;                                // bytes kept, over all parts
};

// A tus PATCH: appends to the upload's pending blob at the stored offset; the catalog offset
// follows the bytes stored (every 4 MiB, synced, and at the end or on abort), so a killed server
// resumes from there, on any server sharing the blob store.
class TusPatchSink : public BodySink {
 public:
  TusPatchSink(ServerContext& server, catalog::Upload upload, std::unique_ptr<blobstore::PendingWriter> writer)
      : server_(server), upload_(std::move(upload)), writer_(std::move(writer)), offset_(upload_.offset),
        recorded_(upload_.offset) {}
  ~TusPatchSink() override {
    if (writer_) abort();
  }

  Status write(const char* data, std::size_t size) override {
    if (static_cast<std::int64_t>(offset_ + size) > upload_.length) {
      return protocol::invalidArgument("PATCH goes past Upload-Length " + std::to_string(upload_.length));
    }
    PATINA_RETURN_IF_ERROR(writer_->write(data, size));
    offset_ += size;
    if (offset_ - recorded_ >= (4u << 20)) return record();
    return Status::ok();
  }

  void abort() override {
    if (!writer_) return;
    (void)record();
    writer_.reset();
  }

  Response finish(RequestContext& ctx) override {
    Status st = record();
    writer_.reset();
    if (!st.isOk()) return jsonError(st);
    Response res{http::status::no_content, 11};
    if (static_cast<std::int64_t>(offset_) == upload_.length) {
      auto sha = completePartialUpload(*server_.blobs, upload_.id);
      if (!sha.isOk()) return jsonError(sha.status());
      Status done = server_.catalog->completeUpload(upload_.id, *sha);
      if (!done.isOk()) return jsonError(done);
    }
    res.set("Tus-Resumable", "1.0.0");
    res.set("Upload-Offset", std::to_string(offset_));
    (void)ctx;
    return res;
  }

 private:
  Status record() {
    if (offset_ == recorded_) return Status::ok();
    PATINA_RETURN_IF_ERROR(writer_->sync());
    Status st = server_.catalog->advanceUpload(upload_.id, static_cast<std::int64_t>(recorded_),
                                               static_cast<std::int64_t>(offset_));
    if (st.isOk()) recorded_ = offset_;
    return st;
  }

  ServerContext& server_;
  catalog::Upload upload_;
  std::unique_ptr<blobstore::PendingWriter> writer_;
  std::uint64_t offset_;
  std::uint64_t recorded_;
};

Response tusHeaders(Response res) {
  res.set("Tus-Resumable", "1.0.0");
  return res;
}

std::optional<Response> requireTus(const RequestContext& ctx) {
  if (ctx.header["Tus-Resumable"] != "1.0.0") {
    Response res =
        jsonError(http::status::precondition_failed, "failed_precondition", "Tus-Resumable: 1.0.0 is required");
    res.set("Tus-Version", "1.0.0");
    return res;
  }
  return std::nullopt;
}

Response attachUpload(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(protocol::AttachRequest request, protocol::AttachRequest::fromJson(doc));
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(request.upload));
  if (upload.state != "complete") {
    return jsonError(protocol::failedPrecondition("upload " + upload.id + " is not complete"));
  }
  json out = {{"upload", {{"id", upload.id}, {"sha256", upload.sha256}, {"size", upload.length}}}};
  using As = protocol::AttachRequest::As;
  if (request.as == As::kMesh) {
    // A tus upload of a ZIP scan is checked when attached (it is stored already; a bad one is
    // not attached).
    {
      PATINA_TRY_HTTP(auto reader, ctx.server.blobs->open(uploadKey(upload.sha256)));
      PATINA_TRY_HTTP(std::string head, reader->read(0, std::min<std::uint64_t>(4, reader->size())));
      if (protocol::looksLikeZip(head)) {
        const std::string zip_name = request.meshFileName(upload.filename);
        std::optional<fs::path> local = ctx.server.blobs->localPath(uploadKey(upload.sha256));
        ScanZipCheck copy;
        if (!local) {
          constexpr std::uint64_t kBlock = 1u << 20;
          for (std::uint64_t at = 0; at < reader->size(); at += kBlock) {
            PATINA_TRY_HTTP(std::string bytes, reader->read(at, std::min(kBlock, reader->size() - at)));
            Status written = copy.write(bytes.data(), bytes.size());
            if (!written.isOk()) return jsonError(written);
          }
          Status checked = copy.check(zip_name);
          if (!checked.isOk()) return jsonError(checked);
        } else {
          Status checked = ScanZipCheck::checkFile(*local, zip_name);
          if (!checked.isOk()) return jsonError(checked);
        }
      }
    }
    PATINA_TRY_HTTP(auto job, attachMesh(ctx.server, model, upload.sha256, static_cast<std::uint64_t>(upload.length),
                                         request.meshFileName(upload.filename)));
    out["job"] = job.id;
    return jsonResponse(http::status::accepted, out);
  }
  protocol::JobInputs inputs = modelInputs(model);
  if (request.as == As::kPhoto) {
    PATINA_TRY_HTTP(std::string name, request.photoName(upload.filename));
    inputs.photos[name] = upload.sha256;
  } else {
    if (static_cast<std::uint64_t>(upload.length) > kMaxCamerasBytes) {
      return jsonError(protocol::resourceExhausted("a camera registration is at most " +
                                                   std::to_string(kMaxCamerasBytes >> 20) + " MiB"));
    }
    PATINA_TRY_HTTP(auto reader, ctx.server.blobs->open(uploadKey(upload.sha256)));
    PATINA_TRY_HTTP(std::string text, reader->read(0, reader->size()));
    PATINA_TRY_HTTP(json registration, checkRegistration(model, text));
    out["registration"] = registration;
    inputs.cameras = protocol::UploadRef{upload.sha256, std::nullopt, "cameras.json"};
  }
  Status st = ctx.server.catalog->setModelInputs(model.id, inputs.toJsonText());
  if (!st.isOk()) return jsonError(st);
  return jsonResponse(http::status::ok, out);
}

std::variant<Response, std::unique_ptr<BodySink>> openPut(RequestContext& ctx, PutUploadSink::Kind kind) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  std::string ct(ctx.header[http::field::content_type]);
  std::string name, probe_time;
  std::string boundary;  // a multipart camera registration's
  if (kind == PutUploadSink::Kind::kMesh) {
    if (!ct.empty() && ct != "application/octet-stream" && !ct.starts_with("model/") && !ct.starts_with("text/plain") &&
        ct != "application/sla" && ct != "application/zip" && ct != "application/x-zip-compressed") {
      return jsonError(http::status::unsupported_media_type, "unsupported",
                       "a mesh is sent as application/octet-stream, model/*, text/plain or (a scan of several "
                       "files) application/zip");
    }
    name = ctx.query.count("filename") ? ctx.query["filename"] : "mesh";
    if (!isSafeName(name)) {
      return jsonError(protocol::invalidArgument("filename: must be a file name of letters, digits, '.', '-', '_'"));
    }
  } else if (kind == PutUploadSink::Kind::kPhoto) {
    if (!ct.empty() && ct != "application/octet-stream" && !ct.starts_with("image/")) {
      return jsonError(http::status::unsupported_media_type, "unsupported", "a photo is sent as image/*");
    }
    name = ctx.params.at(1);
    if (!isSafeName(name)) {
      return jsonError(protocol::invalidArgument("photo name: must be a file name of letters, digits, '.', '-', '_'"));
    }
  } else if (kind == PutUploadSink::Kind::kScanFile) {
    // A scan's texture or material library (issue 16): any bytes; ingest reads them at bake time.
    name = ctx.params.at(1);
    if (!isSafeName(name)) {
      return jsonError(
          protocol::invalidArgument("scan file name: must be a file name of letters, digits, '.', '-', '_'"));
    }
  } else if (kind == PutUploadSink::Kind::kProbe) {
    if (!ct.empty() && ct != "application/octet-stream" && !ct.starts_with("image/")) {
      return jsonError(http::status::unsupported_media_type, "unsupported",
                       "a sky probe is sent as image/x-exr, image/vnd.radiance or application/octet-stream");
    }
    name = ctx.params.at(1);
    PATINA_TRY_HTTP(probe_time, protocol::skyProbeTime(name));
    // One probe per time: another name for the same time (0630.exr and 06-30.exr) is a conflict.
    for (const auto& [other, probe] : modelInputs(model).probes) {
      if (other != name && probe.time == probe_time) {
        std::string message = "probe ";
        message.append(name)
            .append(": the model's probe ")
            .append(other)
            .append(" has the same time ")
            .append(probe_time)
            .append(" (one probe per time; delete it first)");
        return jsonError(protocol::failedPrecondition(message));
      }
    }
  } else {
    if (ct.starts_with("multipart/form-data")) {
      PATINA_TRY_HTTP(boundary, MultipartReader::boundaryOf(ct));
    } else if (!ct.empty() && !ct.starts_with("application/json") && !ct.starts_with("text/plain") &&
               ct != "application/octet-stream") {
      return jsonError(http::status::unsupported_media_type, "unsupported",
                       "cameras are sent as application/json (Patina JSON, or a COLMAP / Bundler envelope) or as "
                       "multipart/form-data (the tool's files, one part each)");
    }
    name = "cameras.json";
  }
  auto length = ctx.header[http::field::content_length];
  if (!length.empty()) {
    auto n = parseId(length);
    if (n && static_cast<std::uint64_t>(*n) > ctx.server.options.limits.upload_bytes) {
      return jsonError(
          http::status::payload_too_large, "resource_exhausted",
          "upload exceeds the limit of " + std::to_string(ctx.server.options.limits.upload_bytes) + " bytes");
    }
  }
  PATINA_TRY_HTTP(auto upload, StreamingUpload::create(*ctx.server.blobs, ctx.server.options.limits.upload_bytes));
  auto sink = std::make_unique<PutUploadSink>(std::move(upload), kind, model.id, name, probe_time);
  if (!boundary.empty())
    return std::unique_ptr<BodySink>(
        new CameraPartsSink(std::move(sink), boundary, ctx.server.options.limits.upload_bytes));
  return std::unique_ptr<BodySink>(std::move(sink));
}

// GET /api/models/{id}/probes: the model's sky probes, by time.
Response listProbes(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  const protocol::JobInputs inputs = modelInputs(model);
  std::vector<std::pair<std::string, std::string>> by_time;  // time, name
  for (const auto& [name, probe] : inputs.probes) by_time.emplace_back(probe.time, name);
  std::sort(by_time.begin(), by_time.end());
  json probes = json::array();
  for (const auto& [time, name] : by_time) {
    probes.push_back({{"name", name}, {"time", time}, {"sha256", inputs.probes.at(name).sha256}});
  }
  Response res = jsonResponse(http::status::ok, {{"probes", probes}});
  res.set(http::field::cache_control, "no-store");
  return res;
}

// DELETE /api/models/{id}/probes/{name}: the model no longer has that probe (its bytes stay
// where other inputs or versions may share them).
Response deleteProbe(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  const std::string& name = ctx.params.at(1);
  protocol::JobInputs inputs = modelInputs(model);
  if (!inputs.probes.erase(name)) {
    return jsonError(protocol::notFound("model " + std::to_string(model.id) + " has no probe " +
                                        (isSafeName(name) ? name : std::string("of that name"))));
  }
  Status st = ctx.server.catalog->setModelInputs(model.id, inputs.toJsonText());
  if (!st.isOk()) return jsonError(st);
  return Response{http::status::no_content, 11};
}

// --- tus 1.0 core (+ creation, termination) ---

Response tusOptions(RequestContext& ctx) {
  Response res{http::status::no_content, 11};
  res.set("Tus-Resumable", "1.0.0");
  res.set("Tus-Version", "1.0.0");
  res.set("Tus-Extension", "creation,termination");
  res.set("Tus-Max-Size", std::to_string(ctx.server.options.limits.upload_bytes));
  return res;
}

std::string decodeBase64(std::string_view in) {
  std::string out(boost::beast::detail::base64::decoded_size(in.size()), '\0');
  auto [written, read] = boost::beast::detail::base64::decode(out.data(), in.data(), in.size());
  out.resize(written);
  (void)read;
  return out;
}

Response tusCreate(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_REFUSE(requireTus(ctx));
  auto length_header = ctx.header["Upload-Length"];
  auto length = length_header == "0" ? std::optional<std::int64_t>(0) : parseId(length_header);
  if (!length) return tusHeaders(jsonError(protocol::invalidArgument("Upload-Length: must be a non-negative integer")));
  if (static_cast<std::uint64_t>(*length) > ctx.server.options.limits.upload_bytes) {
    return tusHeaders(jsonError(
        http::status::payload_too_large, "resource_exhausted",
        "Upload-Length exceeds the limit of " + std::to_string(ctx.server.options.limits.upload_bytes) + " bytes"));
  }
  // Upload-Metadata: "key base64,key2 base64" (protocol/upload_requests.h UploadMetadata).
  protocol::UploadMetadata metadata;
  std::string_view meta = ctx.header["Upload-Metadata"];
  while (!meta.empty()) {
    std::size_t comma = meta.find(',');
    std::string_view pair = meta.substr(0, comma);
    meta = comma == std::string_view::npos ? std::string_view() : meta.substr(comma + 1);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    std::size_t space = pair.find(' ');
    std::string key(pair.substr(0, space));
    std::string value = space == std::string_view::npos ? "" : decodeBase64(pair.substr(space + 1));
    if (key.empty() || !isValidUtf8(key) || !isValidUtf8(value)) {
      return tusHeaders(jsonError(protocol::invalidArgument("Upload-Metadata: is malformed")));
    }
    metadata.values[key] = value;
  }
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->createUpload(*length, metadata.fileName(), metadata.toJsonText()));
  Status stored = createPartialUpload(*ctx.server.blobs, upload.id);
  if (!stored.isOk()) return jsonError(stored);
  Response res{http::status::created, 11};
  res.set(http::field::location, "/api/uploads/" + upload.id);
  res.set("Tus-Resumable", "1.0.0");
  res.set("Upload-Offset", "0");
  res.set(http::field::content_type, "application/json");
  res.body() = json{{"id", upload.id}, {"length", upload.length}, {"offset", 0}}.dump();
  return res;
}

Response tusHead(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(ctx.params.at(0)));
  Response res{http::status::ok, 11};
  res.set("Tus-Resumable", "1.0.0");
  res.set("Upload-Offset", std::to_string(upload.offset));
  res.set("Upload-Length", std::to_string(upload.length));
  res.set(http::field::cache_control, "no-store");
  res.set(http::field::content_type, "application/json");
  json body = {{"id", upload.id}, {"state", upload.state}, {"length", upload.length}, {"offset", upload.offset}};
  if (upload.state == "complete") body["sha256"] = upload.sha256;
  res.body() = body.dump();
  return res;
}

std::variant<Response, std::unique_ptr<BodySink>> tusPatch(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_REFUSE(requireTus(ctx));
  if (ctx.header[http::field::content_type] != "application/offset+octet-stream") {
    return tusHeaders(jsonError(http::status::unsupported_media_type, "unsupported",
                                "expected Content-Type: application/offset+octet-stream"));
  }
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(ctx.params.at(0)));
  auto offset_header = ctx.header["Upload-Offset"];
  auto offset = offset_header == "0" ? std::optional<std::int64_t>(0) : parseId(offset_header);
  if (!offset) return tusHeaders(jsonError(protocol::invalidArgument("Upload-Offset: must be a non-negative integer")));
  if (upload.state != "partial") {
    return tusHeaders(jsonError(http::status::conflict, "failed_precondition", "upload " + upload.id + " is complete"));
  }
  if (*offset != upload.offset) {
    Response res = jsonError(http::status::conflict, "failed_precondition",
                             "Upload-Offset " + std::to_string(*offset) + " does not match the stored offset " +
                                 std::to_string(upload.offset));
    res.set("Upload-Offset", std::to_string(upload.offset));
    return tusHeaders(std::move(res));
  }
  // Bytes past the recorded offset (written before a crash, never recorded) are discarded.
  PATINA_TRY_HTTP(auto writer,
                  resumePartialUpload(*ctx.server.blobs, upload.id, static_cast<std::uint64_t>(upload.offset)));
  return std::unique_ptr<BodySink>(new TusPatchSink(ctx.server, upload, std::move(writer)));
}

Response tusDelete(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_REFUSE(requireTus(ctx));
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(ctx.params.at(0)));
  if (upload.state != "partial") {
    return tusHeaders(jsonError(http::status::conflict, "failed_precondition", "upload " + upload.id + " is complete"));
  }
  Status st = ctx.server.catalog->deleteUpload(upload.id);
  if (!st.isOk()) return jsonError(st);
  (void)removePartialUpload(*ctx.server.blobs, upload.id);
  Response res{http::status::no_content, 11};
  res.set("Tus-Resumable", "1.0.0");
  return res;
}

}  // namespace

void registerUploadRoutes(Router& router) {
  using http::verb;
  router.add(streamed(verb::put, "/api/models/{id}/mesh",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kMesh); }));
  router.add(streamed(verb::put, "/api/models/{id}/photos/{name}",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kPhoto); }));
  router.add(streamed(verb::put, "/api/models/{id}/scan-files/{name}",
                      [](RequestContext& ctx) { return openPut(ctx, PutUploadSink::Kind::kScanFile); }));
  router.add(streamed(verb::put, "/api/models/{id}/cameras",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kCameras); }));
  router.add(bodiless(verb::get, "/api/models/{id}/probes", listProbes));
  router.add(streamed(verb::put, "/api/models/{id}/probes/{name}",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kProbe); }));
  router.add(bodiless(verb::delete_, "/api/models/{id}/probes/{name}", deleteProbe));
  router.add(buffered(verb::post, "/api/models/{id}/attach", attachUpload));
  router.add(bodiless(verb::options, "/api/uploads", tusOptions));
  router.add(bodiless(verb::post, "/api/uploads", tusCreate));
  router.add(bodiless(verb::head, "/api/uploads/{upload}", tusHead));
  router.add(streamed(verb::patch, "/api/uploads/{upload}", tusPatch));
  router.add(bodiless(verb::delete_, "/api/uploads/{upload}", tusDelete));
}

}  // namespace patina::server
