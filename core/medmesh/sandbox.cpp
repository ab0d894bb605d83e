// The sandbox: fork, setrlimit, decode, send the result back over a pipe.
// fork() without exec is safe enough here although the parent may have other threads: the child
// only runs the decoder, malloc and write(), and glibc resets its malloc locks in the child
// (atfork handlers); it never touches TBB or a mutex another thread could hold, and ends with
// _exit() so no parent state (atexit handlers, stdio buffers) runs twice.
// Pipe protocol: 'R' + uint64 payload size + payload, or 'E' + kind byte + uint32 length + message.
// The parent reads the payload straight into the result (SandboxReader), as it arrives.
#include "medmesh/sandbox.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <new>

// AddressSanitizer and ThreadSanitizer reserve terabytes of shadow address space, and their
// operator new aborts instead of throwing std::bad_alloc when a cap is hit.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define MEDMESH_SHADOW_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define MEDMESH_SHADOW_SANITIZER 1
#endif
#endif

namespace medmesh {
namespace {

constexpr std::uint8_t kResult = 'R';
constexpr std::uint8_t kError = 'E';
constexpr std::size_t kMaxMessage = 4096;
using Clock = std::chrono::steady_clock;

// How a streamed read of the result failed, thrown through the codec back to run_in_child: past
// the deadline or poll failed (the child is killed), or the pipe ended early (the child finished
// or died; its exit status says which).
struct StreamFailure {
  ErrorKind kind;
  std::string message;
};
struct IncompleteStream {};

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
  const std::uint8_t head[2] = {kError, static_cast<std::uint8_t>(kind)};
  if (write_all(fd, head, 2) && write_all(fd, &len, 4)) write_all(fd, message, len);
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

[[noreturn]] void run_child(int fd, const std::function<void()>& decode, const std::function<std::uint64_t()>& size,
                            const std::function<void(SandboxSink&)>& write, const InputLimits& limits) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a parent killed mid-decode leaves no decoder running
  // Decoding libraries print diagnostics (nifti_clib, teem, glibc's abort message) that are not the
  // service's JSON log and may quote the upload; results and errors travel through the pipe only.
  if (const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC); null >= 0) {
    ::dup2(null, STDOUT_FILENO);
    ::dup2(null, STDERR_FILENO);
    ::close(null);
  }
  // The parent's free heap memory is still mapped here, shared copy-on-write: a decoder reusing
  // it would pay a page copy for every page it writes. Released first, those writes are plain
  // zero-fill faults (bench/README.md: Draco and STL decode in the child about as fast as in process).
  ::malloc_trim(0);
  if (sandbox_caps_memory()) {
    const rlim_t as = current_address_space() + limits.max_decode_memory_bytes;
    const rlimit r{as, as};
    ::setrlimit(RLIMIT_AS, &r);
  }
  const auto cpu = static_cast<rlim_t>(std::ceil(std::max(limits.decode_timeout_seconds, 0.0))) + 1;
  const rlimit c{cpu, cpu + 1};
  ::setrlimit(RLIMIT_CPU, &c);
  try {
    decode();
    const std::uint64_t bytes = size();
    SandboxSink sink(fd);
    sink.value(kResult);
    sink.value(bytes);
    write(sink);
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
    return std::string(what) + " decoder died with signal " + std::to_string(sig) + " (" + strsignal(sig) +
           "): malformed input or over the memory cap of " + std::to_string(limits.max_decode_memory_bytes >> 20) +
           " MiB";
  }
  return std::string(what) + " decoder exited with status " + std::to_string(WEXITSTATUS(status)) +
         " without a result (it crashed or was stopped)";
}

// Reads up to `size` bytes until EOF or the deadline; returns how many arrived, or nullopt when
// the deadline passed or poll failed (`failure` says which).
std::optional<std::size_t> read_until(int fd, std::uint8_t* out, std::size_t size, Clock::time_point deadline,
                                      std::string_view what, const InputLimits& limits, std::string& failure,
                                      ErrorKind& failure_kind) {
  std::size_t got = 0;
  while (got < size) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      failure_kind = ErrorKind::TooLarge;
      failure = std::string(what) + " decode exceeded the wall-clock limit of " +
                std::to_string(limits.decode_timeout_seconds) + " s";
      return std::nullopt;
    }
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(left.count(), 1000)));
    if (ready < 0 && errno != EINTR) {
      failure_kind = ErrorKind::Internal;
      failure = std::string("poll failed: ") + std::strerror(errno);
      return std::nullopt;
    }
    if (ready <= 0) continue;
    const ssize_t n = ::read(fd, out + got, std::min<std::size_t>(size - got, 1 << 20));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child finished or died
    got += static_cast<std::size_t>(n);
  }
  return got;
}

}  // namespace

bool sandbox_caps_memory() noexcept {
#ifdef MEDMESH_SHADOW_SANITIZER
  return false;
#else
  return true;
#endif
}

