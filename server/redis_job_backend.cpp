// The Redis job store. Keys, all under --redis-prefix (default "medmesh") and expiring with the job:
//   <p>:queue              Stream of {id}; consumer group "workers"; entries deleted once done
//   <p>:job:<id>           hash: state stage fraction cancel attempts owner entry request
//                          request_id created_ms deadline_ms finished_ms error stats headers
//                          content_type (entry: the job's current stream entry; any other is stale)
//   <p>:job:<id>:upload    the uploaded bytes, deleted when the job ends
//   <p>:job:<id>:result    the encoded mesh of a succeeded job
// Times are Unix milliseconds so that any replica can compute ages and deadlines.
#include "redis_job_backend.hpp"

#include <unistd.h>

#include <chrono>

#include "logging.hpp"
#include "memory_job_backend.hpp"
#include "result_format.hpp"
#include "service.hpp"

namespace medmesh::server {
namespace {

constexpr const char* kGroup = "workers";
constexpr const char* kTerminal = "s == 'succeeded' or s == 'failed' or s == 'cancelled'";

// Lua: a job's idempotency key lives exactly as long as the job (`action`: EXPIRE with the job's new
// TTL, or DEL).
std::string idempotency_key_follows(const char* job, const std::string& action) {
  return std::string("local idem = redis.call('HGET', ") + job + ", 'idempotency')\nif idem then redis.call(" + action +
         ") end\n";
}

// Every script is safe to send twice (RedisPool resends a command once after a broken connection).

// KEYS: queue, job, upload, idempotency key. ARGV: capacity, ttl_s, request, request_id, created_ms,
// deadline_ms, id, body, request fingerprint ('' without a key), job key prefix. Returns 1 (queued),
// 0 (queue full), 'reused' (the key belongs to a live job of another request) or the id of the
// key's live job. A key whose job is gone is free.
const std::string kSubmit = std::string(R"lua(
if ARGV[9] ~= '' then
  local held = redis.call('GET', KEYS[4])
  if held then
    local fingerprint, id = string.match(held, '^(%S+) (%S+)$')
    if id and id ~= ARGV[7] and redis.call('EXISTS', ARGV[10] .. id) == 1 then
      if fingerprint ~= ARGV[9] then return 'reused' end
      return id
    end
  end
end
if redis.call('XLEN', KEYS[1]) >= tonumber(ARGV[1]) and redis.call('EXISTS', KEYS[2]) == 0 then return 0 end
redis.call('HSET', KEYS[2], 'state', 'queued', 'stage', '', 'fraction', '0', 'cancel', '0', 'attempts', '0',
  'owner', '', 'request', ARGV[3], 'request_id', ARGV[4], 'created_ms', ARGV[5], 'deadline_ms', ARGV[6])
redis.call('EXPIRE', KEYS[2], ARGV[2])
redis.call('SET', KEYS[3], ARGV[8], 'EX', ARGV[2])
local old = redis.call('HGET', KEYS[2], 'entry')
if old then redis.call('XDEL', KEYS[1], old) end
redis.call('HSET', KEYS[2], 'entry', redis.call('XADD', KEYS[1], '*', 'id', ARGV[7]))
if ARGV[9] ~= '' then
  redis.call('SET', KEYS[4], ARGV[9] .. ' ' .. ARGV[7], 'EX', ARGV[2])
  redis.call('HSET', KEYS[2], 'idempotency', KEYS[4])
end
return 1
)lua");

// KEYS: queue, job, upload. ARGV: group, entry, max_attempts, owner, finished_ms, poison_error, ttl_s.
// Returns {0} (entry dropped: job gone, finished, or the entry is stale), {-1} (too many attempts:
// failed) or {attempt, request, request_id, deadline_ms, cancel}.
const std::string kClaim = std::string(R"lua(
local s = redis.call('HGET', KEYS[2], 'state')
if not s or redis.call('EXISTS', KEYS[3]) == 0 or redis.call('HGET', KEYS[2], 'entry') ~= ARGV[2] or )lua") +
                           kTerminal + R"lua( then
  redis.call('XACK', KEYS[1], ARGV[1], ARGV[2]); redis.call('XDEL', KEYS[1], ARGV[2])
  return {0}
end
local n = redis.call('HINCRBY', KEYS[2], 'attempts', 1)
if n > tonumber(ARGV[3]) then
  redis.call('HSET', KEYS[2], 'state', 'failed', 'finished_ms', ARGV[5], 'error', ARGV[6], 'attempts', n - 1)
  redis.call('HDEL', KEYS[2], 'request')
  redis.call('EXPIRE', KEYS[2], ARGV[7]); redis.call('DEL', KEYS[3])
  redis.call('XACK', KEYS[1], ARGV[1], ARGV[2]); redis.call('XDEL', KEYS[1], ARGV[2])
  )lua" + idempotency_key_follows("KEYS[2]", "'EXPIRE', idem, ARGV[7]") +
                           R"lua(
  return {-1}
end
redis.call('HSET', KEYS[2], 'owner', ARGV[4], 'state', 'running', 'stage', '', 'fraction', '0')
return {n, redis.call('HGET', KEYS[2], 'request'), redis.call('HGET', KEYS[2], 'request_id'),
  redis.call('HGET', KEYS[2], 'deadline_ms'), redis.call('HGET', KEYS[2], 'cancel')}
)lua";

