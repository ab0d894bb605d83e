// Idempotency-Key parsing and the request fingerprint.
#include "idempotency.hpp"

#include <algorithm>

#include "medmesh/byte_encoding.hpp"
#include "medmesh/error.hpp"

namespace medmesh::server {

namespace {
constexpr std::size_t kMaxKeyLength = 255;
}

std::optional<IdempotencyKey> idempotency_key(const HttpRequest& request) {
  const auto range = request.headers.equal_range("Idempotency-Key");
  if (range.first == range.second) return std::nullopt;
  if (std::next(range.first) != range.second)
    throw Error(ErrorKind::InvalidArgument, "Idempotency-Key is given more than once");
  std::string key = range.first->second;
  // The draft makes the value a structured-field string; a bare token is accepted too.
  if (key.size() >= 2 && key.front() == '"' && key.back() == '"') key = key.substr(1, key.size() - 2);
  const bool printable = std::all_of(key.begin(), key.end(), [](char c) { return c > 0x20 && c < 0x7f; });
  if (key.empty() || key.size() > kMaxKeyLength || !printable)
    throw Error(ErrorKind::InvalidArgument, "Idempotency-Key must be 1 to " + std::to_string(kMaxKeyLength) +
                                                " visible ASCII characters (a UUID, for example)");
  std::string canonical;
  for (const auto& [name, value] : request.query) canonical += name + '=' + value + '&';
  canonical += '\n';
  if (request.upload) {
    canonical += request.upload->content_type + '\n' + request.upload->filename + '\n';
    canonical += sha256_digest(request.upload->bytes());
  }
  return IdempotencyKey{to_hex(sha256_digest(key)), to_hex(sha256_digest(canonical))};
}

ProblemError idempotency_key_reused() {
  return ProblemError(
      make_problem(422,
                   "this Idempotency-Key was already used for a different request (other bytes or parameters); "
                   "use a new key for a new job"));
}

ProblemError idempotency_key_in_flight() {
  Problem p = make_problem(409, "the first request with this Idempotency-Key is still being submitted; retry");
  p.retry_after_s = 1;
  return ProblemError(std::move(p));
}

}  // namespace medmesh::server
