// Helpers every catalog implementation shares (catalog.cpp): random ids, hex, job state names.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "patina/catalog/catalog.h"

namespace patina::catalog {

// `n` bytes as 2n lower-case hex characters.
std::string hexOf(const unsigned char* bytes, std::size_t n);
// `bytes` random bytes (OpenSSL RAND_bytes) as hex; "" when no randomness is available.
std::string randomHex(std::size_t bytes);
// The inverse of jobStateName(); an unknown name reads as queued.
JobState parseJobState(std::string_view s);

}  // namespace patina::catalog