// KEYS: queue, job. ARGV: owner, stage, fraction, group, entry, renew (1: reset the entry's idle
// time). Returns -1 when another replica owns the job now, else the cancel flag.
const std::string kProgress = std::string(R"lua(
if redis.call('HGET', KEYS[2], 'owner') ~= ARGV[1] then return -1 end
if redis.call('HGET', KEYS[2], 'state') == 'running' and ARGV[2] ~= '' then
  redis.call('HSET', KEYS[2], 'stage', ARGV[2], 'fraction', ARGV[3])
end
if ARGV[6] == '1' then redis.call('XCLAIM', KEYS[1], ARGV[4], ARGV[1], 0, ARGV[5], 'JUSTID') end
return tonumber(redis.call('HGET', KEYS[2], 'cancel') or '0')
)lua");

// KEYS: queue, job, upload, result. ARGV: group, entry, owner, state, finished_ms, error, stats,
// headers, content_type, ttl_s, body. The first outcome written wins; later ones are dropped.
const std::string kFinish = std::string(R"lua(
local s = redis.call('HGET', KEYS[2], 'state')
local owner = redis.call('HGET', KEYS[2], 'owner')
if owner == ARGV[3] then redis.call('XACK', KEYS[1], ARGV[1], ARGV[2]); redis.call('XDEL', KEYS[1], ARGV[2]) end
if not s or owner ~= ARGV[3] or )lua") +
                            kTerminal + R"lua( then return 0 end
if ARGV[4] == 'succeeded' then redis.call('SET', KEYS[4], ARGV[11], 'EX', ARGV[10]) end
redis.call('HSET', KEYS[2], 'state', ARGV[4], 'finished_ms', ARGV[5], 'error', ARGV[6], 'stats', ARGV[7],
  'headers', ARGV[8], 'content_type', ARGV[9])
if ARGV[4] == 'succeeded' then redis.call('HSET', KEYS[2], 'fraction', '1') end
redis.call('HDEL', KEYS[2], 'request')
redis.call('EXPIRE', KEYS[2], ARGV[10]); redis.call('DEL', KEYS[3])
)lua" + idempotency_key_follows("KEYS[2]", "'EXPIRE', idem, ARGV[10]") +
                            "return 1\n";

// KEYS: queue, job. ARGV: group, entry, owner, id. A job this replica gives up (shutdown) goes back
// to the queue as a new entry; the attempt does not count.
const std::string kRequeue = std::string(R"lua(
local s = redis.call('HGET', KEYS[2], 'state')
local mine = redis.call('HGET', KEYS[2], 'owner') == ARGV[3]
if mine or not s then redis.call('XACK', KEYS[1], ARGV[1], ARGV[2]); redis.call('XDEL', KEYS[1], ARGV[2]) end
if not s or not mine or )lua") +
                             kTerminal + R"lua( then return 0 end
