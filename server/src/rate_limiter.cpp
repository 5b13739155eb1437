// RateLimiter: token buckets per key (rate_limiter.h).
#include "rate_limiter.h"

#include <algorithm>
#include <cmath>

namespace patina::server {

RateLimiter::RateLimiter(double per_minute, double burst)
    : per_second_(per_minute > 0 ? per_minute / 60.0 : 0.0), burst_(std::max(burst, 1.0)) {}

void RateLimiter::refill(Bucket& bucket, Clock::time_point now) const {
  double elapsed = std::chrono::duration<double>(now - bucket.updated).count();
  if (elapsed > 0) bucket.tokens = std::min(burst_, bucket.tokens + elapsed * per_second_);
  bucket.updated = std::max(bucket.updated, now);
}

void RateLimiter::forgetIdle(Clock::time_point now) {
  for (auto it = buckets_.begin(); it != buckets_.end();) {
    refill(it->second, now);
    it = it->second.tokens >= burst_ ? buckets_.erase(it) : std::next(it);
  }
}

int RateLimiter::take(const std::vector<std::string>& keys, Clock::time_point now) {
  if (!enabled()) return 0;
  std::lock_guard lock(mutex_);
  if (buckets_.size() > 10000) forgetIdle(now);
  double wait_s = 0;
  std::vector<Bucket*> held;
  for (const std::string& key : keys) {
    auto [it, inserted] = buckets_.try_emplace(key, Bucket{burst_, now});
    refill(it->second, now);
    if (it->second.tokens < 1.0) wait_s = std::max(wait_s, (1.0 - it->second.tokens) / per_second_);
    held.push_back(&it->second);
  }
  if (wait_s > 0) return std::max(1, static_cast<int>(std::ceil(wait_s)));
  for (Bucket* b : held) b->tokens -= 1.0;
  return 0;
}

}  // namespace patina::server
