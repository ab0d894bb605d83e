// Flags and environment (CLI11 envname), and the compute budget: workers × threads per job never
// exceeds the cores given to the process, counted from the affinity mask and the cgroup quota
// because hardware_concurrency() sees the whole node (docs/architecture.md, "Concurrency").
#include "config.hpp"

#include <sched.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

#include <CLI/CLI.hpp>

#include "medmesh/error.hpp"
#include "medmesh/resource_path.hpp"

namespace medmesh::server {

namespace {

// A secret file's first line, trailing CR/whitespace trimmed; the message never quotes the contents.
std::string read_secret_file(const std::string& flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line)) throw Error(ErrorKind::InvalidArgument, flag + " " + path + " cannot be read");
  while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
  if (line.empty()) throw Error(ErrorKind::InvalidArgument, flag + " " + path + " has an empty first line");
  return line;
}

}  // namespace

RedisEndpoint redis_endpoint(const ServerConfig& config) {
  RedisEndpoint e = parse_redis_url(config.redis_url);
  if (!config.redis_password.empty()) e.password = config.redis_password;
  return e;
}

InputLimits ServerConfig::input_limits() const {
  InputLimits limits;
  limits.max_input_bytes = max_body_bytes();
  limits.max_faces = max_faces;
  // A closed triangle mesh has about half as many vertices as faces; leave room for open ones.
  limits.max_vertices = max_faces;
  limits.max_voxels = max_voxels;
  // Labels are decoded as int32; a gzip body may not inflate beyond what those voxels need.
  limits.max_decompressed_bytes = std::max<std::uint64_t>(max_voxels * 8, 1ull << 20);
  limits.max_decode_memory_bytes = static_cast<std::uint64_t>(max_decode_mb * 1024 * 1024);
  limits.decode_timeout_seconds = deadline_s;
  return limits;
}

ConnectionGateLimits ServerConfig::gate_limits() const {
  ConnectionGateLimits g;
  g.header_timeout_s = header_timeout_s;
  g.max_header_bytes = static_cast<std::size_t>(max_header_kb * 1024);
  g.max_connections_per_client = max_connections_per_client;
  g.max_waiting_connections = max_waiting_connections;
  return g;
}

std::optional<std::filesystem::path> default_web_root() {
  return find_resource({"../share/medmesh/web",  // cmake --install
                        "../../web"},            // build/<dir>/server → source tree
                       {std::filesystem::path(MEDMESH_SOURCE_WEB_DIR)}, [](const std::filesystem::path& p) {
                         std::error_code ec;
                         return std::filesystem::is_regular_file(p / "index.html", ec);
                       });
}

int available_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  int cores = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : 1;
  // cgroup v2: "max 100000" (no quota) or "<quota> <period>".
  std::ifstream in("/sys/fs/cgroup/cpu.max");
  std::string quota;
  double period = 0;
  if (in >> quota >> period && quota != "max" && period > 0) {
    const double q = std::stod(quota) / period;
    cores = std::min(cores, std::max(1, static_cast<int>(std::floor(q))));
  }
  return std::max(cores, 1);
}

void resolve_compute_budget(ServerConfig& c) {
  if (c.cores <= 0) c.cores = available_cores();
  if (c.workers < 0 || c.threads_per_job < 0)
    throw Error(ErrorKind::InvalidArgument, "--workers and --threads-per-job must be positive");
  if (c.workers == 0 && c.threads_per_job == 0) {
    c.workers = std::max(1, c.cores / 2);  // two jobs at once on most machines, each parallel
    c.threads_per_job = std::max(1, c.cores / c.workers);
  } else if (c.workers == 0) {
    c.workers = std::max(1, c.cores / c.threads_per_job);
  } else if (c.threads_per_job == 0) {
    c.threads_per_job = std::max(1, c.cores / c.workers);
  }
  if (c.workers * c.threads_per_job > c.cores)
    throw Error(ErrorKind::InvalidArgument,
                "--workers " + std::to_string(c.workers) + " × --threads-per-job " + std::to_string(c.threads_per_job) +
                    " = " + std::to_string(c.workers * c.threads_per_job) + " compute threads exceed the " +
                    std::to_string(c.cores) + " cores available (set --cores to override)");
  // Every queued or running synchronous request holds an HTTP thread while it waits.
  const int holders = c.workers + c.queue;
  if (c.http_threads == 0) c.http_threads = holders + 8;
  if (c.http_threads < holders + 2)
    throw Error(ErrorKind::InvalidArgument,
                "--http-threads " + std::to_string(c.http_threads) + " must be at least workers + queue + 2 = " +
                    std::to_string(holders + 2) + " so that health checks answer while the queue is full");
}