redis.call('HSET', KEYS[2], 'state', 'queued', 'stage', '', 'fraction', '0', 'owner', '')
redis.call('HINCRBY', KEYS[2], 'attempts', -1)
redis.call('HSET', KEYS[2], 'entry', redis.call('XADD', KEYS[1], '*', 'id', ARGV[4]))
return 1
)lua";

// KEYS: job, upload, result. ARGV: finished_ms, error, ttl_s. Returns 0 (no job), 2 (finished:
// forgotten) or 1 (cancel requested; a job no replica has claimed yet is cancelled at once).
const std::string kCancel = std::string(R"lua(
local s = redis.call('HGET', KEYS[1], 'state')
if not s then return 0 end
if )lua") + kTerminal + R"lua( then
  )lua" + idempotency_key_follows("KEYS[1]", "'DEL', idem") +
                            R"lua(
  redis.call('DEL', KEYS[1], KEYS[2], KEYS[3]); return 2
end
redis.call('HSET', KEYS[1], 'cancel', '1')
if s == 'queued' then
  redis.call('HSET', KEYS[1], 'state', 'cancelled', 'finished_ms', ARGV[1], 'error', ARGV[2])
  redis.call('HDEL', KEYS[1], 'request')
  redis.call('EXPIRE', KEYS[1], ARGV[3]); redis.call('DEL', KEYS[2])
  )lua" + idempotency_key_follows("KEYS[1]", "'EXPIRE', idem, ARGV[3]") +
                            R"lua(
end
return 1
)lua";

// KEYS: queue. ARGV: group, self, idle_ms. Removes consumers (replicas that are gone) holding no
// entry and silent for idle_ms; one with pending entries stays, or its jobs would be stranded.
const std::string kReapConsumers = R"lua(
local removed = 0
for _, c in ipairs(redis.call('XINFO', 'CONSUMERS', KEYS[1], ARGV[1])) do
  local f = {}
  for i = 1, #c, 2 do f[c[i]] = c[i + 1] end
  if f['name'] ~= ARGV[2] and tonumber(f['pending']) == 0 and tonumber(f['idle']) > tonumber(ARGV[3]) then
    redis.call('XGROUP', 'DELCONSUMER', KEYS[1], ARGV[1], f['name'])
    removed = removed + 1
  end
end
return removed
)lua";

// Strings from uploads (decoder messages quote bytes) may be invalid UTF-8: replaced, never thrown.
std::string json_text(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string consumer_name() {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  return std::string(host) + "-" + std::to_string(::getpid()) + "-" + random_id().substr(0, 8);
}

nlohmann::json problem_to_json(const Problem& p) {
  return {{"status", p.status}, {"slug", p.slug},   {"title", p.title},
          {"detail", p.detail}, {"extra", p.extra}, {"retry_after_s", p.retry_after_s}};
}

Problem problem_from_json(const nlohmann::json& j) {
  Problem p;
  p.status = j.value("status", 500);
  p.slug = j.value("slug", "internal");
  p.title = j.value("title", "Internal error");
  p.detail = j.value("detail", "");
  p.extra = j.value("extra", nlohmann::json::object());
  p.retry_after_s = j.value("retry_after_s", 0);
  return p;
}

JobState state_from_text(const std::string& s) {
  for (JobState st : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed, JobState::Cancelled})
    if (s == to_string(st)) return st;
  return JobState::Failed;
}

double number_or_zero(const std::string& text) {
  try {
    return text.empty() ? 0.0 : std::stod(text);
  } catch (const std::exception&) {
    return 0.0;
  }
}

// Only the extension of an uploaded file name is stored (it can declare the type): names may carry
// patient identifiers.
std::string name_by_extension(const std::string& filename) {
  const auto dot = filename.rfind('.');
  if (dot == std::string::npos || filename.find('/', dot) != std::string::npos) return {};
  auto start = dot;
  if (dot > 0 && filename.substr(dot) == ".gz") start = std::min(dot, filename.rfind('.', dot - 1));
  return "upload" + filename.substr(start);
}

