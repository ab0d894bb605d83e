#pragma once
// Jobs: one unit of optimisation work with its state, progress, deadline, cancel flag and result,
// shared by the HTTP thread that created it, the worker running it and the job store.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "http.hpp"
#include "medmesh/pipeline/optimize_input.hpp"
#include "medmesh/progress.hpp"
#include "problem.hpp"

namespace medmesh::server {

using Clock = std::chrono::steady_clock;

enum class JobState { Queued, Running, Succeeded, Failed, Cancelled };
const char* to_string(JobState state) noexcept;

struct JobResult {
  std::string body;  // the encoded mesh
  std::string content_type;
  std::string filename;
  pipeline::OptimizeSummary summary;                          // what ran; formatted by result_format.hpp
  std::vector<std::pair<std::string, double>> stage_seconds;  // decode … encode, for metrics and Server-Timing
  double seconds = 0.0;                                       // the whole work, decode to encode
};

class Job {
 public:
  using Work = std::function<JobResult(const Progress&)>;
  // Called once, on the thread that finished the job, after its state is final.
  using OnFinish = std::function<void(const Job& job, double seconds)>;
  Job(std::string id, std::string request_id, Clock::time_point deadline, Work work, OnFinish on_finish = {});

  const std::string& id() const { return id_; }
  const std::string& request_id() const { return request_id_; }
  Clock::time_point deadline() const { return deadline_; }

  // Asks a queued or running job to stop; a running one stops at its next progress report.
  void cancel() { cancel_requested_ = true; }
  bool cancel_requested() const { return cancel_requested_; }

  // Worker side.
  bool start();  // false when cancelled or past the deadline before it ran (then finished)
  void run();    // calls the work with a progress that cancels; records result or error
  void finish_unrun(const Problem& why);

  // Observer side.
  bool finished() const;
  bool wait_until(Clock::time_point until) const;  // true when finished
  struct Snapshot {
    JobState state = JobState::Queued;
    std::string stage;
    double fraction = 0.0;
    bool cancel_requested = false;
    std::optional<Problem> error;
    std::shared_ptr<const JobResult> result;  // set once succeeded
    double age_s = 0.0;
    std::optional<double> finished_age_s;
  };
  Snapshot snapshot() const;
  // The result of a succeeded job (shared: the job keeps it until it expires).
  std::shared_ptr<const JobResult> result() const;
  std::optional<Clock::time_point> finished_at() const;

 private:
  void finish(JobState state, std::shared_ptr<const JobResult> result, std::optional<Problem> error);

  const std::string id_;
  const std::string request_id_;
  const Clock::time_point created_ = Clock::now();
  const Clock::time_point deadline_;
  std::atomic<bool> cancel_requested_{false};
  Work work_;
  OnFinish on_finish_;

  mutable std::mutex mutex_;
  mutable std::condition_variable done_;
  JobState state_ = JobState::Queued;
  std::string stage_;
  double fraction_ = 0.0;
  std::shared_ptr<const JobResult> result_;
  std::optional<Problem> error_;
  std::optional<Clock::time_point> finished_at_;
};

// 128 random bits as 32 hex digits, from the OS entropy source: job ids cannot be guessed.
std::string random_id();

// Asynchronous jobs by id; finished jobs expire `ttl` after they finish.
class JobStore {
 public:
  explicit JobStore(std::chrono::duration<double> ttl) : ttl_(ttl) {}
  void add(std::shared_ptr<Job> job);
  std::shared_ptr<Job> get(const std::string& id);
  bool remove(const std::string& id);
  std::size_t sweep();  // drops expired jobs; returns how many remain
  std::size_t size() const;
  void cancel_all();

 private:
  const std::chrono::duration<double> ttl_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;
};

}  // namespace medmesh::server
