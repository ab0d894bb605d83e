#pragma once
// RFC 9457 problem details (application/problem+json): every error the service answers.
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "http.hpp"
#include "medmesh/error.hpp"

namespace medmesh::server {

struct Problem {
  int status = 500;
  std::string slug;  // short kind, e.g. "payload-too-large"; the type URI ends with it
  std::string title;
  std::string detail;
  nlohmann::json extra = nlohmann::json::object();  // extension members (limit_bytes, allowed …)
  int retry_after_s = 0;                            // > 0: a Retry-After header (503 backpressure)
};

// Thrown by service code that already knows the exact answer (a 503 naming the job store); the
// HTTP adapter writes it as is.
class ProblemError : public std::runtime_error {
 public:
  explicit ProblemError(Problem problem) : std::runtime_error(problem.detail), problem_(std::move(problem)) {}
  const Problem& problem() const noexcept { return problem_; }

 private:
  Problem problem_;
};

// core's error kinds on HTTP (Cancelled is the deadline: 504).
int http_status(ErrorKind kind) noexcept;
Problem problem_from_error(const Error& error);
// The standard problems, so titles and slugs are written once.
Problem make_problem(int status, std::string detail);
// The status line's reason phrase ("Request Header Fields Too Large").
std::string reason_phrase(int status);

nlohmann::json problem_json(const Problem& problem, const std::string& request_id, const std::string& instance);
// Fills status, body and headers of `response`.
void write_problem(HttpResponse& response, const Problem& problem, const std::string& request_id,
                   const std::string& instance);

}  // namespace medmesh::server