// What a worker needs to redo the HTTP thread's validation: the query and the upload's declared type.
nlohmann::json request_json(const HttpRequest& r) {
  nlohmann::json query = nlohmann::json::array();
  for (const auto& [k, v] : r.query) query.push_back({k, v});
  return {{"query", query},
          {"content_type", r.upload->content_type},
          {"filename", name_by_extension(r.upload->filename)},
          {"multipart", r.upload->multipart}};
}

HttpRequest request_from_json(const nlohmann::json& j, std::shared_ptr<const std::string> body) {
  HttpRequest r;
  for (const auto& kv : j.at("query")) r.query.emplace(kv.at(0).get<std::string>(), kv.at(1).get<std::string>());
  Upload u;
  u.body = std::move(body);
  u.content_type = j.value("content_type", "");
  u.filename = j.value("filename", "");
  u.multipart = j.value("multipart", false);
  r.upload = std::move(u);
  return r;
}

}  // namespace

RedisJobBackend::RedisJobBackend(Service& service)
    : service_(service),
      redis_(redis_endpoint(service.config), std::chrono::milliseconds(1000), std::chrono::milliseconds(5000)),
      prefix_(service.config.redis_prefix),
      stream_(prefix_ + ":queue"),
      consumer_(consumer_name()),
      visibility_(static_cast<std::int64_t>(service.config.redis_visibility_s * 1000)) {
  try {
    ensure_group();
    note_reachable(true);
  } catch (const RedisUnavailable& e) {
    note_reachable(false, e.what());  // not fatal: readiness says so until Redis answers
  }
  claimer_ = std::thread([this] { claim_loop(); });
  keeper_ = std::thread([this] { keep_loop(); });
}

RedisJobBackend::~RedisJobBackend() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  claimer_.join();
  keeper_.join();
  // This replica leaves the group unless it still holds entries (then others reclaim them); with
  // both threads stopped nothing can add one in between.
  try {
    const RedisReply pending = redis_.command({"XPENDING", stream_, kGroup, "-", "+", "1", consumer_});
    if (pending.type == RedisReply::Type::Array && pending.elements.empty())
      redis_.command({"XGROUP", "DELCONSUMER", stream_, kGroup, consumer_});
  } catch (const RedisUnavailable&) {}
}

void RedisJobBackend::note_reachable(bool reachable, const std::string& why) {
  const bool was = reachable_.exchange(reachable);
  {
    std::lock_guard lock(mutex_);
    unreachable_why_ = reachable ? "" : why;
  }
  if (was != reachable)
    log_event(reachable ? "info" : "warn", {{"msg", reachable ? "job store reachable" : "job store unreachable"},
                                            {"store", redis_.endpoint().describe()},
                                            {"detail", why}});
}

void RedisJobBackend::note_failure(const RedisUnavailable& e) {
  if (!e.answered()) note_reachable(false, e.what());  // an error reply (e.g. OOM) means Redis is up
}

void RedisJobBackend::throw_unavailable(const RedisUnavailable& e, const char* doing) {
  note_failure(e);
  Problem p = make_problem(503, std::string("the job store (Redis at ") + redis_.endpoint().describe() + ") " +
                                    (e.answered() ? "refused the command" : "is unreachable") +
                                    ", so the job cannot be " + doing + "; synchronous POST /v1/optimize still works");
  p.retry_after_s = 5;
  service_.metrics.add_counter("medmesh_rejected_total", {{"reason", "store_unavailable"}});
  throw ProblemError(std::move(p));
}

void RedisJobBackend::ensure_group() {
  const RedisReply r = redis_.command({"XGROUP", "CREATE", stream_, kGroup, "0", "MKSTREAM"});
  if (r.is_error() && r.text.rfind("BUSYGROUP", 0) != 0) throw RedisUnavailable("XGROUP CREATE: " + r.text, true);
}

