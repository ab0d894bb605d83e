#pragma once
// medmeshd's configuration: every flag also settable by an environment variable MEDMESHD_<FLAG>
// (e.g. --max-body-mb ↔ MEDMESHD_MAX_BODY_MB); a flag on the command line wins.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "connection_gate.hpp"
#include "medmesh/limits.hpp"
#include "redis_client.hpp"

namespace medmesh::server {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;                                  // 0: any free port (tests; see port_file)
  std::optional<std::filesystem::path> port_file;   // written with the bound port once listening
  std::optional<std::filesystem::path> models_dir;  // unset: the default model file alone
  int workers = 0;                                  // 0: cores / threads_per_job
  int threads_per_job = 0;                          // 0: cores / workers (at least 1)
  int cores = 0;                                    // 0: CPUs this process may use (affinity and cgroup quota)
  int queue = 16;                                   // jobs waiting for a worker before 503
  int http_threads = 0;                             // connections served at once; 0: workers + queue + 8, so that
                                                    // waiting synchronous requests never starve /healthz
  double max_body_mb = 256;                         // encoded upload bytes, refused before the body is read
  std::uint64_t max_voxels = 256ull * 512 * 512;    // mask inputs: 67 M voxels, 256 MiB of labels
  std::uint64_t max_faces = 5'000'000;
  double max_decode_mb = 2048;                    // address-space cap of a sandboxed mesh decode
  double deadline_s = 120;                        // per request/job, from its arrival; past it: 504, work cancelled
  double job_ttl_s = 3600;                        // finished jobs (and their results) are kept this long
  double grace_s = 30;                            // SIGTERM: in-flight work gets this long to finish
  double read_timeout_s = 10;                     // an upload must arrive within this total time
  double header_timeout_s = 10;                   // request line and headers must arrive within this time
  double max_header_kb = 32;                      // request line and headers together; beyond it 431
  int max_connections_per_client = 256;           // open connections per client address; beyond it 429
  int max_waiting_connections = 512;              // connections still sending headers; beyond it 503
  std::vector<std::string> cors_origins;          // empty: no CORS headers; "*" any origin
  std::optional<std::filesystem::path> web_root;  // the viewer's web/ folder (parse_config: --web-root,
                                                  // else default_web_root()); nullopt: none found
  std::vector<std::string> web_api_origins;       // other medmeshd origins the page may call (CSP connect-src)
  std::string token;                              // non-empty: /v1/* need "Authorization: Bearer <token>"
                                                  // (--token, or --token-file: the file's first line)
  double token_requests_per_min = 0;              // uploads (optimize, jobs) per token and minute; 0: no limit
  std::string log_level = "info";
  // Jobs shared by replicas (docs/scaling.md); an empty URL keeps them in this process.
  std::string redis_url;                 // redis://host[:port][/db]
  std::string redis_password;            // --redis-password-file or MEDMESHD_REDIS_PASSWORD; overrides the URL's
  std::string redis_prefix = "medmesh";  // key namespace, so that several deployments may share a Redis
  double redis_visibility_s = 30;        // a claimed job not renewed for this long is taken over by another replica
  int redis_max_attempts = 3;            // runs a job may start without finishing before it fails
  double max_result_mb = 256;            // largest encoded result written to Redis

  std::uint64_t max_body_bytes() const { return static_cast<std::uint64_t>(max_body_mb * 1024 * 1024); }
  std::uint64_t max_result_bytes() const { return static_cast<std::uint64_t>(max_result_mb * 1024 * 1024); }
  // Limits handed to core's decoders (decode timeout shortened per request to its deadline).
  InputLimits input_limits() const;
  ConnectionGateLimits gate_limits() const;
};

// --redis with --redis-password-file / MEDMESHD_REDIS_PASSWORD applied.
RedisEndpoint redis_endpoint(const ServerConfig& config);

// Parses argv and the environment; throws Error(InvalidArgument) with a clear message for bad
// values or a compute budget (workers × threads_per_job) above the cores. Returns nullopt when
// --help or --version was printed.
std::optional<ServerConfig> parse_config(int argc, char** argv);

// The viewer's files when --web-root is unset: share/medmesh/web after `cmake --install`, else the
// source tree's web/ (found from the executable, as cascade::default_model_path() finds the model).
// nullopt when none exists.
std::optional<std::filesystem::path> default_web_root();

// CPUs usable by this process: the affinity mask, further bounded by a cgroup v2 cpu.max quota.
int available_cores();

// Fills workers/threads_per_job/cores defaults and checks the budget; throws InvalidArgument.
void resolve_compute_budget(ServerConfig& config);

}  // namespace medmesh::server
