#pragma once
// The embedded job store: jobs and results in this process's memory, run on its worker pool; the
// default when no --redis is given (one machine, no other service). A restart forgets every job.
#include "job_backend.hpp"
#include "job_queue.hpp"

namespace medmesh::server {

struct Service;

// GET /v1/jobs/{id} of a job held in this process.
JobStatus job_status(const Job& job, double ttl_s);

class MemoryJobBackend final : public JobBackend {
 public:
  explicit MemoryJobBackend(Service& service);
  const char* name() const override { return "memory"; }
  JobStatus submit(const HttpRequest& request) override;
  std::optional<JobStatus> status(const std::string& id) override;
  std::optional<StoredResult> result(const std::string& id) override;
  std::optional<Removal> cancel_or_forget(const std::string& id) override;
  std::optional<std::string> unavailable_reason() override { return std::nullopt; }
  void refresh_gauges(Metrics& metrics) override;
  void stop_claiming() override {}

 private:
  Service& service_;
  JobStore store_;
};

}  // namespace medmesh::server
