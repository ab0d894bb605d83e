// The sandbox: fork, setrlimit, decode, hand the result back.
// fork() without exec is safe enough here although the parent may have other threads: the child
// only runs the decoder, malloc and write(), and glibc resets its malloc locks in the child
// (atfork handlers); it never touches TBB or a mutex another thread could hold, and ends with
// _exit() so no parent state (atexit handlers, stdio buffers) runs twice.
// Reply on the pipe: 'R' + uint64 payload size + uint32 segment count + uint32 copied bytes + the
// segment table + the copied bytes, or 'E' + kind byte + uint32 length + message. The parent
// reads the large segments out of the child's memory with process_vm_readv (one copy); where the
// kernel refuses that (seccomp, ptrace restrictions) it sends 'S' on a socket and the child streams
// them down the pipe (two copies). A child with nothing left to send is killed; one whose reply
// was unusable gets 'D' and exits. Explicit bytes, not end of file, because concurrent forks
// inherit each other's descriptors.
#include "medmesh/sandbox.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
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
constexpr std::uint8_t kDone = 'D';
constexpr std::uint8_t kStream = 'S';
constexpr std::size_t kMaxMessage = 4096;
// Writes below kCopyBelow bytes are copied into the reply (they are often temporaries); a reply
// describes at most kMaxSegments pieces and kMaxCopied copied bytes.
constexpr std::size_t kCopyBelow = 4096;
constexpr std::uint32_t kMaxSegments = 1u << 16;
constexpr std::uint32_t kMaxCopied = 1u << 20;
std::atomic<bool> child_memory_reads{true};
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

// Sends the reply that describes `sink`, then serves the parent's one request.
void send_result(int fd, int control, const SandboxSink& sink) {
  const auto& segments = sink.segments();
  const std::uint32_t table[2] = {static_cast<std::uint32_t>(segments.size()),
                                  static_cast<std::uint32_t>(sink.copied().size())};
  const std::uint64_t bytes = sink.bytes();
  if (!write_all(fd, &kResult, 1) || !write_all(fd, &bytes, 8) || !write_all(fd, table, sizeof table) ||
      !write_all(fd, segments.data(), segments.size() * sizeof(detail::ResultSegment)) ||
      !write_all(fd, sink.copied().data(), sink.copied().size()))
    return;
  std::uint8_t request = 0;
  while (::recv(control, &request, 1, 0) < 0 && errno == EINTR) {}
  if (request != kStream) return;
  for (const detail::ResultSegment& s : segments)
    if (s.in_child_memory &&
        !write_all(fd, reinterpret_cast<const void*>(static_cast<std::uintptr_t>(s.where)), s.length))
      return;
}

[[noreturn]] void run_child(int fd, int control, const std::function<void()>& decode,
                            const std::function<void(SandboxSink&)>& write, const InputLimits& limits) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a parent killed mid-decode leaves no decoder running
  // Decoding libraries print diagnostics (nifti_clib, teem, glibc's abort message) that are not the
  // service's JSON log and may quote the upload; results and errors travel through the pipe only.
  if (const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC); null >= 0) {
    ::dup2(null, STDOUT_FILENO);
    ::dup2(null, STDERR_FILENO);
    ::close(null);
  }
  // A decoder that crashes must not leave a core file: it would hold the upload.
  const rlimit no_core{0, 0};
  ::setrlimit(RLIMIT_CORE, &no_core);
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
    SandboxSink sink;
    write(sink);
    if (sink.ok())
      send_result(fd, control, sink);
    else
      send_error(fd, ErrorKind::Internal, "decoder result is in too many pieces to hand back");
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
  if (!ok_ || size == 0) return;
  const bool copy = size < kCopyBelow;
  const bool new_segment = !copy || segments_.empty() || segments_.back().in_child_memory;
  if ((copy && copied_.size() + size > kMaxCopied) || (new_segment && segments_.size() == kMaxSegments)) {
    ok_ = false;
    return;
  }
  if (new_segment)
    segments_.push_back(copy ? detail::ResultSegment{0, copied_.size(), 0}
                             : detail::ResultSegment{0, reinterpret_cast<std::uintptr_t>(data), 1});
  segments_.back().length += size;
  bytes_ += size;
  if (copy)
    copied_.insert(copied_.end(), static_cast<const std::uint8_t*>(data),
                   static_cast<const std::uint8_t*>(data) + size);
}

