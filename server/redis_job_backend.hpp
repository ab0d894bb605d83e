#pragma once
// Jobs shared by every replica through Redis (docs/scaling.md): a Stream with one consumer group is
// the work queue, a hash per job holds state, progress, cancel flag and outcome, beside the upload
// and the result, all with the job's TTL. A replica claims an entry only when one of its workers is
// idle, renews the claim while it holds the job, and an entry whose claim goes stale (the replica
// died) is taken over by another replica with XAUTOCLAIM; a job started --redis-max-attempts times
// without finishing fails. Each state change is one Lua script, so replicas never race on a job.
#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "job_backend.hpp"
#include "redis_client.hpp"

namespace medmesh::server {

struct Service;

class RedisJobBackend final : public JobBackend {
 public:
  explicit RedisJobBackend(Service& service);
  ~RedisJobBackend() override;
  const char* name() const override { return "redis"; }
  Submission submit(const HttpRequest& request, const std::optional<IdempotencyKey>& key) override;
  std::optional<JobStatus> status(const std::string& id) override;
  std::optional<StoredResult> result(const std::string& id) override;
  std::optional<Removal> cancel_or_forget(const std::string& id) override;
  std::optional<std::string> unavailable_reason() override;
  void refresh_gauges(Metrics& metrics) override;
  void stop_claiming() override;

 private:
  // A job this replica claimed, from its stream entry until its outcome is written.
  struct Held {
    std::string entry;  // stream entry id
    std::shared_ptr<Job> job;
    Clock::time_point renewed;    // the claim's last successful renewal
    bool cancel_seen = false;     // a DELETE reached us through the store
    bool ownership_lost = false;  // another replica took the job over: write nothing
    bool finishing = false;       // the outcome is being written
  };

  void claim_loop();  // takes entries when a worker is idle
  void keep_loop();   // progress, cancel, claim renewal, readiness
  void claim_one();   // one stale or new entry, if any
  void start_job(const std::string& entry, const std::string& id);
  void on_job_finished(const Job& job);
  void record_outcome(const Held& held, const Job& job);
  void requeue(const Held& held, const std::string& id);
  void ensure_group();
  [[noreturn]] void throw_unavailable(const RedisUnavailable& e, const char* doing);
  void note_reachable(bool reachable, const std::string& why = {});
  void note_failure(const RedisUnavailable& e);

  std::string job_key(const std::string& id) const { return prefix_ + ":job:" + id; }
  std::string upload_key(const std::string& id) const { return job_key(id) + ":upload"; }
  std::string result_key(const std::string& id) const { return job_key(id) + ":result"; }

  Service& service_;
  RedisPool redis_;
  const std::string prefix_;
  const std::string stream_;
  const std::string consumer_;  // this replica in the consumer group
  const std::chrono::milliseconds visibility_;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, Held> held_;      // by job id
  std::string unreachable_why_;           // empty while Redis answers
  std::string autoclaim_cursor_ = "0-0";  // claimer thread only
  bool stop_ = false;
  std::atomic<bool> claiming_{true};
  std::atomic<bool> reachable_{false};
  std::thread claimer_;
  std::thread keeper_;
};

}  // namespace medmesh::server
