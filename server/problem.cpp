// Problem details per RFC 9457: `type` is a URI under the service's problem namespace, `title`
// fixed per status, `detail` specific to the request, plus `request_id` and `instance`.
#include "problem.hpp"

namespace medmesh::server {
namespace {

constexpr const char* kTypeBase = "https://medmesh.dev/problems/";

struct StatusInfo {
  int status;
  const char* slug;
  const char* title;
  const char* reason;  // the status line's reason phrase (RFC 9110 §15)
};

constexpr StatusInfo kStatuses[] = {
    {400, "bad-request", "Malformed request", "Bad Request"},
    {401, "unauthorized", "Missing or wrong bearer token", "Unauthorized"},
    {404, "not-found", "Not found", "Not Found"},
    {405, "method-not-allowed", "Method not allowed", "Method Not Allowed"},
    {408, "request-timeout", "Request too slow", "Request Timeout"},
    {409, "conflict", "Not in the state the request needs", "Conflict"},
    {410, "cancelled", "Cancelled: the job will have no result", "Gone"},
    {411, "length-required", "Content-Length required", "Length Required"},
    {413, "payload-too-large", "Input too large", "Content Too Large"},
    {415, "unsupported-media-type", "Unsupported media type", "Unsupported Media Type"},
    {422, "unprocessable", "Valid input that cannot be processed", "Unprocessable Content"},
    {429, "too-many-requests", "Too many requests or connections from this client", "Too Many Requests"},
    {431, "headers-too-large", "Request headers too large", "Request Header Fields Too Large"},
    {500, "internal", "Internal error", "Internal Server Error"},
    {503, "unavailable", "Service saturated, shutting down or without its job store", "Service Unavailable"},
    {504, "deadline-exceeded", "Deadline exceeded", "Gateway Timeout"},
};

const StatusInfo& info(int status) {
  for (const StatusInfo& s : kStatuses)
    if (s.status == status) return s;
  static const StatusInfo internal{500, "internal", "Internal error", "Internal Server Error"};
  return internal;
}

}  // namespace

int http_status(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::InvalidInput:
    case ErrorKind::InvalidArgument: return 400;
    case ErrorKind::TooLarge: return 413;
    case ErrorKind::UnsupportedFormat: return 415;
    case ErrorKind::Unusable: return 422;
    case ErrorKind::Cancelled: return 504;
    case ErrorKind::Internal: return 500;
  }
  return 500;
}

Problem make_problem(int status, std::string detail) {
  const StatusInfo& s = info(status);
  Problem p;
  p.status = status;
  p.slug = s.slug;
  p.title = s.title;
  p.detail = std::move(detail);
  return p;
}

std::string reason_phrase(int status) { return info(status).reason; }

Problem problem_from_error(const Error& error) {
  // Internal errors carry environment details (paths, errno text) that are not the client's business.
  if (error.kind() == ErrorKind::Internal) return make_problem(500, "internal error; see the service log");
  return make_problem(http_status(error.kind()), error.what());
}

nlohmann::json problem_json(const Problem& problem, const std::string& request_id, const std::string& instance) {
  nlohmann::json j = problem.extra.is_object() ? problem.extra : nlohmann::json::object();
  j["type"] = std::string(kTypeBase) + problem.slug;
  j["title"] = problem.title;
  j["status"] = problem.status;
  j["detail"] = problem.detail;
  j["request_id"] = request_id;
  if (!instance.empty()) j["instance"] = instance;
  return j;
}

void write_problem(HttpResponse& response, const Problem& problem, const std::string& request_id,
                   const std::string& instance) {
  response.status = problem.status;
  response.content_type = "application/problem+json";
  response.body =
      problem_json(problem, request_id, instance).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (problem.retry_after_s > 0) response.set_header("Retry-After", std::to_string(problem.retry_after_s));
}

}  // namespace medmesh::server