JobBackend::Submission RedisJobBackend::submit(const HttpRequest& request, const std::optional<IdempotencyKey>& key) {
  if (service_.draining) {
    Problem p = make_problem(503, "the service is shutting down");
    p.retry_after_s = 5;
    throw ProblemError(std::move(p));
  }
  parse_optimize_request(request, service_.models);  // validation only: the worker parses again
  const std::string id = random_id();
  const std::int64_t created = now_ms();
  const auto deadline_ms = created + static_cast<std::int64_t>(service_.config.deadline_s * 1000);
  const std::string ttl =
      std::to_string(static_cast<std::int64_t>(service_.config.deadline_s + service_.config.job_ttl_s) + 1);
  const std::string capacity = std::to_string(service_.config.queue);
  const std::string req = json_text(request_json(request));
  const std::string created_text = std::to_string(created), deadline_text = std::to_string(deadline_ms);
  RedisReply r;
  try {
    r = redis_.checked({"EVAL", kSubmit, "4", stream_, job_key(id), upload_key(id),
                        prefix_ + ":idempotency:" + (key ? key->key_digest : "none"), capacity, ttl, req,
                        request.request_id, created_text, deadline_text, id, request.upload->bytes(),
                        key ? key->fingerprint : "", job_key("")});
  } catch (const RedisUnavailable& e) {
    throw_unavailable(e, "queued");
  }
  note_reachable(true);
  if (r.type == RedisReply::Type::String) {
    if (r.text == "reused") throw idempotency_key_reused();
    auto existing = status(r.text);
    if (!existing) throw idempotency_key_in_flight();  // forgotten since the script ran: retry
    return {std::move(*existing), true};
  }
  if (r.integer == 0) {
    service_.metrics.add_counter("medmesh_rejected_total", {{"reason", "queue_full"}});
    Problem p = make_problem(
        503, "the shared job queue is full (" + capacity + " jobs queued or running across all replicas); retry later");
    p.retry_after_s = 2;
    throw ProblemError(std::move(p));
  }
  JobStatus s;
  s.id = id;
  s.request_id = request.request_id;
  return {std::move(s)};
}

std::optional<JobStatus> RedisJobBackend::status(const std::string& id) {
  RedisReply r;
  try {
    r = redis_.checked({"HMGET", job_key(id), "state", "stage", "fraction", "cancel", "attempts", "request_id",
                        "created_ms", "finished_ms", "error", "stats"});
  } catch (const RedisUnavailable& e) {
    throw_unavailable(e, "looked up");
  }
  const auto& f = r.elements;
  if (f.size() != 10 || f[0].is_nil()) return std::nullopt;
  JobStatus s;
  s.id = id;
  s.state = state_from_text(f[0].text);
  s.stage = f[1].text;
  s.fraction = number_or_zero(f[2].text);
  s.cancel_requested = f[3].text == "1";
  s.attempts = static_cast<int>(number_or_zero(f[4].text));
  s.request_id = f[5].text;
  const double now = static_cast<double>(now_ms());
  s.age_s = std::max(0.0, (now - number_or_zero(f[6].text)) / 1000.0);
  if (!f[7].is_nil())
    s.expires_in_s = std::max(0.0, service_.config.job_ttl_s - (now - number_or_zero(f[7].text)) / 1000.0);
  if (!f[8].text.empty()) s.error = problem_from_json(nlohmann::json::parse(f[8].text, nullptr, false));
  if (!f[9].text.empty()) s.stats = nlohmann::json::parse(f[9].text, nullptr, false);
  if (!s.stats.is_object()) s.stats = nlohmann::json::object();
  return s;
}

std::optional<StoredResult> RedisJobBackend::result(const std::string& id) {
  RedisReply head, body;
  try {
    head = redis_.checked({"HMGET", job_key(id), "content_type", "headers"});
    body = redis_.checked({"GET", result_key(id)});
  } catch (const RedisUnavailable& e) {
    throw_unavailable(e, "read");
  }
  if (head.elements.size() != 2 || head.elements[0].is_nil() || body.is_nil()) return std::nullopt;
  StoredResult out;
  out.content_type = head.elements[0].text;
  out.body = std::make_shared<const std::string>(std::move(body.text));
  const nlohmann::json headers = nlohmann::json::parse(head.elements[1].text, nullptr, false);
  if (headers.is_array())
    for (const auto& h : headers)
      if (h.is_array() && h.size() == 2 && h[0].is_string() && h[1].is_string())
        out.headers.emplace_back(h[0].get<std::string>(), h[1].get<std::string>());
  return out;
}

