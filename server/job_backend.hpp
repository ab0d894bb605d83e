#pragma once
// Where asynchronous jobs live: in this process (the embedded default) or in Redis, shared by every
// replica (docs/scaling.md). The /v1/jobs handlers see only this interface.
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "http.hpp"
#include "idempotency.hpp"
#include "job_queue.hpp"
#include "problem.hpp"

namespace medmesh::server {

class Metrics;

// What GET /v1/jobs/{id} shows, whichever store holds the job.
struct JobStatus {
  std::string id;
  std::string request_id;
  JobState state = JobState::Queued;
  std::string stage;
  double fraction = 0.0;
  bool cancel_requested = false;
  int attempts = 0;  // runs started; above 1 when a replica died and another took the job over
  double age_s = 0.0;
  nlohmann::json stats = nlohmann::json::object();
  std::optional<Problem> error;
  std::optional<double> expires_in_s;  // finished jobs only

  bool finished() const { return state != JobState::Queued && state != JobState::Running; }
};

// A succeeded job's answer: the encoded mesh and the headers formatted when it finished (so any
// replica answers with the same bytes and provenance).
struct StoredResult {
  std::shared_ptr<const std::string> body;
  std::string content_type;
  std::vector<std::pair<std::string, std::string>> headers;
};

class JobBackend {
 public:
  virtual ~JobBackend() = default;
  virtual const char* name() const = 0;  // "memory" or "redis", for logs and /readyz

  // Validates the request (throws Error: 400/415) and queues it; a refusal (queue full, store
  // unreachable, shutting down) throws ProblemError with 503 and Retry-After. With an idempotency
  // key already held by a live job of the same request, that job is answered instead (`replayed`);
  // the key held for another request or still being submitted throws ProblemError (422 / 409).
  struct Submission {
    JobStatus job;
    bool replayed = false;
  };
  virtual Submission submit(const HttpRequest& request, const std::optional<IdempotencyKey>& key) = 0;
  virtual std::optional<JobStatus> status(const std::string& id) = 0;
  // The result of a succeeded job; nullopt when it is not (or no longer) there.
  virtual std::optional<StoredResult> result(const std::string& id) = 0;
  // DELETE: a finished job is forgotten; an unfinished one is asked to stop wherever it runs.
  struct Removal {
    bool forgotten = false;
    JobStatus status;  // after the cancel request (when not forgotten)
  };
  virtual std::optional<Removal> cancel_or_forget(const std::string& id) = 0;  // nullopt: no such job

  // Why the store cannot take work now (readiness), or nullopt.
  virtual std::optional<std::string> unavailable_reason() = 0;
  virtual void refresh_gauges(Metrics& metrics) = 0;
  // SIGTERM, before the worker pool drains: stop taking new work from the store.
  virtual void stop_claiming() = 0;
};

}  // namespace medmesh::server
