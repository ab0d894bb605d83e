#pragma once
// The one isolation mechanism for decoders of untrusted bytes (meshes, NIfTI, NRRD, DICOM SEG):
// a forked child under RLIMIT_AS, RLIMIT_CPU and a wall-clock timeout sends plain arrays back over
// a pipe, so a decoder that crashes, hangs or allocates without bound fails one request, never the
// process. docs/architecture.md ("Untrusted input") says why fork and not threads or exec.
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/limits.hpp"

namespace medmesh {

struct DecodeOptions {
  // Decode in a sandboxed child (see run_sandboxed). Off only where the caller is itself the
  // sandbox (in-process fuzzing) or where RLIMIT_AS cannot apply (AddressSanitizer builds).
  bool sandboxed = true;
};

// Whether RLIMIT_AS is applied in this build (false under AddressSanitizer and ThreadSanitizer,
// whose shadow memory needs terabytes of address space).
bool sandbox_caps_memory() noexcept;

// Written by the child: raw bytes to the pipe; failures are ignored (the parent sees a short
// result and refuses it).
class SandboxSink {
 public:
  explicit SandboxSink(int fd) : fd_(fd) {}
  void write(const void* data, std::size_t size);
  template <class T>
  void value(const T& v) {
    write(&v, sizeof v);
  }

 private:
  int fd_;
  bool ok_ = true;
};

// Read by the parent straight from the pipe into the result's own arrays (no intermediate copy),
// each read bounds-checked against the size the child announced and bounded by the deadline.
class SandboxReader {
 public:
  SandboxReader(int fd, std::uint64_t announced, std::chrono::steady_clock::time_point deadline,
                const InputLimits& limits, std::string_view what)
      : fd_(fd), left_(announced), deadline_(deadline), limits_(limits), what_(what) {}
  void read(void* out, std::size_t size);
  template <class T>
  T value() {
    T v;
    read(&v, sizeof v);
    return v;
  }
  // Refuses a count whose `element_bytes`-sized payload could not fit in what is left.
  std::uint64_t count(std::uint64_t max, std::size_t element_bytes);
  void expect_end() const;
  [[noreturn]] void malformed(const char* why) const;
  bool exhausted() const { return left_ == 0; }

 private:
  int fd_;
  std::uint64_t left_;
  std::chrono::steady_clock::time_point deadline_;
  const InputLimits& limits_;
  std::string_view what_;
};

// How a result type crosses the pipe. `size` must equal what `write` sends.
template <class T>
struct SandboxCodec {
  std::uint64_t (*size)(const T&);
  void (*write)(SandboxSink&, const T&);
  T (*read)(SandboxReader&, const InputLimits&);
};

namespace detail {
// Runs decode() in the child; on success the child sends size(), then write(), and the parent
// hands the stream to consume() as it arrives.
void run_in_child(const std::function<void()>& decode, const std::function<std::uint64_t()>& size,
                  const std::function<void(SandboxSink&)>& write, const std::function<void(SandboxReader&)>& consume,
                  std::uint64_t max_result_bytes, const InputLimits& limits, std::string_view what,
                  std::mutex* hold_during_fork);
}  // namespace detail

// Calls `decode` in a child process with address space = the child's current size +
// limits.max_decode_memory_bytes, CPU time and wall clock = limits.decode_timeout_seconds, and
// returns its result. Errors thrown by `decode` come back with their kind and message; a child
// that dies gives TooLarge (killed: timeout, CPU or memory) or InvalidInput (crashed or aborted).
// `hold_during_fork`, when given, is locked across fork() so that the state it guards is copied
// into the child consistently; the child never locks it. Results above `max_result_bytes` are
// refused before they are read. The caller must not ignore SIGCHLD.
template <class T>
T run_sandboxed(const std::function<T()>& decode, const SandboxCodec<T>& codec, const InputLimits& limits,
                std::uint64_t max_result_bytes, std::string_view what, std::mutex* hold_during_fork = nullptr) {
  std::optional<T> value;   // filled in the child only
  std::optional<T> result;  // filled in the parent
  detail::run_in_child([&] { value.emplace(decode()); }, [&] { return codec.size(*value); },
                       [&](SandboxSink& sink) { codec.write(sink, *value); },
                       [&](SandboxReader& reader) {
                         result.emplace(codec.read(reader, limits));
                         reader.expect_end();
                       },
                       max_result_bytes, limits, what, hold_during_fork);
  return std::move(*result);
}

}  // namespace medmesh
