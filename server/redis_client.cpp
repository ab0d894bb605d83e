// hiredis's blocking API with one context per borrowed connection (a context is not thread-safe);
// connections that failed are closed rather than returned, so the pool heals once Redis is back.
#include "redis_client.hpp"

#include <sys/time.h>

#include <charconv>

#include <hiredis/hiredis.h>

#include "medmesh/error.hpp"

namespace medmesh::server {
namespace {

timeval to_timeval(std::chrono::milliseconds ms) {
  return timeval{static_cast<time_t>(ms.count() / 1000), static_cast<suseconds_t>((ms.count() % 1000) * 1000)};
}

RedisReply copy_reply(const redisReply& r) {
  RedisReply out;
  switch (r.type) {
    case REDIS_REPLY_INTEGER:
      out.type = RedisReply::Type::Integer;
      out.integer = r.integer;
      break;
    case REDIS_REPLY_STRING:
    case REDIS_REPLY_STATUS:
    case REDIS_REPLY_ERROR:
      out.type = r.type == REDIS_REPLY_STRING   ? RedisReply::Type::String
                 : r.type == REDIS_REPLY_STATUS ? RedisReply::Type::Status
                                                : RedisReply::Type::Error;
      out.text.assign(r.str, r.len);
      break;
    case REDIS_REPLY_ARRAY:
      out.type = RedisReply::Type::Array;
      out.elements.reserve(r.elements);
      for (std::size_t i = 0; i < r.elements; ++i) out.elements.push_back(copy_reply(*r.element[i]));
      break;
    default: break;  // NIL
  }
  return out;
}

// The reply to one command, or null with c->err set on an I/O failure.
redisReply* send_command(redisContext* c, const std::vector<std::string_view>& args) {
  std::vector<const char*> argv;
  std::vector<std::size_t> lens;
  argv.reserve(args.size());
  lens.reserve(args.size());
  for (const auto& a : args) argv.push_back(a.data()), lens.push_back(a.size());
  return static_cast<redisReply*>(redisCommandArgv(c, static_cast<int>(argv.size()), argv.data(), lens.data()));
}

int parse_port_or_db(std::string_view text, int lo, int hi, const char* what) {
  int v = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  require_argument(ec == std::errc() && end == text.data() + text.size() && v >= lo && v <= hi,
                   std::string("--redis: ") + what + " '" + std::string(text) + "' is not a number in [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

}  // namespace

std::string RedisEndpoint::describe() const {
  return "redis://" + std::string(password.empty() ? "" : "***@") + host + ":" + std::to_string(port) + "/" +
         std::to_string(db);
}

RedisEndpoint parse_redis_url(std::string_view url) {
  constexpr std::string_view scheme = "redis://";
  require_argument(url.substr(0, scheme.size()) == scheme,
                   "--redis must look like redis://host[:port][/db] (rediss:// needs TLS, which hiredis 0.14 lacks)");
  std::string_view rest = url.substr(scheme.size());
  RedisEndpoint e;
  if (const auto at = rest.rfind('@'); at != std::string_view::npos) {
    const std::string_view userinfo = rest.substr(0, at);
    const auto colon = userinfo.find(':');
    if (colon == std::string_view::npos) {
      e.password = std::string(userinfo);
    } else {
      e.username = std::string(userinfo.substr(0, colon));
      e.password = std::string(userinfo.substr(colon + 1));
    }
    rest = rest.substr(at + 1);
  }
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    if (slash + 1 < rest.size()) e.db = parse_port_or_db(rest.substr(slash + 1), 0, 1 << 20, "database");
    rest = rest.substr(0, slash);
  }
  if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    e.port = parse_port_or_db(rest.substr(colon + 1), 1, 65535, "port");
    rest = rest.substr(0, colon);
  }
  require_argument(!rest.empty(), "--redis: the URL names no host");
  e.host = std::string(rest);
  return e;
}

void RedisPool::ContextDeleter::operator()(redisContext* c) const { redisFree(c); }

RedisPool::RedisPool(RedisEndpoint endpoint, std::chrono::milliseconds connect_timeout,
                     std::chrono::milliseconds command_timeout)
    : endpoint_(std::move(endpoint)), connect_timeout_(connect_timeout), command_timeout_(command_timeout) {}

RedisPool::~RedisPool() = default;

RedisPool::Context RedisPool::connect() const {
  Context c(redisConnectWithTimeout(endpoint_.host.c_str(), endpoint_.port, to_timeval(connect_timeout_)));
  if (!c) throw RedisUnavailable("cannot allocate a Redis connection");
  if (c->err) throw RedisUnavailable("cannot connect to " + endpoint_.describe() + ": " + c->errstr);
  redisSetTimeout(c.get(), to_timeval(command_timeout_));
  const auto run = [&](const std::vector<std::string_view>& args, const char* what) {
    redisReply* r = send_command(c.get(), args);
    if (!r) throw RedisUnavailable(std::string("Redis ") + what + " failed: " + c->errstr);
    const bool failed = r->type == REDIS_REPLY_ERROR;
    const std::string message = failed ? std::string(r->str, r->len) : "";
    freeReplyObject(r);
    if (failed) throw RedisUnavailable(std::string("Redis refused ") + what + ": " + message);
  };
  if (!endpoint_.password.empty()) {
    if (endpoint_.username.empty())
      run({"AUTH", endpoint_.password}, "AUTH");
    else
      run({"AUTH", endpoint_.username, endpoint_.password}, "AUTH");
  }
  if (endpoint_.db != 0) run({"SELECT", std::to_string(endpoint_.db)}, "SELECT");
  return c;
}

RedisReply RedisPool::send(Context& c, const std::vector<std::string_view>& args,
                           std::chrono::milliseconds extra_timeout) {
  if (extra_timeout.count() > 0) redisSetTimeout(c.get(), to_timeval(command_timeout_ + extra_timeout));
  redisReply* raw = send_command(c.get(), args);
  if (!raw) {
    const std::string why = c->errstr;
    c.reset();  // a context that failed is never reused
    throw RedisUnavailable("Redis at " + endpoint_.describe() + " failed: " + why);
  }
  RedisReply reply = copy_reply(*raw);
  freeReplyObject(raw);
  if (extra_timeout.count() > 0) redisSetTimeout(c.get(), to_timeval(command_timeout_));
  return reply;
}

RedisReply RedisPool::command(const std::vector<std::string_view>& args, std::chrono::milliseconds extra_timeout) {
  Context c;
  {
    std::lock_guard lock(mutex_);
    if (!idle_.empty()) {
      c = std::move(idle_.back());
      idle_.pop_back();
    }
  }
  RedisReply reply;
  if (c) {
    try {
      reply = send(c, args, extra_timeout);
    } catch (const RedisUnavailable&) {
      std::lock_guard lock(mutex_);
      idle_.clear();  // they were opened before the same failure
    }
  }
  if (!c) {
    c = connect();
    reply = send(c, args, extra_timeout);
  }
  std::lock_guard lock(mutex_);
  idle_.push_back(std::move(c));
  return reply;
}

RedisReply RedisPool::checked(const std::vector<std::string_view>& args) {
  RedisReply r = command(args);
  if (r.is_error())
    throw RedisUnavailable("Redis refused " + std::string(args.empty() ? "" : args[0]) + ": " + r.text, true);
  return r;
}

}  // namespace medmesh::server
