// Helpers for the ingest tests: a scratch directory per test, byte builders for binary files,
// and running the real patina-bake binary.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_files.h"

namespace patina::bake::testing {

namespace fs = std::filesystem;

// A fresh directory under the system temp dir, removed at the end of the test.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string leaf = std::string("patina-ingest-") + std::to_string(::getpid()) + "-" +
                       (info ? std::string(info->test_suite_name()) + "." + info->name() : "x");
    for (char& c : leaf) {
      if (c == '/') c = '_';
    }
    path_ = fs::temp_directory_path() / leaf;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path write(const std::string& name, const std::string& bytes) const {
    fs::path p = path_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }

 private:
  fs::path path_;
};

// Little/big-endian byte builder.
class Bytes {
 public:
  explicit Bytes(bool big_endian = false) : big_(big_endian) {}
  Bytes& text(const std::string& s) {
    out_ += s;
    return *this;
  }
  template <typename T>
  Bytes& put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big_) std::reverse(b, b + sizeof(T));
    out_.append(b, sizeof(T));
    return *this;
  }
  Bytes& f32(float v) { return put(v); }
  Bytes& f64(double v) { return put(v); }
  Bytes& u8(std::uint8_t v) { return put(v); }
  Bytes& i32(std::int32_t v) { return put(v); }
  Bytes& u32(std::uint32_t v) { return put(v); }
  const std::string& str() const { return out_; }

 private:
  bool big_;
  std::string out_;
};

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

using patina::testsupport::readFile;

inline fs::path patinaBake() { return fs::path(PATINA_BINARY_DIR) / "bin" / "patina-bake"; }

// Runs patina-bake with `args` (each already shell-safe), capturing stdout and stderr.
inline RunResult runPatinaBake(const std::string& args, const ScratchDir& dir) {
  const fs::path out = dir.path() / "stdout.txt";
  const fs::path err = dir.path() / "stderr.txt";
  const std::string cmd =
      "'" + patinaBake().string() + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
  RunResult r;
  const int status = std::system(cmd.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = readFile(out);
  r.err = readFile(err);
  return r;
}

inline fs::path sharedData(const std::string& name) {
  fs::path p = fs::path(PATINA_SHARED_DATA) / name;
  if (!fs::exists(p)) ADD_FAILURE() << "test data missing: " << p << " (../shared/data must be present)";
  return p;
}

}  // namespace patina::bake::testing
