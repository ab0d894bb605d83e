#pragma once
// Everything the route handlers share: configuration, models, the worker pool, the job store and
// metrics. Built once in main; handlers register their routes on a Router.
#include <atomic>
#include <memory>
#include <string_view>

#include "config.hpp"
#include "http.hpp"
#include "job_queue.hpp"
#include "metrics.hpp"
#include "model_registry.hpp"
#include "worker_pool.hpp"

namespace medmesh::server {

struct Service {
  Service(ServerConfig config, ModelRegistry models);

  const ServerConfig config;
  const ModelRegistry models;
  const InputLimits limits;
  Metrics metrics;
  WorkerPool pool;
  JobStore jobs;
  std::atomic<bool> draining{false};

  // Queued at or above this depth /readyz answers 503 (load balancers move traffic elsewhere).
  bool saturated() const { return pool.queue_depth() >= pool.queue_capacity(); }
  void refresh_gauges();  // live values for /metrics
};

// One function per endpoint group (handlers_*.cpp).
void register_optimize_routes(Router& router, Service& service);
void register_job_routes(Router& router, Service& service);
void register_model_routes(Router& router, Service& service);
void register_ops_routes(Router& router, Service& service);
void register_web_routes(Router& router, Service& service);

// Shared by /v1/optimize and /v1/jobs: validates on the HTTP thread, then builds the job.
// Throws Error (mapped to problem+json by the caller).
std::shared_ptr<Job> make_optimize_job(const HttpRequest& request, Service& service, std::string id);
// Admits a job into the pool; false with `response` filled (503 + Retry-After) when refused.
bool admit(Service& service, const std::shared_ptr<Job>& job, const HttpRequest& request, HttpResponse& response);
// A strong ETag: the first 128 bits of the SHA-256, quoted hex.
std::string etag(std::string_view bytes);

}  // namespace medmesh::server