namespace detail {

// Where the parent's reads of one result come from: copied segments out of the reply, large ones
// out of the child's memory, or down the pipe once the kernel has refused a memory read.
class ResultSource {
 public:
  ResultSource(pid_t child, int pipe, int control, std::vector<ResultSegment> segments,
               std::vector<std::uint8_t> copied, Clock::time_point deadline, const InputLimits& limits,
               std::string_view what)
      : child_(child),
        pipe_(pipe),
        control_(control),
        segments_(std::move(segments)),
        copied_(std::move(copied)),
        deadline_(deadline),
        limits_(limits),
        what_(what) {}

  void fill(std::uint8_t* out, std::size_t size) {
    while (size > 0) {
      if (segment_ == segments_.size()) throw IncompleteStream{};
      const ResultSegment& s = segments_[segment_];
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(size, s.length - offset_));
      if (s.in_child_memory)
        read_child_memory(out, s.where + offset_, n);
      else
        std::memcpy(out, copied_.data() + s.where + offset_, n);
      out += n;
      size -= n;
      offset_ += n;
      if (offset_ == s.length) {
        ++segment_;
        offset_ = 0;
      }
    }
  }

 private:
  enum class Transport { Undecided, ChildMemory, Pipe };

  // Undecided until the first memory read: one the kernel refuses switches to the pipe, which then
  // still carries every large segment; after one that succeeded there is no way back.
  void read_child_memory(std::uint8_t* out, std::uint64_t address, std::size_t size) {
    if (transport_ == Transport::Undecided && !child_memory_reads.load()) transport_ = request_stream();
    std::size_t got = 0;
    while (transport_ != Transport::Pipe && got < size) {
      iovec local{out + got, size - got};
      iovec remote{reinterpret_cast<void*>(static_cast<std::uintptr_t>(address + got)), size - got};
      const ssize_t n = ::process_vm_readv(child_, &local, 1, &remote, 1, 0);
      if (n > 0) {
        got += static_cast<std::size_t>(n);
        transport_ = Transport::ChildMemory;
      } else if (transport_ == Transport::Undecided && (errno == EPERM || errno == EACCES || errno == ENOSYS)) {
        // seccomp or a ptrace policy forbids it here: stream this result and every later one
        child_memory_reads.store(false);
        transport_ = request_stream();
      } else {
        throw IncompleteStream{};  // the child died, or described memory it does not have
      }
    }
    if (transport_ == Transport::Pipe) read_pipe(out, size);
  }

  Transport request_stream() {
    ::send(control_, &kStream, 1, MSG_NOSIGNAL);  // a child that is gone shows as a short stream
    return Transport::Pipe;
  }

  void read_pipe(std::uint8_t* out, std::size_t size) {
    std::string failure;
    ErrorKind failure_kind = ErrorKind::Internal;
    const auto got = read_until(pipe_, out, size, deadline_, what_, limits_, failure, failure_kind);
    if (!got) throw StreamFailure{failure_kind, failure};
    if (*got != size) throw IncompleteStream{};
  }

  pid_t child_;
  int pipe_;
  int control_;
  std::vector<ResultSegment> segments_;
  std::vector<std::uint8_t> copied_;
  Clock::time_point deadline_;
  const InputLimits& limits_;
  std::string_view what_;
  std::size_t segment_ = 0;
  std::uint64_t offset_ = 0;
  Transport transport_ = Transport::Undecided;
};

bool set_child_memory_reads(bool allowed) noexcept { return child_memory_reads.exchange(allowed); }

}  // namespace detail

