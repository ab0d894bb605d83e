#pragma once
// Work requests per bearer token (--token-requests-per-min): a token bucket per credential,
// refilled continuously at the configured rate and holding at most one minute's worth, so a client
// may burst that many uploads and then goes at the rate. Buckets are keyed by a digest of the
// credential, never the token itself, and only credentials that passed the token check get one.
#include <chrono>
#include <map>
#include <mutex>
#include <string>

namespace medmesh::server {

class RateLimiter {
 public:
  explicit RateLimiter(double per_minute) : per_minute_(per_minute) {}
  bool enabled() const { return per_minute_ > 0; }
  // Seconds until `credential` may send its next work request (0: now). `take` spends the
  // allowance; the expect-100 check only looks, so one request is counted once.
  double wait_s(const std::string& credential, bool take);

 private:
  struct Bucket {
    double allowance;
    std::chrono::steady_clock::time_point updated;
  };
  const double per_minute_;
  std::mutex mutex_;
  std::map<std::string, Bucket> buckets_;  // by credential digest
};

}  // namespace medmesh::server
