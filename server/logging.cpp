// Async spdlog with a bounded queue that drops the oldest records rather than block a request.
#include "logging.hpp"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <ctime>

#include <spdlog/async.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace medmesh::server {
namespace {

std::shared_ptr<spdlog::logger>& logger() {
  static std::shared_ptr<spdlog::logger> instance;
  return instance;
}

std::string iso_time() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

// Only async-signal-safe calls: the process is crashing, and the spdlog queue may be what broke.
void write_fatal_record(int sig) {
  char line[160] = "{\"level\":\"critical\",\"msg\":\"fatal signal\",\"signal\":\"";
  const char* name = sig == SIGSEGV   ? "SIGSEGV"
                     : sig == SIGBUS  ? "SIGBUS"
                     : sig == SIGFPE  ? "SIGFPE"
                     : sig == SIGILL  ? "SIGILL"
                     : sig == SIGABRT ? "SIGABRT"
                                      : "other";
  std::strcat(line, name);
  std::strcat(line, "\",\"epoch_s\":");
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  char digits[24];
  int n = 0;
  for (long long t = now.tv_sec; t > 0 && n < 20; t /= 10) digits[n++] = static_cast<char>('0' + t % 10);
  std::size_t at = std::strlen(line);
  while (n > 0) line[at++] = digits[--n];
  line[at] = '\0';
  std::strcat(line, "}\n");
  [[maybe_unused]] const auto written = ::write(2, line, std::strlen(line));
}

void on_fatal_signal(int sig) {
  write_fatal_record(sig);
  ::signal(sig, SIG_DFL);  // then die as the signal would have (core dump, exit status)
  ::raise(sig);
}

}  // namespace

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerReportsFatalSignals = true;
#else
constexpr bool kSanitizerReportsFatalSignals = false;
#endif

void install_fatal_signal_record() {
  if (kSanitizerReportsFatalSignals) return;  // and needs its own handlers to do so
  struct sigaction action {};
  action.sa_handler = on_fatal_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) ::sigaction(sig, &action, nullptr);
}

void init_logging(const std::string& level) {
  spdlog::init_thread_pool(8192, 1);
  auto log = spdlog::create_async_nb<spdlog::sinks::stderr_sink_mt>("medmeshd");
  log->set_pattern("%v");
  log->set_level(spdlog::level::from_str(level));
  log->flush_on(spdlog::level::warn);
  logger() = log;
}

void log_event(const std::string& level, nlohmann::json record) {
  const auto& log = logger();
  if (!log) return;
  const auto lvl = spdlog::level::from_str(level);
  if (!log->should_log(lvl)) return;
  nlohmann::json line = {{"ts", iso_time()}, {"level", level}};
  line.update(record);
  log->log(lvl, "{}", line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

void flush_logs() {
  // Drains the async queue and stops its thread; only at exit.
  logger().reset();
  spdlog::shutdown();
}

}  // namespace medmesh::server
