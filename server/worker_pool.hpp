#pragma once
// A fixed pool of compute workers fed by a bounded queue (docs/architecture.md, "Concurrency").
// Each job runs inside its own tbb::task_arena of threads_per_job slots, so compute threads never
// exceed workers × threads_per_job; a full queue is refused at once (the caller answers 503).
#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "job_queue.hpp"

namespace medmesh::server {

class WorkerPool {
 public:
  WorkerPool(int workers, int threads_per_job, std::size_t queue_capacity);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  enum class Admission { Accepted, QueueFull, Draining };
  Admission submit(std::shared_ptr<Job> job);

  std::size_t queue_depth() const;
  std::size_t queue_capacity() const { return capacity_; }
  int busy() const { return busy_.load(); }
  // Blocks until a worker is idle or `timeout` passes; true when one is (woken as a job ends).
  bool wait_for_idle_worker(std::chrono::milliseconds timeout) const;
  int workers() const { return workers_; }
  int threads_per_job() const { return threads_per_job_; }
  bool draining() const { return draining_.load(); }

  // Stops admitting work, lets queued and running jobs finish until `grace` passes, cancels what
  // is left (it stops at its next progress report) and joins the workers.
  void drain(std::chrono::duration<double> grace);

 private:
  void loop();

  const int workers_;
  const int threads_per_job_;
  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  mutable std::condition_variable idle_;
  std::deque<std::shared_ptr<Job>> queue_;
  std::vector<std::shared_ptr<Job>> running_;
  std::atomic<int> busy_{0};
  std::atomic<bool> draining_{false};
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace medmesh::server
