// Shared pieces of the optimisation routes: job construction (parse on the HTTP thread, decode and
// compute on a worker), admission with 503 + Retry-After, and result responses.
#include "service.hpp"

#include "medmesh/byte_encoding.hpp"

#include "optimize_work.hpp"
#include "problem.hpp"
#include "request_parsing.hpp"

namespace medmesh::server {

Service::Service(ServerConfig c, ModelRegistry m)
    : config(std::move(c)),
      models(std::move(m)),
      limits(config.input_limits()),
      pool(config.workers, config.threads_per_job, static_cast<std::size_t>(config.queue)),
      jobs(std::chrono::duration<double>(config.job_ttl_s)) {
  metrics.set_gauge("medmesh_models_loaded", {}, static_cast<double>(models.size()));
  metrics.set_gauge("medmesh_workers", {}, pool.workers());
  metrics.set_gauge("medmesh_threads_per_job", {}, pool.threads_per_job());
  metrics.set_gauge("medmesh_queue_capacity", {}, static_cast<double>(pool.queue_capacity()));
}

void Service::refresh_gauges() {
  metrics.set_gauge("medmesh_queue_depth", {}, static_cast<double>(pool.queue_depth()));
  metrics.set_gauge("medmesh_workers_busy", {}, pool.busy());
  metrics.set_gauge("medmesh_jobs_stored", {}, static_cast<double>(jobs.sweep()));
  metrics.set_gauge("medmesh_draining", {}, draining ? 1 : 0);
}

std::shared_ptr<Job> make_optimize_job(const HttpRequest& request, Service& service, std::string id) {
  auto parsed = std::make_shared<const OptimizeRequest>(parse_optimize_request(request, service.models));
  const auto deadline = request.received + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(service.config.deadline_s));
  // The job owns the upload until it finishes (Job::finish drops the work and with it the bytes).
  std::shared_ptr<const std::string> body = request.upload->body;
  Service* svc = &service;
  return std::make_shared<Job>(
      std::move(id), request.request_id, deadline,
      [parsed, body, svc, deadline](const Progress& progress) {
        JobResult r = run_optimize(*parsed, *body, svc->limits, deadline, progress);
        for (const auto& [stage, s] : r.stage_seconds)
          svc->metrics.observe("medmesh_stage_duration_seconds", {{"stage", stage}}, s);
        return r;
      },
      [svc](JobState state, double seconds) {
        svc->metrics.add_counter("medmesh_jobs_total", {{"state", to_string(state)}});
        svc->metrics.observe("medmesh_job_duration_seconds", {{"state", to_string(state)}}, seconds);
      });
}

bool admit(Service& service, const std::shared_ptr<Job>& job, const HttpRequest& request, HttpResponse& response) {
  const WorkerPool::Admission a = service.draining ? WorkerPool::Admission::Draining : service.pool.submit(job);
  if (a == WorkerPool::Admission::Accepted) return true;
  const bool full = a == WorkerPool::Admission::QueueFull;
  service.metrics.add_counter("medmesh_rejected_total", {{"reason", full ? "queue_full" : "draining"}});
  Problem p = make_problem(503, full ? "the work queue is full (" + std::to_string(service.pool.queue_capacity()) +
                                           " jobs waiting); retry later"
                                     : "the service is shutting down");
  p.retry_after_s = full ? 2 : 5;
  write_problem(response, p, request.request_id, request.path);
  return false;
}

std::string etag(std::string_view bytes) {
  std::string tag(1, '"');  // appends: `"\"" + std::string` trips GCC 12's false -Wrestrict at -O3
  tag += to_hex(sha256_digest(bytes).substr(0, 16));
  tag += '"';
  return tag;
}

}  // namespace medmesh::server
