// Bounded queue + fixed workers; each job in a task_arena sized threads_per_job, so TBB loops in
// core (medmesh::parallel_for) stay inside the job's share of the cores.
#include "worker_pool.hpp"

#include <malloc.h>

#include <algorithm>

#include <tbb/task_arena.h>

namespace medmesh::server {

WorkerPool::WorkerPool(int workers, int threads_per_job, std::size_t queue_capacity)
    : workers_(std::max(1, workers)),
      threads_per_job_(std::max(1, threads_per_job)),
      capacity_(std::max<std::size_t>(1, queue_capacity)) {
  for (int i = 0; i < workers_; ++i) threads_.emplace_back([this] { loop(); });
}

WorkerPool::~WorkerPool() { drain(std::chrono::seconds(0)); }

WorkerPool::Admission WorkerPool::submit(std::shared_ptr<Job> job) {
  {
    std::lock_guard lock(mutex_);
    if (draining_ || stop_) return Admission::Draining;
    if (queue_.size() >= capacity_) return Admission::QueueFull;
    queue_.push_back(std::move(job));
  }
  wake_.notify_one();
  return Admission::Accepted;
}

std::size_t WorkerPool::queue_depth() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

bool WorkerPool::wait_for_idle_worker(std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  return idle_.wait_for(lock, timeout,
                        [this] { return workers_ - busy_.load() - static_cast<int>(queue_.size()) > 0; });
}

void WorkerPool::loop() {
  // One arena per worker, reused for each of its jobs: threads_per_job slots, the worker itself
  // taking one of them, so a job never runs on more threads than its share.
  tbb::task_arena arena(threads_per_job_, 1);
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stop_ and nothing left
      job = std::move(queue_.front());
      queue_.pop_front();
      running_.push_back(job);
      ++busy_;
    }
    if (job->start()) arena.execute([&] { job->run(); });
    bool pool_idle = false;
    {
      std::lock_guard lock(mutex_);
      running_.erase(std::find(running_.begin(), running_.end(), job));
      --busy_;
      pool_idle = busy_ == 0 && queue_.empty();
    }
    idle_.notify_all();
    // Freed job arrays below the mmap threshold (server/main.cpp) stay in glibc's arenas, warm for
    // the next job; once no work is left they go back to the system (a 1M-face job left 409 MiB).
    if (pool_idle) malloc_trim(0);
  }
}

void WorkerPool::drain(std::chrono::duration<double> grace) {
  std::unique_lock lock(mutex_);
  if (threads_.empty()) return;
  draining_ = true;
  const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(grace);
  idle_.wait_until(lock, until, [this] { return queue_.empty() && running_.empty(); });
  for (auto& job : queue_) job->cancel();
  for (auto& job : running_) job->cancel();
  stop_ = true;
  lock.unlock();
  wake_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

}  // namespace medmesh::server
