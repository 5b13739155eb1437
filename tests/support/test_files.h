// Files as the tests look at them: a whole file's bytes (every test area; patina_add_gtest puts
// tests/support on each test's include path), and how many files this process holds open in a
// folder (anonymous ones included), for the tests that check a stage leaves no temporary file
// behind (tests/unit/color, tests/unit/hierarchy, tests/unit/pipeline, tests/unit/protocol).
#pragma once

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>

namespace patina::testsupport {

// The bytes of `path`, read in binary; empty when it cannot be opened.
inline std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The descriptors this process has open on files in `dir` or below, from /proc/self/fd: an
// anonymous file (O_TMPFILE, or unlinked after it was opened) links to "dir/#inode (deleted)"
// or "dir/name (deleted)", so it counts too.
inline std::size_t filesOpenIn(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::size_t count = 0;
  std::error_code ec;
  const std::string prefix = fs::weakly_canonical(dir, ec).string() + "/";
  for (const auto& entry : fs::directory_iterator("/proc/self/fd", ec)) {
    std::error_code link_ec;
    const std::string target = fs::read_symlink(entry.path(), link_ec).string();
    count += !link_ec && target.rfind(prefix, 0) == 0;
  }
  return count;
}

}  // namespace patina::testsupport
