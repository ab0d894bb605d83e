// cpp-httplib 0.11.4 (Debian) behind our own types. Order of one request: the connection gate
// (whole header block within its deadline and size, connections per client; connection_gate.hpp)
// → an HTTP thread, or the probe lane for /healthz and /readyz → expect-100 check (same
// checks as pre-routing, before the client sends the body) → pre-routing (request id, CORS,
// 404/405, token, Content-Length/Transfer-Encoding/Content-Encoding/type checks) → our handler
// (a counting receiver reads the body) → logger (JSON log line and request metrics).
#include "http_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <sstream>

#include "connection_gate.hpp"
#include "logging.hpp"
#include "medmesh/error.hpp"
#include "problem.hpp"

// Last: its <resolv.h> defines _res, which breaks Eigen headers included after it.
#include <httplib.h>

namespace medmesh::server {
namespace {

// A blocking socket as httplib's Stream, with per-call read and write timeouts (httplib's own
// SocketStream is not part of the Debian package's headers).
class ConnectionStream : public httplib::Stream {
 public:
  ConnectionStream(int fd, int read_timeout_ms, int write_timeout_ms)
      : fd_(fd), read_timeout_ms_(read_timeout_ms), write_timeout_ms_(write_timeout_ms) {}
  bool is_readable() const override { return wait(POLLIN, read_timeout_ms_); }
  bool is_writable() const override { return wait(POLLOUT, write_timeout_ms_); }
  ssize_t read(char* ptr, size_t size) override {
    if (!is_readable()) return -1;
    ssize_t n;
    while ((n = ::recv(fd_, ptr, size, 0)) < 0 && errno == EINTR) {}
    return n;
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (!is_writable()) return -1;
    ssize_t n;
    while ((n = ::send(fd_, ptr, size, MSG_NOSIGNAL)) < 0 && errno == EINTR) {}
    return n;
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(::getpeername, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(::getsockname, ip, port); }
  socket_t socket() const override { return fd_; }

 private:
  bool wait(short events, int timeout_ms) const {
    pollfd p{fd_, events, 0};
    int n;
    while ((n = ::poll(&p, 1, timeout_ms)) < 0 && errno == EINTR) {}
    return n > 0 && (p.revents & (events | POLLHUP)) != 0 && (p.revents & (POLLERR | POLLNVAL)) == 0;
  }
  void address(int (*get)(int, sockaddr*, socklen_t*), std::string& ip, int& port) const {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    ip.clear();
    port = 0;
    if (get(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return;
    char text[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET) {
      const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
      ::inet_ntop(AF_INET, &a->sin_addr, text, sizeof text);
      port = ntohs(a->sin_port);
    } else if (addr.ss_family == AF_INET6) {
      const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
      ::inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof text);
      port = ntohs(a->sin6_port);
    }
    ip = text;
  }

  int fd_, read_timeout_ms_, write_timeout_ms_;
};

// Exposes the listening socket so the backlog can be raised from 0.11.4's fixed 5 (bursts of new
// connections would otherwise be dropped and retried by the client a second later), and hands
// each accepted connection to `on_accept` (the gate) instead of straight to an HTTP thread.
class Server : public httplib::Server {
 public:
  void set_backlog(int backlog) { ::listen(svr_sock_, backlog); }
  // Reads, answers and closes one connection whose header block has arrived (one request per
  // connection: keep-alive is off).
  void serve_connection(int fd) {
    {
      ConnectionStream stream(fd, static_cast<int>(read_timeout_sec_ * 1000 + read_timeout_usec_ / 1000),
                              static_cast<int>(write_timeout_sec_ * 1000 + write_timeout_usec_ / 1000));
      bool closed = false;
      process_request(stream, true, closed, nullptr);
    }
    ::shutdown(fd, SHUT_RDWR);
    ::close(fd);
  }
  std::function<void(int)> on_accept;

 private:
  bool process_and_close_socket(socket_t sock) override {
    on_accept(sock);
    return true;
  }
};

// The task queue httplib's accept loop feeds: it runs each task at once on the accepting thread,
// where the task (Server::process_and_close_socket above) only parks the socket in the gate.
// shutdown() is the end of the accept loop: drain what the gate and the threads still hold.
class AcceptedConnections : public httplib::TaskQueue {
 public:
  explicit AcceptedConnections(std::function<void()> drain) : drain_(std::move(drain)) {}
  void enqueue(std::function<void()> task) override { task(); }
  void shutdown() override { drain_(); }

 private:
  std::function<void()> drain_;
};

// Per-request bookkeeping from pre-routing to the logger; one connection = one thread, and
// keep-alive is off, so thread-local state belongs to exactly one request at a time.
struct RequestContext {
  bool active = false;
  Clock::time_point start;
  std::string route = "unmatched";
  std::size_t bytes_in = 0;
  // A 415 decided from the headers of an upload within the size limit: answered once the body has
  // been read and discarded, because closing on an unread body resets the connection and the
  // client never sees the problem.
  std::optional<Problem> after_body;
};
thread_local RequestContext current;

const std::regex& request_id_pattern() {
  static const std::regex re("[A-Za-z0-9._-]{1,64}");
  return re;
}

std::string media_type(const std::string& header) {
  std::string t = header.substr(0, header.find(';'));
  t.erase(std::remove_if(t.begin(), t.end(), [](unsigned char c) { return std::isspace(c); }), t.end());
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return t;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= static_cast<unsigned char>(a[i] ^ b[i % std::max<std::size_t>(b.size(), 1)]);
  return diff == 0;
}

constexpr std::size_t kMaxBodylessBytes = 64 * 1024;  // bodies on GET/DELETE are ignored, never large

bool parse_content_length(const std::string& text, std::uint64_t& out) {
  if (text.empty() || text.size() > 19) return false;  // 19 digits always fit 64 bits
  out = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return false;
    out = out * 10 + static_cast<std::uint64_t>(c - '0');
  }
  return true;
}

}  // namespace

struct HttpServer::Impl {
  Service& service;
  Router router;
  Server server;
  // Declared before the pools, so destroyed after them: their queued connections hold the gate's
  // client slots.
  std::unique_ptr<ConnectionGate> gate;
  std::unique_ptr<httplib::ThreadPool> http_threads;
  // Probes get a thread of their own so that they answer while every HTTP thread holds a
  // synchronous request waiting for a worker.
  std::unique_ptr<httplib::ThreadPool> probe_threads;
  std::string expose_headers =
      "X-Request-Id, Content-Length, ETag, Server-Timing, Location, Retry-After, Content-Disposition, "
      "X-Medmesh-Version, X-Medmesh-Model, "
      "X-Medmesh-Model-Checksum, X-Medmesh-Frame, X-Medmesh-Faces, X-Medmesh-Vertices, X-Medmesh-Volume-Before, "
      "X-Medmesh-Volume-After, X-Medmesh-Slice-Direction, X-Medmesh-Slice-Direction-Estimated, X-Medmesh-Labels, "
      "X-Medmesh-Pipeline, X-Medmesh-Mesh-Grid, X-Medmesh-Slice-Prior, Idempotent-Replayed";

