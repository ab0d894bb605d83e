// Job lifecycle: Queued → Running → Succeeded | Failed | Cancelled; progress reports from the
// worker double as cancellation points (medmesh::Progress), checked against cancel and deadline.
#include "job_queue.hpp"

#include <random>

namespace medmesh::server {

const char* to_string(JobState state) noexcept {
  switch (state) {
    case JobState::Queued: return "queued";
    case JobState::Running: return "running";
    case JobState::Succeeded: return "succeeded";
    case JobState::Failed: return "failed";
    case JobState::Cancelled: return "cancelled";
  }
  return "unknown";
}

Job::Job(std::string id, std::string request_id, Clock::time_point deadline, Work work, OnFinish on_finish)
    : id_(std::move(id)),
      request_id_(std::move(request_id)),
      deadline_(deadline),
      work_(std::move(work)),
      on_finish_(std::move(on_finish)) {}

bool Job::start() {
  if (cancel_requested_) {
    finish(JobState::Cancelled, nullptr, make_problem(410, "job cancelled before it started"));
    return false;
  }
  if (Clock::now() >= deadline_) {
    finish(JobState::Failed, nullptr, make_problem(504, "deadline passed while the job waited in the queue"));
    return false;
  }
  std::lock_guard lock(mutex_);
  state_ = JobState::Running;
  return true;
}

void Job::run() {
  const Progress progress([this](std::string_view stage, double fraction) {
    {
      std::lock_guard lock(mutex_);
      stage_ = stage;
      fraction_ = fraction;
    }
    return !cancel_requested_ && Clock::now() < deadline_;
  });
  try {
    auto result = std::make_shared<JobResult>(work_(progress));
    finish(JobState::Succeeded, std::move(result), std::nullopt);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::Cancelled && cancel_requested_)
      finish(JobState::Cancelled, nullptr, make_problem(410, "job cancelled: " + std::string(e.what())));
    else if (e.kind() == ErrorKind::Cancelled || Clock::now() >= deadline_)
      finish(JobState::Failed, nullptr, make_problem(504, "deadline exceeded: " + std::string(e.what())));
    else
      finish(JobState::Failed, nullptr, problem_from_error(e));
  } catch (const std::bad_alloc&) {
    finish(JobState::Failed, nullptr, make_problem(413, "the job ran out of memory"));
  } catch (...) {  // std::exception or anything a library throws: the job fails, the worker goes on
    finish(JobState::Failed, nullptr, make_problem(500, "internal error; see the service log"));
  }
}

void Job::finish_unrun(const Problem& why) {
  finish(why.status == 410 ? JobState::Cancelled : JobState::Failed, nullptr, why);
}

void Job::finish(JobState state, std::shared_ptr<const JobResult> result, std::optional<Problem> error) {
  {
    std::lock_guard lock(mutex_);
    if (finished_at_) return;
    state_ = state;
    result_ = std::move(result);
    error_ = std::move(error);
    finished_at_ = Clock::now();
    if (state == JobState::Succeeded) fraction_ = 1.0;
    work_ = nullptr;  // releases the upload
  }
  // Waiters are woken even if the observer throws (it runs on a worker, inside run()'s handlers).
  try {
    if (on_finish_) on_finish_(*this, std::chrono::duration<double>(Clock::now() - created_).count());
  } catch (const std::exception&) {}
  done_.notify_all();
}

bool Job::finished() const {
  std::lock_guard lock(mutex_);
  return finished_at_.has_value();
}

bool Job::wait_until(Clock::time_point until) const {
  std::unique_lock lock(mutex_);
  return done_.wait_until(lock, until, [this] { return finished_at_.has_value(); });
}

Job::Snapshot Job::snapshot() const {
  std::lock_guard lock(mutex_);
  Snapshot s;
  s.state = state_;
  s.stage = stage_;
  s.fraction = fraction_;
  s.cancel_requested = cancel_requested_;
  s.error = error_;
  s.result = result_;
  const auto now = Clock::now();
  s.age_s = std::chrono::duration<double>(now - created_).count();
  if (finished_at_) s.finished_age_s = std::chrono::duration<double>(now - *finished_at_).count();
  return s;
}

std::shared_ptr<const JobResult> Job::result() const {
  std::lock_guard lock(mutex_);
  return result_;
}

std::optional<Clock::time_point> Job::finished_at() const {
  std::lock_guard lock(mutex_);
  return finished_at_;
}

std::string random_id() {
  static thread_local std::random_device device;  // getrandom(2) on Linux
  static constexpr char hex[] = "0123456789abcdef";
  std::string id;
  for (int i = 0; i < 4; ++i) {
    std::uint32_t v = device();
    for (int k = 0; k < 8; ++k, v >>= 4) id += hex[v & 15];
  }
  return id;
}

void JobStore::add(std::shared_ptr<Job> job) {
  sweep();
  std::lock_guard lock(mutex_);
  jobs_[job->id()] = std::move(job);
}

std::shared_ptr<Job> JobStore::get(const std::string& id) {
  sweep();
  std::lock_guard lock(mutex_);
  const auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : it->second;
}

bool JobStore::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  return jobs_.erase(id) > 0;
}

std::size_t JobStore::sweep() {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  for (auto it = jobs_.begin(); it != jobs_.end();) {
    const auto done = it->second->finished_at();
    if (done && now - *done > ttl_)
      it = jobs_.erase(it);
    else
      ++it;
  }
  return jobs_.size();
}

std::size_t JobStore::size() const {
  std::lock_guard lock(mutex_);
  return jobs_.size();
}

void JobStore::cancel_all() {
  std::lock_guard lock(mutex_);
  for (auto& [id, job] : jobs_) job->cancel();
}

}  // namespace medmesh::server