std::optional<ServerConfig> parse_config(int argc, char** argv) {
  ServerConfig c;
  CLI::App app{"medmeshd: HTTP service that turns staircase Marching Cubes surfaces into smooth meshes"};
  app.set_version_flag("--version", std::string("medmeshd ") + MEDMESH_VERSION);
  std::string models_dir, port_file;
  const auto env = [](const std::string& flag) {
    std::string name = "MEDMESHD_";
    for (char ch : flag) name += ch == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    return name;
  };
  const auto opt = [&](const std::string& flag, auto& value, const std::string& help) {
    return app.add_option("--" + flag, value, help)->envname(env(flag))->capture_default_str();
  };
  opt("host", c.host, "address to listen on");
  opt("port", c.port, "TCP port (0: any free port)")->check(CLI::Range(0, 65535));
  opt("port-file", port_file, "write the bound port here once listening");
  opt("models", models_dir, "folder of *.mmodel.json models (default: the default model file)");
  opt("workers", c.workers, "compute workers (0: cores / threads-per-job)")->check(CLI::NonNegativeNumber);
  opt("threads-per-job", c.threads_per_job, "TBB threads per job (0: cores / workers)")->check(CLI::NonNegativeNumber);
  opt("cores", c.cores, "cores the compute budget may use (0: detect)")->check(CLI::NonNegativeNumber);
  opt("queue", c.queue, "jobs waiting for a worker before 503")->check(CLI::Range(1, 100000));
  opt("http-threads", c.http_threads, "connections served at once (0: workers + queue + 8)")
      ->check(CLI::Range(0, 4096));
  opt("max-body-mb", c.max_body_mb, "largest upload in MiB")->check(CLI::PositiveNumber);
  opt("max-voxels", c.max_voxels, "largest mask volume in voxels")->check(CLI::PositiveNumber);
  opt("max-faces", c.max_faces, "largest mesh in faces (input and output)")->check(CLI::PositiveNumber);
  opt("max-decode-mb", c.max_decode_mb, "memory cap of a sandboxed mesh decode in MiB")->check(CLI::PositiveNumber);
  opt("deadline-s", c.deadline_s, "per-request deadline in seconds")->check(CLI::PositiveNumber);
  opt("job-ttl-s", c.job_ttl_s, "seconds finished jobs are kept")->check(CLI::PositiveNumber);
  opt("grace-s", c.grace_s, "SIGTERM grace period in seconds")->check(CLI::NonNegativeNumber);
  opt("read-timeout-s", c.read_timeout_s, "total time allowed to upload a body")->check(CLI::PositiveNumber);
  opt("header-timeout-s", c.header_timeout_s, "time allowed to send the request line and headers")
      ->check(CLI::Range(0.1, 600.0));
  // The gate peeks at the headers in the socket's receive buffer, which holds at least 64 KiB.
  opt("max-header-kb", c.max_header_kb, "largest request line + headers in KiB")->check(CLI::Range(1.0, 64.0));
  opt("max-connections-per-client", c.max_connections_per_client, "open connections one client address may hold")
      ->check(CLI::Range(1, 65536));
  opt("max-waiting-connections", c.max_waiting_connections, "connections that may be sending their headers at once")
      ->check(CLI::Range(1, 65536));
  opt("cors-origin", c.cors_origins, "allowed browser origin(s), comma separated; * for any")->delimiter(',');
  std::string web_root;
  opt("web-root", web_root,
      "folder of the web viewer (index.html, node_modules/three; default: found beside the executable)");
  opt("web-api-origin", c.web_api_origins,
      "origin(s) of other medmeshd instances the viewer page may call, comma separated (CSP connect-src)")
      ->delimiter(',')
      ->check([](const std::string& origin) {
        // Written into the page's CSP: a bare origin only, so no value can add directives.
        static const std::regex re("https?://[A-Za-z0-9.-]+(:[0-9]{1,5})?|https?://\\[[0-9A-Fa-f:.]+\\](:[0-9]{1,5})?");
        return std::regex_match(origin, re) ? std::string() : "'" + origin + "' is not an origin like http://host:port";
      });
  std::string token_file;
  opt("token", c.token, "bearer token required on /v1/* (empty: none)");
  opt("token-file", token_file, "read the bearer token from this file's first line (e.g. a mounted secret)")
      ->excludes("--token");
  opt("token-requests-per-min", c.token_requests_per_min,
      "uploads (optimize, jobs) one token may send per minute, in bursts of up to that many (0: no limit)")
      ->check(CLI::NonNegativeNumber);
  opt("log-level", c.log_level, "trace|debug|info|warn|error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  opt("redis", c.redis_url,
      "share jobs with other replicas through Redis at redis://host[:port][/db] (empty: in memory)");
  std::string redis_password_file;
  opt("redis-password-file", redis_password_file,
      "read the Redis password from this file's first line (or set MEDMESHD_REDIS_PASSWORD)");
  opt("redis-prefix", c.redis_prefix, "namespace of medmesh's Redis keys")->check([](const std::string& p) {
    return p.empty() || p.find_first_of(" {}") != std::string::npos
               ? std::string("the prefix must be non-empty, without spaces or braces")
               : std::string();
  });
  opt("redis-visibility-s", c.redis_visibility_s, "seconds before a job claimed by a silent replica is taken over")
      ->check(CLI::Range(1.0, 3600.0));
  opt("redis-max-attempts", c.redis_max_attempts, "runs a job may start without finishing before it fails")
      ->check(CLI::Range(1, 100));
  opt("max-result-mb", c.max_result_mb, "largest result in MiB kept in Redis")->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    app.exit(e);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    std::ostringstream err;
    app.exit(e, err, err);
    std::string msg = err.str();
    while (!msg.empty() && msg.back() == '\n') msg.pop_back();
    throw Error(ErrorKind::InvalidArgument, msg);
  }
  if (!models_dir.empty()) c.models_dir = models_dir;
  if (!port_file.empty()) c.port_file = port_file;
  if (!token_file.empty()) c.token = read_secret_file("--token-file", token_file);
  if (!redis_password_file.empty())
    c.redis_password = read_secret_file("--redis-password-file", redis_password_file);
  else if (const char* pw = std::getenv("MEDMESHD_REDIS_PASSWORD"))
    c.redis_password = pw;
  if (!c.redis_url.empty()) parse_redis_url(c.redis_url);  // a bad URL fails at start, not at first use
  c.web_root = web_root.empty() ? default_web_root() : std::optional<std::filesystem::path>(web_root);
  resolve_compute_budget(c);
  return c;
}

}  // namespace medmesh::server
