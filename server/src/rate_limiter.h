// Rate limits of the heavy routes (uploads, bakes, prints; DESIGN.md "Staff and admin"): a token
// bucket per key ("token:<id>", "addr:<client address>") holding at most `burst` requests and
// refilled at `per_minute` / 60 per second. A request takes one from each of its keys' buckets,
// or none when any is empty; it is then told how long to wait (Retry-After). Idle buckets that
// have refilled are forgotten, so memory stays bounded by the keys seen within a refill time.
// Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace patina::server {

class RateLimiter {
 public:
  using Clock = std::chrono::steady_clock;
  // per_minute <= 0: no limit.
  RateLimiter(double per_minute, double burst);

  // 0 when the request may go on (one taken from each key's bucket); otherwise the whole seconds
  // (>= 1) until every bucket holds one again, and nothing is taken.
  int take(const std::vector<std::string>& keys, Clock::time_point now = Clock::now());
  bool enabled() const { return per_second_ > 0; }

 private:
  struct Bucket {
    double tokens;
    Clock::time_point updated;
  };
  void refill(Bucket& bucket, Clock::time_point now) const;
  void forgetIdle(Clock::time_point now);

  const double per_second_;
  const double burst_;
  std::mutex mutex_;
  std::map<std::string, Bucket> buckets_;
};

}  // namespace patina::server
