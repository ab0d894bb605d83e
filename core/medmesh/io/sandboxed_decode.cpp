// Sandboxed decode (ecosystem-notes §2.6): fork, setrlimit, decode, send arrays back over a pipe.
// fork() without exec is safe enough here although the parent may have other threads: the child
// only runs the decoder, malloc and write(), and glibc resets its malloc locks in the child
// (atfork handlers); it never touches TBB or a mutex another thread could hold, and ends with
// _exit() so no parent state (atexit handlers, stdio buffers) runs twice.
#include "medmesh/io/sandboxed_decode.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "medmesh/error.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define MEDMESH_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MEDMESH_ASAN 1
#endif
#endif

namespace medmesh::io {
namespace {

constexpr std::uint8_t kResultMesh = 'M';
constexpr std::uint8_t kResultError = 'E';
constexpr std::size_t kMaxMessage = 4096;

bool write_all(int fd, const void* data, std::size_t size) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

void send_error(int fd, ErrorKind kind, const char* message) {
  const std::uint32_t len = static_cast<std::uint32_t>(std::min(std::strlen(message), kMaxMessage));
  const std::uint8_t head[2] = {kResultError, static_cast<std::uint8_t>(kind)};
  if (write_all(fd, head, 2) && write_all(fd, &len, 4)) write_all(fd, message, len);
}

void send_mesh(int fd, const Mesh& mesh) {
  const std::uint64_t counts[2] = {mesh.num_vertices(), mesh.num_faces()};
  if (write_all(fd, &kResultMesh, 1) && write_all(fd, counts, sizeof counts) &&
      write_all(fd, mesh.vertices.data(), sizeof(double) * 3 * counts[0]))
    write_all(fd, mesh.faces.data(), sizeof(std::int32_t) * 3 * counts[1]);
}

// Virtual size of this process from /proc/self/statm (first field, pages), without stdio.
std::uint64_t current_address_space() {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[64] = {};
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return 0;
  return std::strtoull(buf, nullptr, 10) * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}

[[noreturn]] void run_child(int fd, const std::function<Mesh()>& decode, const InputLimits& limits) {
  if (sandbox_caps_memory()) {
    const rlim_t as = current_address_space() + limits.max_decode_memory_bytes;
    const rlimit r{as, as};
    ::setrlimit(RLIMIT_AS, &r);
  }
  const auto cpu = static_cast<rlim_t>(std::ceil(std::max(limits.decode_timeout_seconds, 0.0))) + 1;
  const rlimit c{cpu, cpu + 1};
  ::setrlimit(RLIMIT_CPU, &c);
  try {
    send_mesh(fd, decode());
  } catch (const Error& e) {
    send_error(fd, e.kind(), e.what());
  } catch (const std::bad_alloc&) {
    send_error(fd, ErrorKind::TooLarge, "decoder ran out of its memory cap");
  } catch (const std::exception& e) {
    send_error(fd, ErrorKind::InvalidInput, e.what());
  } catch (...) {
    send_error(fd, ErrorKind::InvalidInput, "decoder failed with an unknown exception");
  }
  ::_exit(0);
}

std::string child_death_message(int status, std::string_view what, const InputLimits& limits) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGXCPU)
      return std::string(what) + " decode exceeded its CPU time limit of " +
             std::to_string(limits.decode_timeout_seconds) + " s";
    return std::string(what) + " decoder died with signal " + std::to_string(sig) + " (" +
           strsignal(sig) + "): malformed input or over the memory cap of " +
           std::to_string(limits.max_decode_memory_bytes >> 20) + " MiB";
  }
  return std::string(what) + " decoder exited with status " + std::to_string(WEXITSTATUS(status)) +
         " without a result (it crashed or was stopped)";
}

