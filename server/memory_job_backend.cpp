// Jobs by id in a map that expires finished jobs after --job-ttl-s; work goes straight to the pool.
#include "memory_job_backend.hpp"

#include "result_format.hpp"
#include "service.hpp"

namespace medmesh::server {

JobStatus job_status(const Job& job, double ttl_s) {
  const Job::Snapshot s = job.snapshot();
  JobStatus j;
  j.id = job.id();
  j.request_id = job.request_id();
  j.state = s.state;
  j.stage = s.stage;
  j.fraction = s.fraction;
  j.cancel_requested = s.cancel_requested;
  j.attempts = s.state == JobState::Queued ? 0 : 1;
  j.age_s = s.age_s;
  if (s.result) j.stats = result_stats(*s.result);
  j.error = s.error;
  if (s.finished_age_s) j.expires_in_s = std::max(0.0, ttl_s - *s.finished_age_s);
  return j;
}

MemoryJobBackend::MemoryJobBackend(Service& service)
    : service_(service), store_(std::chrono::duration<double>(service.config.job_ttl_s)) {}

std::optional<JobStatus> MemoryJobBackend::claim_key(const IdempotencyKey& key) {
  const std::lock_guard lock(keys_mutex_);
  // Keys live as long as their job: drop those whose job expired or was forgotten.
  std::erase_if(keys_,
                [&](const auto& entry) { return !entry.second.job_id.empty() && !store_.get(entry.second.job_id); });
  const auto [it, fresh] = keys_.try_emplace(key.key_digest, KeyedJob{key.fingerprint, ""});
  if (fresh) return std::nullopt;
  if (it->second.fingerprint != key.fingerprint) throw idempotency_key_reused();
  if (it->second.job_id.empty()) throw idempotency_key_in_flight();
  const auto job = store_.get(it->second.job_id);
  if (!job) {  // forgotten since the sweep
    it->second.job_id.clear();
    return std::nullopt;
  }
  return job_status(*job, service_.config.job_ttl_s);
}

JobBackend::Submission MemoryJobBackend::submit(const HttpRequest& request, const std::optional<IdempotencyKey>& key) {
  if (key)
    if (auto existing = claim_key(*key)) return {std::move(*existing), true};
  std::shared_ptr<Job> job;
  try {
    job = make_optimize_job(request, service_, random_id());
    admit(service_, job);
  } catch (...) {
    if (key) {
      const std::lock_guard lock(keys_mutex_);
      keys_.erase(key->key_digest);
    }
    throw;
  }
  store_.add(job);
  if (key) {
    const std::lock_guard lock(keys_mutex_);
    keys_[key->key_digest].job_id = job->id();
  }
  return {job_status(*job, service_.config.job_ttl_s)};
}

std::optional<JobStatus> MemoryJobBackend::status(const std::string& id) {
  const auto job = store_.get(id);
  if (!job) return std::nullopt;
  return job_status(*job, service_.config.job_ttl_s);
}

std::optional<StoredResult> MemoryJobBackend::result(const std::string& id) {
  const auto job = store_.get(id);
  if (!job) return std::nullopt;
  const auto r = job->result();
  if (!r) return std::nullopt;
  return stored_result(r);
}

std::optional<JobBackend::Removal> MemoryJobBackend::cancel_or_forget(const std::string& id) {
  const auto job = store_.get(id);
  if (!job) return std::nullopt;
  const bool forget = job->finished();
  if (forget)
    store_.remove(id);
  else
    job->cancel();
  return Removal{forget, job_status(*job, service_.config.job_ttl_s)};
}

void MemoryJobBackend::refresh_gauges(Metrics& metrics) {
  metrics.set_gauge("medmesh_jobs_stored", {}, static_cast<double>(store_.sweep()));
}

}  // namespace medmesh::server
