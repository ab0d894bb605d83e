#pragma once
// Idempotency-Key on POST /v1/jobs (IETF httpapi draft "The Idempotency-Key HTTP Header Field"): a
// client that retries a submission after a lost answer gets the job it already created instead of a
// second one. Keys are scoped to the service (one bearer token), live as long as their job, and are
// kept as digests; a key reused for another request is 422, one whose first request is still being
// submitted 409.
#include <optional>
#include <string>

#include "http.hpp"
#include "problem.hpp"

namespace medmesh::server {

struct IdempotencyKey {
  std::string key_digest;   // hex SHA-256 of the header value: what the stores keep
  std::string fingerprint;  // hex SHA-256 of the upload and its canonical options
};

// nullopt without the header; throws Error (400) for a malformed one. The fingerprint covers the
// uploaded bytes, their media type and name, and the query parameters in sorted order, not the raw
// body: a multipart retry with a new boundary is the same request.
std::optional<IdempotencyKey> idempotency_key(const HttpRequest& request);

// The two refusals, worded once for both job stores.
ProblemError idempotency_key_reused();
ProblemError idempotency_key_in_flight();

}  // namespace medmesh::server
