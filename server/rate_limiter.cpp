// Token buckets per credential.
#include "rate_limiter.hpp"

#include <algorithm>

#include "medmesh/byte_encoding.hpp"

namespace medmesh::server {

double RateLimiter::wait_s(const std::string& credential, bool take) {
  if (!enabled()) return 0.0;
  const auto now = std::chrono::steady_clock::now();
  const std::string key = sha256_digest(credential);
  const std::lock_guard lock(mutex_);
  auto [it, fresh] = buckets_.try_emplace(key, Bucket{per_minute_, now});
  Bucket& b = it->second;
  if (!fresh) {
    const double refill = std::chrono::duration<double>(now - b.updated).count() * per_minute_ / 60.0;
    b.allowance = std::min(per_minute_, b.allowance + refill);
    b.updated = now;
  }
  if (b.allowance >= 1.0) {
    if (take) b.allowance -= 1.0;
    return 0.0;
  }
  return (1.0 - b.allowance) * 60.0 / per_minute_;
}

}  // namespace medmesh::server