  // Answers depend on Origin when an origin other than "*" is listed. ("*" itself is valid because
  // Access-Control-Allow-Credentials is never sent: the API takes bearer tokens, not cookies.)
  const bool varies_by_origin;

  Impl(Service& s, Router r)
      : service(s),
        router(std::move(r)),
        varies_by_origin(std::any_of(s.config.cors_origins.begin(), s.config.cors_origins.end(),
                                     [](const std::string& o) { return o != "*"; })) {}

  static std::string request_id(const httplib::Response& res) { return res.get_header_value("X-Request-Id"); }

  // A whole response for a connection refused before its request was read (no route, no path).
  static std::string refusal(int status, const std::string& detail) {
    HttpResponse out;
    const std::string id = random_id();
    write_problem(out, make_problem(status, detail), id, "");
    std::string text = "HTTP/1.1 " + std::to_string(status) + " " + reason_phrase(status) + "\r\n" +
                       "Content-Type: " + out.content_type + "\r\nContent-Length: " + std::to_string(out.body.size()) +
                       "\r\nConnection: close\r\nX-Request-Id: " + id + "\r\n";
    if (status == 429 || status == 503) text += "Retry-After: 1\r\n";
    return text + "\r\n" + out.body;
  }

  void problem(httplib::Response& res, const httplib::Request& req, const Problem& p) {
    HttpResponse out;
    write_problem(out, p, request_id(res), req.path);
    apply(out, res);
  }