std::optional<JobBackend::Removal> RedisJobBackend::cancel_or_forget(const std::string& id) {
  const std::string error = json_text(problem_to_json(make_problem(410, "job cancelled before it started")));
  const std::string ttl = std::to_string(static_cast<std::int64_t>(service_.config.job_ttl_s) + 1);
  RedisReply r;
  try {
    r = redis_.checked(
        {"EVAL", kCancel, "3", job_key(id), upload_key(id), result_key(id), std::to_string(now_ms()), error, ttl});
  } catch (const RedisUnavailable& e) {
    throw_unavailable(e, "cancelled");
  }
  if (r.integer == 0) return std::nullopt;
  if (r.integer == 2) return Removal{true, {}};
  auto s = status(id);
  if (!s) return Removal{true, {}};
  return Removal{false, std::move(*s)};
}

std::optional<std::string> RedisJobBackend::unavailable_reason() {
  if (reachable_) return std::nullopt;
  std::lock_guard lock(mutex_);
  return "job store unreachable (" + unreachable_why_ + ")";
}

void RedisJobBackend::refresh_gauges(Metrics& metrics) {
  metrics.set_gauge("medmesh_job_store_up", {}, reachable_ ? 1 : 0);
  try {
    const RedisReply r = redis_.checked({"XLEN", stream_});
    metrics.set_gauge("medmesh_shared_queue_depth", {}, static_cast<double>(r.integer));
  } catch (const RedisUnavailable& e) {
    note_failure(e);
  }
  std::lock_guard lock(mutex_);
  metrics.set_gauge("medmesh_jobs_held", {}, static_cast<double>(held_.size()));
}

void RedisJobBackend::stop_claiming() {
  claiming_ = false;
  wake_.notify_all();
}

void RedisJobBackend::claim_loop() {
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      if (stop_) return;
      if (!claiming_) {
        wake_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_; });
        continue;
      }
    }
    // Claim only for an idle worker, so that a job never waits here while another replica is free.
    if (!service_.pool.wait_for_idle_worker(std::chrono::milliseconds(100))) continue;
    try {
      claim_one();
    } catch (const std::exception& e) {
      if (const auto* u = dynamic_cast<const RedisUnavailable*>(&e))
        note_failure(*u);
      else
        log_event("error", {{"msg", "claiming a job failed"}, {"error", e.what()}});
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(500), [this] { return stop_; });
    }
  }
}

void RedisJobBackend::claim_one() {
  // First a stale entry of a replica that stopped renewing its claim, else a new one. XAUTOCLAIM
  // scans a bounded stretch of the pending list per call: its cursor carries the scan on.
  const std::string idle = std::to_string(visibility_.count());
  RedisReply r = redis_.command({"XAUTOCLAIM", stream_, kGroup, consumer_, idle, autoclaim_cursor_, "COUNT", "1"});
  if (r.is_error() && r.text.rfind("NOGROUP", 0) == 0) return ensure_group();  // Redis restarted empty
  if (r.is_error()) throw RedisUnavailable("XAUTOCLAIM: " + r.text, true);
  note_reachable(true);
  if (!r.elements.empty() && r.elements[0].type == RedisReply::Type::String) autoclaim_cursor_ = r.elements[0].text;
  RedisReply* entries = r.elements.size() >= 2 ? &r.elements[1] : nullptr;
  if (!entries || entries->elements.empty()) {
    r = redis_.command(
        {"XREADGROUP", "GROUP", kGroup, consumer_, "COUNT", "1", "BLOCK", "1000", "STREAMS", stream_, ">"},
        std::chrono::milliseconds(1000));
    if (r.is_error() && r.text.rfind("NOGROUP", 0) == 0) return ensure_group();
    if (r.is_error()) throw RedisUnavailable("XREADGROUP: " + r.text, true);
    if (r.is_nil() || r.elements.empty() || r.elements[0].elements.size() < 2) return;
    entries = &r.elements[0].elements[1];
    if (entries->elements.empty()) return;
  }
  RedisReply& entry = entries->elements[0];  // [entry id, [field, value, ...]]
  if (entry.elements.size() < 2 || entry.elements[1].elements.size() < 2) return;
  start_job(entry.elements[0].text, entry.elements[1].elements[1].text);
}

