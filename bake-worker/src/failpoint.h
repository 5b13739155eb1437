// Crash-test hooks: with PATINA_FAILPOINT=<name> in the environment the process dies (SIGKILL)
// when it reaches the point of that name, so a test can kill a bake exactly there
// (tests/unit/pipeline/stream_publish_test.cpp, tests/integration/publish_crash_test.cpp). Points:
//   bakeCache.midWrite           halfway through writing a cache entry
//   buildHierarchy.nodeSpilled   after the 8th node of the streamed DAG is written to its spill
//   encodePatches.chunkSpilled   after the 8th chunk is written to its spill
//   publish.filesWritten         the pack and index written (anonymous), nothing named yet
//   publish.folderLinked         both files linked into the temporary folder, before the rename
#pragma once

#include <csignal>
#include <cstdlib>
#include <cstring>

namespace patina::bake {

inline void failpoint(const char* name) {
  static const char* const kArmed = std::getenv("PATINA_FAILPOINT");
  if (kArmed != nullptr && std::strcmp(kArmed, name) == 0) ::raise(SIGKILL);
}

}  // namespace patina::bake