void SandboxReader::read(void* out, std::size_t size) {
  if (size > left_) malformed("short result");
  source_.fill(static_cast<std::uint8_t*>(out), size);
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
namespace {

// What the parent learnt from one child, in the order the checks after its exit consult it.
struct Reply {
  std::string failure;  // the child is killed: over time, over size, poll failed
  ErrorKind failure_kind = ErrorKind::Internal;
  std::string protocol;  // the reply is unusable; a child that died explains it better
  std::optional<Error> child_error;
  std::optional<Error> parse_error;  // the codec refused the result
  bool killed_for_parse = false;     // ... before it had read all of it
  bool complete = false;             // a whole result or error came: the child has nothing left to say
};

bool valid_table(const std::vector<ResultSegment>& segments, std::size_t copied, std::uint64_t bytes) {
  std::uint64_t total = 0;
  for (const ResultSegment& s : segments) {
    if (s.in_child_memory > 1 || s.length > bytes - total) return false;
    if (!s.in_child_memory && (s.where > copied || s.length > copied - s.where)) return false;
    total += s.length;
  }
  return total == bytes;
}

// After 'R': the sizes, the segment table and the copied bytes, then the codec's reads.
void receive_result(pid_t child, int pipe, int control, Clock::time_point deadline, std::uint64_t max_result_bytes,
                    const InputLimits& limits, std::string_view what,
                    const std::function<void(SandboxReader&)>& consume, Reply& reply) {
  std::uint8_t sizes[16];
  if (read_until(pipe, sizes, 16, deadline, what, limits, reply.failure, reply.failure_kind).value_or(0) != 16) {
    if (reply.failure.empty()) reply.protocol = "result without a size";
    return;
  }
  std::uint64_t bytes = 0;
  std::uint32_t counts[2] = {};
  std::memcpy(&bytes, sizes, 8);
  std::memcpy(counts, sizes + 8, 8);
  if (bytes > max_result_bytes || counts[0] > kMaxSegments || counts[1] > kMaxCopied) {
    reply.failure = std::string(what) + " sandbox announced a result larger than the limits allow";
    return;
  }
  std::vector<ResultSegment> segments(counts[0]);
  std::vector<std::uint8_t> copied(counts[1]);
  const std::size_t table_bytes = segments.size() * sizeof(ResultSegment);
  if (read_until(pipe, reinterpret_cast<std::uint8_t*>(segments.data()), table_bytes, deadline, what, limits,
                 reply.failure, reply.failure_kind)
              .value_or(0) != table_bytes ||
      read_until(pipe, copied.data(), copied.size(), deadline, what, limits, reply.failure, reply.failure_kind)
              .value_or(0) != copied.size()) {
    if (reply.failure.empty()) reply.protocol = "incomplete result";
    return;
  }
  if (!valid_table(segments, copied.size(), bytes)) {
    reply.protocol = "malformed segment table";
    return;
  }
  ResultSource source(child, pipe, control, std::move(segments), std::move(copied), deadline, limits, what);
  SandboxReader reader(source, bytes, what);
  try {
    consume(reader);
    reply.complete = true;
  } catch (const StreamFailure& f) {
    reply.failure_kind = f.kind;
    reply.failure = f.message;
  } catch (const IncompleteStream&) {
    reply.protocol = "incomplete result";
  } catch (const Error& e) {
    reply.parse_error = e;
    reply.killed_for_parse = !reader.exhausted();  // the child may still be streaming: never wait for it
    reply.complete = reader.exhausted();
  }
}

// After 'E': the kind and the message.
void receive_error(int pipe, Clock::time_point deadline, const InputLimits& limits, std::string_view what,
                   Reply& reply) {
  std::uint8_t meta[5];
  std::uint32_t len = 0;
  if (read_until(pipe, meta, 5, deadline, what, limits, reply.failure, reply.failure_kind).value_or(0) == 5 &&
      (std::memcpy(&len, meta + 1, 4), len <= kMaxMessage) &&
      meta[0] <= static_cast<std::uint8_t>(ErrorKind::Internal)) {
    std::string message(len, '\0');
    if (read_until(pipe, reinterpret_cast<std::uint8_t*>(message.data()), len, deadline, what, limits, reply.failure,
                   reply.failure_kind)
            .value_or(0) == len)
      reply.child_error.emplace(static_cast<ErrorKind>(meta[0]), message);
    reply.complete = reply.child_error.has_value();
  }
  if (!reply.child_error && reply.failure.empty()) reply.protocol = "malformed error";
}

}  // namespace

void run_in_child(const std::function<void()>& decode, const std::function<void(SandboxSink&)>& write,
                  const std::function<void(SandboxReader&)>& consume, std::uint64_t max_result_bytes,
                  const InputLimits& limits, std::string_view what, std::mutex* hold_during_fork) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw Error(ErrorKind::Internal, std::string("pipe failed: ") + std::strerror(errno));
  int control[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, control) != 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw Error(ErrorKind::Internal, std::string("socketpair failed: ") + std::strerror(err));
  }
  pid_t pid;
  {
    std::unique_lock<std::mutex> hold;
    if (hold_during_fork) hold = std::unique_lock<std::mutex>(*hold_during_fork);
    pid = ::fork();
  }
  if (pid < 0) {
    const int err = errno;
    for (const int fd : {fds[0], fds[1], control[0], control[1]}) ::close(fd);
    throw Error(ErrorKind::Internal, std::string("fork failed: ") + std::strerror(err));
  }
  if (pid == 0) {
    ::close(fds[0]);
    ::close(control[0]);
    run_child(fds[1], control[1], decode, write, limits);
  }
  ::close(fds[1]);
  ::close(control[1]);
  ::fcntl(fds[0], F_SETPIPE_SZ, 1 << 20);  // fewer wake-ups for streamed results; best effort

  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(std::max(limits.decode_timeout_seconds, 0.0)));
  Reply reply;
  std::uint8_t head = 0;
  const auto got = read_until(fds[0], &head, 1, deadline, what, limits, reply.failure, reply.failure_kind);
  if (got && *got == 1 && head == kResult)
    receive_result(pid, fds[0], control[0], deadline, max_result_bytes, limits, what, consume, reply);
  else if (got && *got == 1 && head == kError)
    receive_error(fds[0], deadline, limits, what, reply);
  else if (got && *got == 1)
    reply.protocol = "unknown reply";
  else if (got)
    reply.protocol = "no reply";
  // A child that has said all it will is killed, not waited for: a decoder taken over by its input
  // could otherwise hold this thread by never exiting. One whose reply was unusable is told to exit.
  const bool kill_child = !reply.failure.empty() || reply.killed_for_parse || reply.complete;
  if (!kill_child) ::send(control[0], &kDone, 1, MSG_NOSIGNAL);
  ::close(control[0]);
  ::close(fds[0]);
  if (kill_child) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (!reply.failure.empty()) throw Error(reply.failure_kind, reply.failure);
  if (reply.killed_for_parse) throw *reply.parse_error;  // its exit status is our SIGKILL
  if (!reply.complete && (!WIFEXITED(status) || WEXITSTATUS(status) != 0)) {
    const bool killed = WIFSIGNALED(status) && (WTERMSIG(status) == SIGKILL || WTERMSIG(status) == SIGXCPU);
    throw Error(killed ? ErrorKind::TooLarge : ErrorKind::InvalidInput, child_death_message(status, what, limits));
  }
  // A clean exit without a whole reply: the decoder called exit() itself (some C libraries do on
  // bad input).
  if (!reply.protocol.empty())
    throw Error(ErrorKind::InvalidInput,
                std::string(what) + " decoder ended without a result (" + reply.protocol + ")");
  if (reply.child_error) throw *reply.child_error;
  if (reply.parse_error) throw *reply.parse_error;
}

}  // namespace detail
}  // namespace medmesh