void SandboxSink::write(const void* data, std::size_t size) {
  if (ok_) ok_ = write_all(fd_, data, size);
}

void SandboxReader::read(void* out, std::size_t size) {
  if (size > left_) malformed("short result");
  std::string failure;
  ErrorKind failure_kind = ErrorKind::Internal;
  const auto got =
      read_until(fd_, static_cast<std::uint8_t*>(out), size, deadline_, what_, limits_, failure, failure_kind);
  if (!got) throw StreamFailure{failure_kind, failure};
  if (*got != size) throw IncompleteStream{};
  left_ -= size;
}

std::uint64_t SandboxReader::count(std::uint64_t max, std::size_t element_bytes) {
  const auto n = value<std::uint64_t>();
  if (n > max || (element_bytes && n > left_ / element_bytes)) malformed("count over the limits");
  return n;
}

void SandboxReader::expect_end() const {
  if (left_ != 0) malformed("trailing bytes");
}

void SandboxReader::malformed(const char* why) const {
  throw Error(ErrorKind::Internal, std::string(what_) + " sandbox returned a malformed result (" + why + ")");
}

namespace detail {

void run_in_child(const std::function<void()>& decode, const std::function<std::uint64_t()>& size,
                  const std::function<void(SandboxSink&)>& write, const std::function<void(SandboxReader&)>& consume,
                  std::uint64_t max_result_bytes, const InputLimits& limits, std::string_view what,
                  std::mutex* hold_during_fork) {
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
    run_child(fds[1], decode, size, write, limits);
  }
  ::close(fds[1]);
  ::fcntl(fds[0], F_SETPIPE_SZ, 1 << 20);  // fewer wake-ups for large results; best effort

  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(std::max(limits.decode_timeout_seconds, 0.0)));
  std::string failure;  // the child is killed: over time, over size, poll failed
  ErrorKind failure_kind = ErrorKind::Internal;
  std::string protocol;  // the reply is unusable; a child that died explains it better
  std::optional<Error> child_error;
  std::optional<Error> parse_error;  // the codec refused the result
  bool killed_for_parse = false;     // ... before the child had sent all of it
  std::uint8_t head[9] = {};
  const auto got = read_until(fds[0], head, 1, deadline, what, limits, failure, failure_kind);
  if (got && *got == 1 && head[0] == kResult) {
    if (read_until(fds[0], head + 1, 8, deadline, what, limits, failure, failure_kind).value_or(0) == 8) {
      std::uint64_t bytes = 0;
      std::memcpy(&bytes, head + 1, 8);
      if (bytes > max_result_bytes) {
        failure = std::string(what) + " sandbox announced a result larger than the limits allow";
      } else {
        SandboxReader reader(fds[0], bytes, deadline, limits, what);
        try {
          consume(reader);
        } catch (const StreamFailure& f) {
          failure_kind = f.kind;
          failure = f.message;
        } catch (const IncompleteStream&) {
          protocol = "incomplete result";
        } catch (const Error& e) {
          parse_error = e;
          killed_for_parse = !reader.exhausted();  // the child may still be writing: never wait for it
        }
      }
    } else if (failure.empty()) {
      protocol = "result without a size";
    }
  } else if (got && *got == 1 && head[0] == kError) {
    std::uint8_t meta[5];
    std::uint32_t len = 0;
    if (read_until(fds[0], meta, 5, deadline, what, limits, failure, failure_kind).value_or(0) == 5 &&
        (std::memcpy(&len, meta + 1, 4), len <= kMaxMessage) &&
        meta[0] <= static_cast<std::uint8_t>(ErrorKind::Internal)) {
      std::string message(len, '\0');
      if (read_until(fds[0], reinterpret_cast<std::uint8_t*>(message.data()), len, deadline, what, limits, failure,
                     failure_kind)
              .value_or(0) == len)
        child_error.emplace(static_cast<ErrorKind>(meta[0]), message);
    }
    if (!child_error && failure.empty()) protocol = "malformed error";
  } else if (got && *got == 1) {
    protocol = "unknown reply";
  } else if (got) {
    protocol = "no reply";
  }
  ::close(fds[0]);
  if (!failure.empty() || killed_for_parse) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (!failure.empty()) throw Error(failure_kind, failure);
  if (killed_for_parse) throw *parse_error;  // its exit status is our SIGKILL
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const bool killed = WIFSIGNALED(status) && (WTERMSIG(status) == SIGKILL || WTERMSIG(status) == SIGXCPU);
    throw Error(killed ? ErrorKind::TooLarge : ErrorKind::InvalidInput, child_death_message(status, what, limits));
  }
  // A clean exit without a whole reply: the decoder called exit() itself (some C libraries do on
  // bad input).
  if (!protocol.empty())
    throw Error(ErrorKind::InvalidInput, std::string(what) + " decoder ended without a result (" + protocol + ")");
  if (child_error) throw *child_error;
  if (parse_error) throw *parse_error;
}

}  // namespace detail
}  // namespace medmesh