  static void apply(const HttpResponse& out, httplib::Response& res) {
    res.status = out.status;
    for (const auto& [k, v] : out.headers) {
      res.headers.erase(k);
      res.set_header(k, v);
    }
    if (out.status == 204 || out.status == 304)
      res.body.clear();
    else
      res.set_content(out.body, out.content_type.c_str());
  }

  std::optional<std::string> allowed_origin(const httplib::Request& req) const {
    const auto& origins = service.config.cors_origins;
    if (origins.empty() || !req.has_header("Origin")) return std::nullopt;
    const std::string origin = req.get_header_value("Origin");
    for (const std::string& o : origins)
      if (o == "*" || o == origin) return o == "*" ? std::string("*") : origin;
    return std::nullopt;
  }

  // The checks shared by the expect-100 handler and pre-routing. Returns a problem to answer with.
  // `count_upload`: this call spends the token's upload allowance (pre-routing; the expect-100
  // check of the same request only looks).
  std::optional<Problem> admission_checks(const httplib::Request& req, const Router::Match& match,
                                          bool count_upload) const {
    const bool is_options = req.method == "OPTIONS";
    // The token guards the whole API space, so that without it not even the routes and their
    // methods can be listed by probing for 404s and 405s.
    const bool needs_token = match.route ? match.route->protected_by_token : req.path.rfind("/v1/", 0) == 0;
    if (!is_options && needs_token && !service.config.token.empty()) {
      const std::string auth = req.get_header_value("Authorization");
      if (auth.rfind("Bearer ", 0) != 0 || !constant_time_equal(auth.substr(7), service.config.token))
        return make_problem(401, "this service needs 'Authorization: Bearer <token>'");
    }
    if (!match.route && !(is_options && !match.allowed.empty())) {
      if (match.allowed.empty()) return make_problem(404, "no resource at this path; see GET /openapi.yaml");
      std::string allow;
      for (const auto& m : match.allowed) allow += (allow.empty() ? "" : ", ") + m;
      Problem p = make_problem(405, req.method + " is not supported here; allowed: " + allow);
      p.extra["allowed"] = match.allowed;
      return p;
    }
    if (is_options) return std::nullopt;
    if (req.has_header("Transfer-Encoding"))
      return make_problem(411, "chunked request bodies are not accepted; send a Content-Length");
    if (req.has_header("Content-Encoding"))
      return make_problem(415, "Content-Encoding is not accepted; upload .nii.gz as application/gzip");
    // Exactly one Content-Length of decimal digits (RFC 9110 §8.6): two values are request
    // smuggling behind a proxy that reads the other one; "-1" or "abc" are not lengths.
    const std::size_t length_headers = req.get_header_value_count("Content-Length");
    if (length_headers > 1) return make_problem(400, "more than one Content-Length header; send exactly one");
    std::uint64_t length = 0;
    if (length_headers == 1 && !parse_content_length(req.get_header_value("Content-Length"), length))
      return make_problem(400, "Content-Length must be a decimal number of bytes below 2^64");
    if (!match.route->reads_body) {
      if (length > kMaxBodylessBytes) return make_problem(413, "this request takes no body");
      return std::nullopt;
    }
    if (!req.has_header("Content-Length")) return make_problem(411, "uploads need a Content-Length header");
    if (length > service.config.max_body_bytes()) {
      Problem p = make_problem(413, "the body of " + std::to_string(length) + " bytes exceeds the limit of " +
                                        std::to_string(service.config.max_body_bytes()) + " bytes");
      p.extra["limit_bytes"] = service.config.max_body_bytes();
      return p;
    }
    if (media_type(req.get_header_value("Content-Type")) == "application/x-www-form-urlencoded")
      return make_problem(415,
                          "application/x-www-form-urlencoded bodies are not accepted; send the file with its "
                          "own Content-Type or application/octet-stream (curl: -H 'Content-Type: "
                          "application/octet-stream')");
    // After every other check, so that a refused request costs no allowance. Keyed by the configured
    // token, which the request has just proved it holds: a header a client chose would let it mint
    // fresh allowances (and buckets) at will.
    if (const double wait = service.uploads_per_token.wait_s(service.config.token, count_upload); wait > 0) {
      const int retry_s = static_cast<int>(std::ceil(wait));
      std::ostringstream detail;
      detail << "this token may send " << service.config.token_requests_per_min
             << " uploads per minute; the next one is allowed in " << retry_s << " s";
      Problem p = make_problem(429, detail.str());
      p.retry_after_s = retry_s;
      return p;
    }
    return std::nullopt;
  }

