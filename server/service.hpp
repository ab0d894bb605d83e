#pragma once
// Everything the route handlers share: configuration, models, the worker pool, the job store and
// metrics. Built once in main; handlers register their routes on a Router.
#include <atomic>
#include <memory>
#include <string_view>

#include "config.hpp"
#include "http.hpp"
#include "job_backend.hpp"
#include "job_queue.hpp"
#include "metrics.hpp"
#include "model_registry.hpp"
#include "rate_limiter.hpp"
#include "request_parsing.hpp"
#include "worker_pool.hpp"

namespace medmesh::server {

struct Service {
  Service(ServerConfig config, ModelRegistry models);
  ~Service();

  const ServerConfig config;
  const ModelRegistry models;
  const InputLimits limits;
  Metrics metrics;
  WorkerPool pool;
  std::unique_ptr<JobBackend> jobs;  // in memory, or Redis with --redis; runs its work on `pool`
  RateLimiter uploads_per_token;
  std::atomic<bool> draining{false};

  // Queued at or above this depth /readyz answers 503 (load balancers move traffic elsewhere).
  bool saturated() const { return pool.queue_depth() >= pool.queue_capacity(); }
  void refresh_gauges();  // live values for /metrics
  // SIGTERM: no new work, in-flight work gets --grace-s.
  void drain();
};

// One function per endpoint group (handlers_*.cpp).
void register_optimize_routes(Router& router, Service& service);
void register_job_routes(Router& router, Service& service);
void register_model_routes(Router& router, Service& service);
void register_ops_routes(Router& router, Service& service);
void register_web_routes(Router& router, Service& service);

// The deadline of a request that arrived at `received`.
Clock::time_point request_deadline(const Service& service, Clock::time_point received);
// A job running validated work on a worker: decode, optimise, encode, with stage metrics; `then`
// runs after the job's state is final (job stores record the outcome there).
std::shared_ptr<Job> make_optimize_job(std::shared_ptr<const OptimizeRequest> parsed,
                                       std::shared_ptr<const std::string> body, std::string id, std::string request_id,
                                       Clock::time_point deadline, Service& service, Job::OnFinish then = {});
// Validates on the HTTP thread (throws Error, mapped to problem+json), then builds the job.
std::shared_ptr<Job> make_optimize_job(const HttpRequest& request, Service& service, std::string id);
// Queues a job on the pool; a refusal throws ProblemError (503 + Retry-After).
void admit(Service& service, const std::shared_ptr<Job>& job);
// A strong ETag: the first 128 bits of the SHA-256, quoted hex.
std::string etag(std::string_view bytes);

}  // namespace medmesh::server
