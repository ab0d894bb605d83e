#pragma once
// The embedded job store: jobs and results in this process's memory, run on its worker pool; the
// default when no --redis is given (one machine, no other service). A restart forgets every job.
#include <map>
#include <mutex>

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
  Submission submit(const HttpRequest& request, const std::optional<IdempotencyKey>& key) override;
  std::optional<JobStatus> status(const std::string& id) override;
  std::optional<StoredResult> result(const std::string& id) override;
  std::optional<Removal> cancel_or_forget(const std::string& id) override;
  std::optional<std::string> unavailable_reason() override { return std::nullopt; }
  void refresh_gauges(Metrics& metrics) override;
  void stop_claiming() override {}

 private:
  // The key's job while it lives; an empty job id: its first request is being submitted.
  struct KeyedJob {
    std::string fingerprint;
    std::string job_id;
  };
  // The key's live job, nullopt when the key is free (it is then reserved for this request).
  std::optional<JobStatus> claim_key(const IdempotencyKey& key);

  Service& service_;
  JobStore store_;
  std::mutex keys_mutex_;
  std::map<std::string, KeyedJob> keys_;  // by key digest
};

}  // namespace medmesh::server
