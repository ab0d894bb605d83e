#pragma once
// A small synchronous Redis client over hiredis 0.14 (Debian's libhiredis-dev): RAII replies, a
// pool of connections shared by threads, AUTH/SELECT on connect and reconnect after any I/O error.
// Written by hand because hiredis is a C API and Debian ships no maintained C++ wrapper for it.
// hiredis 0.14 has no TLS: keep Redis on a private network (docs/scaling.md).
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct redisContext;

namespace medmesh::server {

// Where Redis is: redis://[[user]:password@]host[:port][/db]. The password, if any, is a secret:
// describe() never prints it.
struct RedisEndpoint {
  std::string host = "127.0.0.1";
  int port = 6379;
  int db = 0;
  std::string username;  // an ACL user (Redis 6+); empty: the default user
  std::string password;  // empty: no AUTH
  std::string describe() const;
};
// Throws Error(InvalidArgument) for anything but redis://host[:port][/db] with an optional password.
RedisEndpoint parse_redis_url(std::string_view url);

// A command did not succeed: Redis is unreachable (connection or I/O failure), or it answered and
// refused (an error reply such as OOM under maxmemory: answered() is true, the store is up).
class RedisUnavailable : public std::runtime_error {
 public:
  explicit RedisUnavailable(const std::string& message, bool answered = false)
      : std::runtime_error(message), answered_(answered) {}
  bool answered() const noexcept { return answered_; }

 private:
  bool answered_;
};

// One reply, copied out of hiredis's tree.
struct RedisReply {
  enum class Type { Nil, Integer, String, Status, Error, Array };
  Type type = Type::Nil;
  long long integer = 0;
  std::string text;  // String, Status and Error
  std::vector<RedisReply> elements;

  bool is_nil() const { return type == Type::Nil; }
  bool is_error() const { return type == Type::Error; }
};

class RedisPool {
 public:
  // connect_timeout bounds connecting; command_timeout bounds each reply (blocking reads add theirs).
  RedisPool(RedisEndpoint endpoint, std::chrono::milliseconds connect_timeout,
            std::chrono::milliseconds command_timeout);
  ~RedisPool();
  RedisPool(const RedisPool&) = delete;
  RedisPool& operator=(const RedisPool&) = delete;

  // Sends one command (binary-safe arguments) on a pooled connection. A pooled connection that fails
  // (Redis restarted, an idle connection closed) is dropped with every other idle one and the
  // command sent once more on a new connection; callers make their scripts safe to repeat. Throws
  // RedisUnavailable when that fails too; a Redis error reply is returned as Type::Error.
  // `extra_timeout` is added to the reply timeout (XREADGROUP BLOCK).
  RedisReply command(const std::vector<std::string_view>& args,
                     std::chrono::milliseconds extra_timeout = std::chrono::milliseconds(0));
  // As command(), but an error reply throws RedisUnavailable(answered) too.
  RedisReply checked(const std::vector<std::string_view>& args);

  const RedisEndpoint& endpoint() const { return endpoint_; }

 private:
  struct ContextDeleter {
    void operator()(redisContext* c) const;
  };
  using Context = std::unique_ptr<redisContext, ContextDeleter>;
  Context connect() const;
  RedisReply send(Context& c, const std::vector<std::string_view>& args, std::chrono::milliseconds extra_timeout);

  const RedisEndpoint endpoint_;
  const std::chrono::milliseconds connect_timeout_;
  const std::chrono::milliseconds command_timeout_;
  std::mutex mutex_;
  std::vector<Context> idle_;
};

}  // namespace medmesh::server