void RedisJobBackend::start_job(const std::string& entry, const std::string& id) {
  {
    // Our own claim came back through XAUTOCLAIM (a renewal was late): we still run it.
    std::lock_guard lock(mutex_);
    if (held_.count(id)) return;
  }
  const std::string ttl = std::to_string(static_cast<std::int64_t>(service_.config.job_ttl_s) + 1);
  const std::string max_attempts = std::to_string(service_.config.redis_max_attempts);
  const std::string poison = json_text(
      problem_to_json(make_problem(500, "the job was started " + max_attempts +
                                            " times and each time the replica running it stopped before it finished "
                                            "(killed, out of memory or lost); it is not retried again")));
  RedisReply r = redis_.checked({"EVAL", kClaim, "3", stream_, job_key(id), upload_key(id), kGroup, entry, max_attempts,
                                 consumer_, std::to_string(now_ms()), poison, ttl});
  if (r.elements.size() < 5) {
    if (!r.elements.empty() && r.elements[0].integer < 0)
      log_event("warn", {{"msg", "job failed: too many attempts"}, {"job", id}});
    return;
  }
  auto& f = r.elements;
  RedisReply upload = redis_.checked({"GET", upload_key(id)});
  const std::string request_id = f[2].text;
  const auto remaining = std::chrono::milliseconds(static_cast<std::int64_t>(number_or_zero(f[3].text)) - now_ms());
  const Clock::time_point deadline = Clock::now() + remaining;
  auto body = std::make_shared<const std::string>(std::move(upload.text));
  Held held;
  held.entry = entry;
  held.cancel_seen = f[4].text == "1";
  held.renewed = Clock::now();
  std::shared_ptr<const OptimizeRequest> parsed;
  std::optional<Problem> invalid;
  try {
    parsed = std::make_shared<const OptimizeRequest>(
        parse_optimize_request(request_from_json(nlohmann::json::parse(f[1].text), body), service_.models));
  } catch (const Error& e) {  // e.g. a model this replica does not have
    invalid = problem_from_error(e);
  } catch (const nlohmann::json::exception&) {
    invalid = make_problem(500, "the stored request could not be read");
  }
  const auto finished = [this](const Job& job, double) { on_job_finished(job); };
  held.job = invalid ? std::make_shared<Job>(id, request_id, deadline, Job::Work{}, finished)
                     : make_optimize_job(parsed, body, id, request_id, deadline, service_, finished);
  if (held.cancel_seen) held.job->cancel();
  std::shared_ptr<Job> job = held.job;
  {
    std::lock_guard lock(mutex_);
    held_[id] = held;
  }
  if (invalid) return job->finish_unrun(*invalid);
  // Synchronous requests share the pool: a full local queue only delays the job; draining gives it back.
  for (;;) {
    const WorkerPool::Admission a = service_.pool.submit(job);
    if (a == WorkerPool::Admission::Accepted) return;
    if (a == WorkerPool::Admission::Draining) break;
    std::unique_lock lock(mutex_);
    if (wake_.wait_for(lock, std::chrono::milliseconds(50), [this] { return stop_; })) break;
  }
  {
    std::lock_guard lock(mutex_);
    held_.erase(id);
  }
  requeue(held, id);
}

void RedisJobBackend::on_job_finished(const Job& job) {
  // Runs on the worker that finished the job. The entry stays in held_ (its claim renewed) until
  // the outcome is written: a large result may take longer than the visibility timeout to send.
  Held held;
  {
    std::lock_guard lock(mutex_);
    const auto it = held_.find(job.id());
    if (it == held_.end()) return;
    it->second.finishing = true;
    held = it->second;
  }
  try {
    if (!held.ownership_lost) {
      // Cancelled without a DELETE: this replica is shutting down and gives the job back.
      if (job.snapshot().state == JobState::Cancelled && !held.cancel_seen)
        requeue(held, job.id());
      else
        record_outcome(held, job);
    }
  } catch (const RedisUnavailable& e) {
    // The entry stays claimed by us; once our claim is stale another replica runs the job again.
    note_failure(e);
    log_event("warn", {{"msg", "job outcome not stored; it will run again"}, {"job", job.id()}});
  } catch (const std::exception& e) {
    log_event("error", {{"msg", "job outcome not stored"}, {"job", job.id()}, {"error", e.what()}});
  }
  {
    std::lock_guard lock(mutex_);
    held_.erase(job.id());
  }
  wake_.notify_all();
}

