// medmeshd: load models (fail fast), start the worker pool and the HTTP server; SIGTERM/SIGINT:
// readiness off, no new work, in-flight work gets --grace-s, then the listener closes and exit 0.
// Signals are blocked before any thread starts and taken by one sigwait thread (docs/architecture.md,
// "Concurrency"): a thread with them unblocked would take the default action and kill the process.
#include <malloc.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "config.hpp"
#include "http_server.hpp"
#include "logging.hpp"
#include "medmesh/error.hpp"
#include "medmesh/huge_pages.hpp"
#include "medmesh/parallel.hpp"
#include "model_registry.hpp"
#include "service.hpp"

namespace {

void write_port_file(const std::filesystem::path& path, int port) {
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << port << '\n';
  }
  std::filesystem::rename(tmp, path);
}

// Connections waiting in the gate each hold a descriptor; the usual soft limit of 1024 would run
// out before --max-waiting-connections does, so take what the hard limit allows.
void raise_descriptor_limit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur < limit.rlim_max) {
    limit.rlim_cur = limit.rlim_max;
    setrlimit(RLIMIT_NOFILE, &limit);
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace medmesh::server;
  medmesh::reexec_with_huge_page_malloc(argv);
  raise_descriptor_limit();
  // Uploads and results (0.1–250 MB) are allocated and freed by many threads. glibc raises its mmap
  // threshold after each large free, so later buffers of that size land in the per-thread arenas,
  // which rarely shrink: a soak of mixed jobs grew RSS from 76 to 98 MiB in five minutes. A fixed
  // threshold keeps every buffer above it mapped and returned on free. At 128 KiB every array of a
  // 100k-face job was a fresh mapping, faulted in page by page (13 % of a request's time); at 4 MiB
  // those come from the arenas again, and RSS still stays flat (bench/README.md, "Service
  // overhead").
  mallopt(M_MMAP_THRESHOLD, 4 * 1024 * 1024);
  // A peer that closes a socket (a client, Redis) must give EPIPE, not kill the process; set before
  // any thread starts, not left to the HTTP library's constructor.
  ::signal(SIGPIPE, SIG_IGN);
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  std::optional<ServerConfig> config;
  try {
    config = parse_config(argc, argv);
  } catch (const medmesh::Error& e) {
    std::cerr << "medmeshd: " << e.what() << '\n';
    return 2;
  }
  if (!config) return 0;
  init_logging(config->log_level);
  install_fatal_signal_record();

  std::vector<std::string> problems;
  std::optional<ModelRegistry> models;
  try {
    models = ModelRegistry::load(config->models_dir, problems);
  } catch (const medmesh::Error& e) {
    for (const auto& p : problems) log_event("error", {{"msg", "model rejected"}, {"detail", p}});
    log_event("error", {{"msg", "no usable model; exiting"}, {"detail", e.what()}});
    flush_logs();
    std::cerr << "medmeshd: " << e.what() << '\n';
    for (const auto& p : problems) std::cerr << "  " << p << '\n';
    return 3;
  }
  for (const auto& p : problems) log_event("warn", {{"msg", "model rejected"}, {"detail", p}});

  // Compute threads of all jobs together stay within the budget even if an arena were misused.
  const auto parallelism = medmesh::parallelism_limit(static_cast<std::size_t>(config->workers) *
                                                      static_cast<std::size_t>(config->threads_per_job));
  Service service(*config, std::move(*models));
  Router router;
  register_optimize_routes(router, service);
  register_job_routes(router, service);
  register_model_routes(router, service);
  register_ops_routes(router, service);
  register_web_routes(router, service);
  HttpServer server(service, std::move(router));
  int port = 0;
  try {
    port = server.bind();
  } catch (const medmesh::Error& e) {
    std::cerr << "medmeshd: " << e.what() << '\n';
    return 4;
  }
  nlohmann::json started = {
      {"msg", "listening"},
      {"host", config->host},
      {"port", port},
      {"version", MEDMESH_VERSION},
      {"workers", config->workers},
      {"threads_per_job", config->threads_per_job},
      {"http_threads", config->http_threads},
      {"queue", config->queue},
      {"job_store", config->redis_url.empty() ? std::string("memory") : "redis " + redis_endpoint(*config).describe()},
      {"default_model", service.models.default_name()},
      {"models", service.models.size()},
      {"web_root", config->web_root ? nlohmann::json(config->web_root->string()) : nlohmann::json(nullptr)}};
  log_event("info", started);
  if (config->port_file) write_port_file(*config->port_file, port);

  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    log_event("info",
              {{"msg", "draining"}, {"signal", sig == SIGTERM ? "SIGTERM" : "SIGINT"}, {"grace_s", config->grace_s}});
    service.drain();
    server.stop();
  });
  server.serve();
  if (!service.draining) kill(getpid(), SIGTERM);  // the listener failed: let the drain path run
  signal_thread.join();
  log_event("info", {{"msg", "stopped"}});
  flush_logs();
  return 0;
}