Mesh parse_result(const std::vector<std::uint8_t>& data, std::string_view what,
                  const InputLimits& limits) {
  const std::string name(what);
  if (data.size() >= 6 && data[0] == kResultError) {
    std::uint32_t len = 0;
    std::memcpy(&len, data.data() + 2, 4);
    const auto kind = static_cast<ErrorKind>(data[1]);
    if (data.size() != 6 + std::uint64_t{len} || data[1] > static_cast<std::uint8_t>(ErrorKind::Internal))
      throw Error(ErrorKind::Internal, name + " sandbox returned a malformed error");
    throw Error(kind, std::string(reinterpret_cast<const char*>(data.data()) + 6, len));
  }
  std::uint64_t counts[2] = {0, 0};
  if (data.size() < 17 || data[0] != kResultMesh)
    throw Error(ErrorKind::Internal, name + " sandbox returned a malformed result");
  std::memcpy(counts, data.data() + 1, sizeof counts);
  if (counts[0] > limits.max_vertices || counts[1] > limits.max_faces ||
      data.size() != 17 + counts[0] * 24 + counts[1] * 12)
    throw Error(ErrorKind::Internal, name + " sandbox returned inconsistent array sizes");
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(counts[0]), 3);
  mesh.faces.resize(static_cast<Eigen::Index>(counts[1]), 3);
  std::memcpy(mesh.vertices.data(), data.data() + 17, counts[0] * 24);
  std::memcpy(mesh.faces.data(), data.data() + 17 + counts[0] * 24, counts[1] * 12);
  return mesh;
}

}  // namespace

bool sandbox_caps_memory() noexcept {
#ifdef MEDMESH_ASAN
  return false;
#else
  return true;
#endif
}

Mesh sandboxed_decode(const std::function<Mesh()>& decode, const InputLimits& limits,
                      std::string_view what, std::mutex* hold_during_fork) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw Error(ErrorKind::Internal, std::string("pipe failed: ") + std::strerror(errno));
  pid_t pid;
  {
    std::unique_lock<std::mutex> hold;
    if (hold_during_fork) hold = std::unique_lock<std::mutex>(*hold_during_fork);
    pid = ::fork();
  }
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw Error(ErrorKind::Internal, std::string("fork failed: ") + std::strerror(err));
  }
  if (pid == 0) {
    ::close(fds[0]);
    run_child(fds[1], decode, limits);
  }
  ::close(fds[1]);
  ::fcntl(fds[0], F_SETPIPE_SZ, 1 << 20);  // fewer wake-ups for large meshes; best effort

  // Read while the child writes (a pipe holds 64 KiB); never accept more than the limits allow.
  const std::uint64_t max_bytes = 17 + limits.max_vertices * 24 + limits.max_faces * 12 + kMaxMessage;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(std::max(limits.decode_timeout_seconds, 0.0));
  std::vector<std::uint8_t> data;
  std::string failure;
  ErrorKind failure_kind = ErrorKind::TooLarge;
  std::vector<std::uint8_t> chunk(1 << 20);
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      failure = std::string(what) + " decode exceeded the wall-clock limit of " +
                std::to_string(limits.decode_timeout_seconds) + " s";
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(left.count(), 1000)));
    if (ready < 0 && errno != EINTR) {
      failure_kind = ErrorKind::Internal;
      failure = std::string("poll failed: ") + std::strerror(errno);
      break;
    }
    if (ready <= 0) continue;
    const ssize_t n = ::read(fds[0], chunk.data(), chunk.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child finished or died
    if (data.size() + static_cast<std::size_t>(n) > max_bytes) {
      failure_kind = ErrorKind::Internal;
      failure = std::string(what) + " sandbox sent more data than the limits allow";
      break;
    }
    data.insert(data.end(), chunk.begin(), chunk.begin() + n);
    if (data.size() >= 17 && data.size() == static_cast<std::size_t>(n) && data[0] == kResultMesh) {
      std::uint64_t counts[2];
      std::memcpy(counts, data.data() + 1, sizeof counts);
      if (counts[0] <= limits.max_vertices && counts[1] <= limits.max_faces)
        data.reserve(17 + counts[0] * 24 + counts[1] * 12);  // no regrowth copies of big results
    }
  }
  ::close(fds[0]);
  if (!failure.empty()) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!failure.empty()) throw Error(failure_kind, failure);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const bool killed = WIFSIGNALED(status) && (WTERMSIG(status) == SIGKILL || WTERMSIG(status) == SIGXCPU);
    throw Error(killed ? ErrorKind::TooLarge : ErrorKind::InvalidInput,
                child_death_message(status, what, limits));
  }
  return parse_result(data, what, limits);
}

}  // namespace medmesh::io