void RedisJobBackend::requeue(const Held& held, const std::string& id) {
  redis_.checked({"EVAL", kRequeue, "2", stream_, job_key(id), kGroup, held.entry, consumer_, id});
}

void RedisJobBackend::record_outcome(const Held& held, const Job& job) {
  const Job::Snapshot s = job.snapshot();
  std::string stats = "{}", headers = "[]", content_type;
  std::string_view body;
  std::optional<Problem> error = s.error;
  JobState state = s.state;
  if (state == JobState::Succeeded && s.result) {
    if (s.result->body.size() > service_.config.max_result_bytes()) {
      state = JobState::Failed;
      error = make_problem(413, "the result (" + std::to_string(s.result->body.size()) +
                                    " bytes) is larger than --max-result-mb allows in the job store");
    } else {
      const StoredResult r = stored_result(s.result);
      nlohmann::json h = nlohmann::json::array();
      for (const auto& [k, v] : r.headers) h.push_back({k, v});
      headers = json_text(h);
      stats = json_text(result_stats(*s.result));
      content_type = r.content_type;
      body = s.result->body;
    }
  }
  const std::string error_text = error ? json_text(problem_to_json(*error)) : "";
  const std::string ttl = std::to_string(static_cast<std::int64_t>(service_.config.job_ttl_s) + 1);
  redis_.checked({"EVAL", kFinish, "4", stream_, job_key(job.id()), upload_key(job.id()), result_key(job.id()), kGroup,
                  held.entry, consumer_, to_string(state), std::to_string(now_ms()), error_text, stats, headers,
                  content_type, ttl, body});
}

void RedisJobBackend::keep_loop() {
  // Progress and the cancel flag every 100 ms; each claim renewed at a quarter of the visibility
  // timeout, counted from its last renewal that succeeded.
  const auto tick = std::chrono::milliseconds(100);
  const auto renew_every = std::max<Clock::duration>(tick, visibility_ / 4);
  const auto reap_every = std::chrono::minutes(1);
  auto last_reap = Clock::now();
  for (;;) {
    std::vector<std::pair<std::string, Held>> held;
    {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, tick, [this] { return stop_; });
      if (stop_) return;
      held.assign(held_.begin(), held_.end());
    }
    bool answered = true;
    for (const auto& [id, h] : held) {
      try {
        const bool renew = Clock::now() - h.renewed >= renew_every;
        const Job::Snapshot s = h.job->snapshot();
        const RedisReply r =
            redis_.checked({"EVAL", kProgress, "2", stream_, job_key(id), consumer_, h.finishing ? "" : s.stage,
                            std::to_string(s.fraction), kGroup, h.entry, renew ? "1" : "0"});
        std::lock_guard lock(mutex_);
        const auto it = held_.find(id);
        if (it == held_.end()) continue;
        if (renew) it->second.renewed = Clock::now();
        if (r.integer == 0) continue;
        (r.integer < 0 ? it->second.ownership_lost : it->second.cancel_seen) = true;
        if (r.integer < 0)
          log_event("warn", {{"msg", "job taken over by another replica; stopping here"}, {"job", id}});
        it->second.job->cancel();
      } catch (const RedisUnavailable& e) {
        note_failure(e);
        answered = answered && e.answered();
      }
    }
    try {
      if (held.empty()) redis_.checked({"PING"});
      if (Clock::now() - last_reap >= reap_every) {
        last_reap = Clock::now();
        const auto idle = std::max<std::chrono::milliseconds>(std::chrono::hours(1), visibility_ * 100);
        redis_.checked({"EVAL", kReapConsumers, "1", stream_, kGroup, consumer_, std::to_string(idle.count())});
      }
      if (answered) note_reachable(true);
    } catch (const RedisUnavailable& e) {
      note_failure(e);
    }
  }
}

}  // namespace medmesh::server
