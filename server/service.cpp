// Shared pieces of the optimisation routes: job construction (parse on the HTTP thread, decode and
// compute on a worker), admission with 503 + Retry-After, and the choice of job store.
#include "service.hpp"

#include <malloc.h>
#include <unistd.h>

#include <fstream>

#include "medmesh/byte_encoding.hpp"

#include "memory_job_backend.hpp"
#include "optimize_work.hpp"
#include "problem.hpp"
#include "redis_job_backend.hpp"

namespace medmesh::server {
namespace {

// Resident pages of this process (/proc/self/statm, second field); 0 where /proc is absent.
double resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double size = 0, resident = 0;
  if (!(statm >> size >> resident)) return 0;
  return resident * static_cast<double>(::sysconf(_SC_PAGESIZE));
}

}  // namespace

Service::Service(ServerConfig c, ModelRegistry m)
    : config(std::move(c)),
      models(std::move(m)),
      limits(config.input_limits()),
      pool(config.workers, config.threads_per_job, static_cast<std::size_t>(config.queue)),
      uploads_per_token(config.token_requests_per_min) {
  if (config.redis_url.empty())
    jobs = std::make_unique<MemoryJobBackend>(*this);
  else
    jobs = std::make_unique<RedisJobBackend>(*this);
  metrics.set_gauge("medmesh_models_loaded", {}, static_cast<double>(models.size()));
  metrics.set_gauge("medmesh_workers", {}, pool.workers());
  metrics.set_gauge("medmesh_threads_per_job", {}, pool.threads_per_job());
  metrics.set_gauge("medmesh_queue_capacity", {}, static_cast<double>(pool.queue_capacity()));
}

// The pool's workers may still be finishing jobs that report to the store: stop them first.
Service::~Service() {
  jobs->stop_claiming();
  pool.drain(std::chrono::seconds(0));
  jobs.reset();
}

void Service::refresh_gauges() {
  metrics.set_gauge("medmesh_queue_depth", {}, static_cast<double>(pool.queue_depth()));
  metrics.set_gauge("medmesh_workers_busy", {}, pool.busy());
  metrics.set_gauge("medmesh_draining", {}, draining ? 1 : 0);
  const struct mallinfo2 heap = mallinfo2();
  metrics.set_gauge("medmesh_heap_in_use_bytes", {}, static_cast<double>(heap.uordblks + heap.hblkhd));
  metrics.set_gauge("process_resident_memory_bytes", {}, resident_bytes());
  jobs->refresh_gauges(metrics);
}

void Service::drain() {
  draining = true;
  jobs->stop_claiming();
  pool.drain(std::chrono::duration<double>(config.grace_s));
}

Clock::time_point request_deadline(const Service& service, Clock::time_point received) {
  return received +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(service.config.deadline_s));
}

std::shared_ptr<Job> make_optimize_job(std::shared_ptr<const OptimizeRequest> parsed,
                                       std::shared_ptr<const std::string> body, std::string id, std::string request_id,
                                       Clock::time_point deadline, Service& service, Job::OnFinish then) {
  // The job owns the upload until it finishes (Job::finish drops the work and with it the bytes).
  Service* svc = &service;
  return std::make_shared<Job>(
      std::move(id), std::move(request_id), deadline,
      [parsed = std::move(parsed), body = std::move(body), svc, deadline](const Progress& progress) {
        JobResult r = run_optimize(*parsed, *body, svc->limits, deadline, progress);
        for (const auto& [stage, s] : r.stage_seconds)
          svc->metrics.observe("medmesh_stage_duration_seconds", {{"stage", stage}}, s);
        return r;
      },
      [svc, then = std::move(then)](const Job& job, double seconds) {
        const char* state = to_string(job.snapshot().state);
        svc->metrics.add_counter("medmesh_jobs_total", {{"state", state}});
        svc->metrics.observe("medmesh_job_duration_seconds", {{"state", state}}, seconds);
        if (then) then(job, seconds);
      });
}

std::shared_ptr<Job> make_optimize_job(const HttpRequest& request, Service& service, std::string id) {
  auto parsed = std::make_shared<const OptimizeRequest>(parse_optimize_request(request, service.models));
  return make_optimize_job(std::move(parsed), request.upload->body, std::move(id), request.request_id,
                           request_deadline(service, request.received), service);
}

void admit(Service& service, const std::shared_ptr<Job>& job) {
  const WorkerPool::Admission a = service.draining ? WorkerPool::Admission::Draining : service.pool.submit(job);
  if (a == WorkerPool::Admission::Accepted) return;
  const bool full = a == WorkerPool::Admission::QueueFull;
  service.metrics.add_counter("medmesh_rejected_total", {{"reason", full ? "queue_full" : "draining"}});
  Problem p = make_problem(503, full ? "the work queue is full (" + std::to_string(service.pool.queue_capacity()) +
                                           " jobs waiting); retry later"
                                     : "the service is shutting down");
  p.retry_after_s = full ? 2 : 5;
  throw ProblemError(std::move(p));
}

std::string etag(std::string_view bytes) {
  std::string tag(1, '"');  // appends: `"\"" + std::string` trips GCC 12's false -Wrestrict at -O3
  tag += to_hex(sha256_digest(bytes).substr(0, 16));
  tag += '"';
  return tag;
}

}  // namespace medmesh::server