  Router::Match match(const httplib::Request& req) const {
    return router.match(req.method == "HEAD" ? "GET" : req.method, req.path);
  }

  httplib::Server::HandlerResponse pre_routing(const httplib::Request& req, httplib::Response& res) {
    current = RequestContext{true, Clock::now(), "unmatched", 0, std::nullopt};
    std::string id = req.get_header_value("X-Request-Id");
    if (!std::regex_match(id, request_id_pattern())) id = random_id();
    res.set_header("X-Request-Id", id);
    res.set_header("X-Content-Type-Options", "nosniff");
    // Job states and results are patient data: no shared or browser cache keeps them.
    if (req.path.rfind("/v1/", 0) == 0) res.set_header("Cache-Control", "private, no-store");
    const auto origin = allowed_origin(req);
    // An answer that depends on Origin says so even when the origin was refused, or a cache could
    // hand one origin's answer to another; a lone "*" answers every origin alike.
    if (varies_by_origin) res.set_header("Vary", "Origin");
    if (origin) {
      res.set_header("Access-Control-Allow-Origin", *origin);
      res.set_header("Access-Control-Expose-Headers", expose_headers);
    }
    const Router::Match m = match(req);
    if (m.route) current.route = m.route->path;
    if (const auto p = admission_checks(req, m, /*count_upload=*/true)) {
      if (p->status == 415 && m.route && m.route->reads_body && req.method == "POST") {
        current.after_body = *p;
        return httplib::Server::HandlerResponse::Unhandled;
      }
      if (p->status == 405) {
        std::string allow;
        for (const auto& a : m.allowed) allow += (allow.empty() ? "" : ", ") + a;
        res.set_header("Allow", allow);
      }
      if (p->status == 401) res.set_header("WWW-Authenticate", "Bearer");
      problem(res, req, *p);
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.method == "OPTIONS") {  // CORS preflight (or a plain OPTIONS) for a known path
      std::string allow;
      for (const auto& a : m.allowed) allow += (allow.empty() ? "" : ", ") + a;
      res.status = 204;
      res.set_header("Allow", allow);
      if (origin) {
        res.set_header("Access-Control-Allow-Methods", allow);
        res.set_header("Access-Control-Allow-Headers", "Content-Type, Authorization, X-Request-Id, Idempotency-Key");
        res.set_header("Access-Control-Max-Age", "600");
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  HttpRequest convert(const httplib::Request& req, const httplib::Response& res, const Router::Match& m) const {
    HttpRequest r;
    r.method = req.method == "HEAD" ? "GET" : req.method;
    r.path = req.path;
    r.route = m.route->path;
    r.path_params = m.params;
    for (const auto& [k, v] : req.headers)
      if (k != "REMOTE_ADDR" && k != "REMOTE_PORT" && k != "LOCAL_ADDR" && k != "LOCAL_PORT") r.headers.emplace(k, v);
    for (const auto& [k, v] : req.params) r.query.emplace(k, v);
    r.request_id = request_id(res);
    r.received = current.active ? current.start : Clock::now();
    return r;
  }

  void dispatch(const Router::Match& m, HttpRequest& request, httplib::Response& res) {
    HttpResponse out;
    try {
      m.route->handler(request, out);
    } catch (const ProblemError& e) {
      out = HttpResponse{};
      write_problem(out, e.problem(), request.request_id, request.path);
    } catch (const Error& e) {
      out = HttpResponse{};
      write_problem(out, problem_from_error(e), request.request_id, request.path);
    } catch (const std::bad_alloc&) {
      out = HttpResponse{};
      write_problem(out, make_problem(503, "out of memory; retry later"), request.request_id, request.path);
    } catch (const std::exception& e) {
      log_event("error", {{"msg", "handler failed"}, {"request_id", request.request_id}, {"error", e.what()}});
      out = HttpResponse{};
      write_problem(out, make_problem(500, "internal error; see the service log"), request.request_id, request.path);
    }
    apply(out, res);
  }

  void handle_plain(const httplib::Request& req, httplib::Response& res) {
    const Router::Match m = match(req);
    if (!m.route) return problem(res, req, make_problem(404, "no resource at this path"));
    HttpRequest request = convert(req, res, m);
    dispatch(m, request, res);
  }

  // Uploads: raw bodies or the multipart field `file`, through a receiver that enforces the byte
  // limit (also for bodies that lie about their length) and the total upload time.
  void handle_upload(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    const Router::Match m = match(req);
    if (!m.route || !m.route->reads_body) return problem(res, req, make_problem(404, "no resource at this path"));
    HttpRequest request = convert(req, res, m);
    const std::uint64_t limit = service.config.max_body_bytes();
    const auto upload_deadline = request.received + std::chrono::duration_cast<Clock::duration>(
                                                        std::chrono::duration<double>(service.config.read_timeout_s));
    auto body = std::make_shared<std::string>();
    Upload upload;
    std::optional<Problem> failure;
    std::uint64_t total = 0;
    const auto receive_into = [&](std::string* target) {
      return [&, target](const char* data, std::size_t n) {
        total += n;
        if (total > limit) {
          failure = make_problem(413, "the body exceeds the limit of " + std::to_string(limit) + " bytes");
          return false;
        }
        if (Clock::now() > upload_deadline) {
          failure =
              make_problem(408, "the upload took longer than " + std::to_string(service.config.read_timeout_s) + " s");
          return false;
        }
        if (target) target->append(data, n);
        return true;
      };
    };
    bool ok;
    if (current.after_body) {
      ok = req.is_multipart_form_data()
               ? reader([](const httplib::MultipartFormData&) { return true; }, receive_into(nullptr))
               : reader(receive_into(nullptr));
      current.bytes_in = total;
      return problem(res, req, failure ? *failure : *current.after_body);
    }
    if (req.is_multipart_form_data()) {
      upload.multipart = true;
      int files = 0;
      bool in_file = false;
      std::string ignored;
      ok = reader(
          [&](const httplib::MultipartFormData& part) {
            in_file = part.name == "file";
            if (in_file && ++files > 1) {
              failure = make_problem(400, "more than one multipart field named 'file'");
              return false;
            }
            if (in_file) {
              upload.content_type = media_type(part.content_type);
              upload.filename = part.filename;
            }
            return true;
          },
          [&](const char* data, std::size_t n) { return receive_into(in_file ? body.get() : nullptr)(data, n); });
      if (ok && !failure && files == 0) failure = make_problem(400, "multipart body has no field named 'file'");
    } else {
      upload.content_type = media_type(req.get_header_value("Content-Type"));
      ok = reader(receive_into(body.get()));
    }
    current.bytes_in = total;
    if (failure) return problem(res, req, *failure);
    if (!ok)
      return problem(res, req, make_problem(400, "the body could not be read (truncated or malformed multipart)"));
    body->shrink_to_fit();
    upload.body = std::move(body);
    request.upload = std::move(upload);
    dispatch(m, request, res);
  }

  void log_request(const httplib::Request& req, const httplib::Response& res) {
    const double seconds = current.active ? std::chrono::duration<double>(Clock::now() - current.start).count() : 0.0;
    const std::size_t bytes_in = current.bytes_in;
    const std::string route = current.route;
    current = RequestContext{};
    service.metrics.record_request(route, req.method, res.status, seconds, bytes_in, res.body.size());
    nlohmann::json record = {{"msg", "request"},     {"request_id", request_id(res)}, {"method", req.method},
                             {"route", route},       {"status", res.status},          {"duration_ms", seconds * 1000.0},
                             {"bytes_in", bytes_in}, {"bytes_out", res.body.size()},  {"remote", req.remote_addr}};
    if (res.has_header("X-Medmesh-Faces")) record["faces"] = std::stoll(res.get_header_value("X-Medmesh-Faces"));
    log_event(res.status >= 500 ? "warn" : "info", std::move(record));
  }

  void configure() {
    const auto& c = service.config;
    const int threads = c.http_threads;
    server.new_task_queue = [this, threads] {
      http_threads = std::make_unique<httplib::ThreadPool>(static_cast<std::size_t>(threads));
      probe_threads = std::make_unique<httplib::ThreadPool>(1);
      gate = std::make_unique<ConnectionGate>(
          service.config.gate_limits(),
          [this](int fd, bool probe, std::shared_ptr<ClientSlot> slot) {
            (probe ? probe_threads : http_threads)->enqueue([this, fd, slot = std::move(slot)] {
              server.serve_connection(fd);
            });
          },
          [](int status, const std::string& detail) { return refusal(status, detail); },
          [this](int status, const std::string& reason, const std::string& remote) {
            service.metrics.add_counter("medmesh_rejected_total", {{"reason", reason}});
            log_event("warn",
                      {{"msg", "connection refused"}, {"status", status}, {"reason", reason}, {"remote", remote}});
          });
      return new AcceptedConnections([this] {
        gate->stop();
        http_threads->shutdown();
        probe_threads->shutdown();
      });
    };
    server.on_accept = [this](int fd) { gate->admit(fd); };
    server.set_keep_alive_max_count(1);
    server.set_read_timeout(5, 0);
    server.set_write_timeout(30, 0);
    server.set_payload_max_length(static_cast<std::size_t>(c.max_body_bytes()));
    server.set_pre_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) { return pre_routing(req, res); });
    server.set_expect_100_continue_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (const auto p = admission_checks(req, match(req), /*count_upload=*/false)) {
        res.set_header("X-Request-Id", random_id());
        problem(res, req, *p);
        return res.status;  // 0.11.4 writes res.status: it must be set as well as returned
      }
      return 100;
    });
    server.set_exception_handler(
        [this](const httplib::Request& req, httplib::Response& res, const std::exception_ptr&) {
          problem(res, req, make_problem(500, "internal error; see the service log"));
        });
    server.set_error_handler(httplib::Server::HandlerWithResponse([this](const httplib::Request& req,
                                                                         httplib::Response& res) {
      // Errors httplib raises itself (bad request line, URI too long, payload over the limit)
      // get a problem body; responses that already have one are left alone.
      if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
      if (!res.has_header("X-Request-Id")) res.set_header("X-Request-Id", random_id());
      const int status = res.status;
      problem(res, req, make_problem(status, status == 413 ? "the body exceeds the size limit" : "request rejected"));
      return httplib::Server::HandlerResponse::Handled;
    }));
    // Metrics and the access log are written just before the response goes out (httplib's logger runs
    // after it is sent, so a client could read /metrics without the request it had just been answered).
    server.set_post_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) { log_request(req, res); });
    const auto plain = [this](const httplib::Request& req, httplib::Response& res) { handle_plain(req, res); };
    server.Get(".*", plain);
    server.Delete(".*", plain);
    server.Post(".*", [this](const httplib::Request& req, httplib::Response& res,
                             const httplib::ContentReader& reader) { handle_upload(req, res, reader); });
  }
};

HttpServer::HttpServer(Service& service, Router router) : impl_(std::make_unique<Impl>(service, std::move(router))) {
  impl_->configure();
}

HttpServer::~HttpServer() = default;

int HttpServer::bind() {
  const auto& c = impl_->service.config;
  int port = c.port;
  if (port == 0)
    port = impl_->server.bind_to_any_port(c.host);
  else if (!impl_->server.bind_to_port(c.host, port))
    port = -1;
  if (port <= 0) throw Error(ErrorKind::Internal, "cannot listen on " + c.host + ":" + std::to_string(c.port));
  impl_->server.set_backlog(128);
  return port;
}

void HttpServer::serve() { impl_->server.listen_after_bind(); }

void HttpServer::stop() { impl_->server.stop(); }

}  // namespace medmesh::server
