#pragma once
// The one isolation mechanism for decoders of untrusted bytes (meshes, NIfTI, NRRD, DICOM SEG):
// a forked child under RLIMIT_AS, RLIMIT_CPU and a wall-clock timeout hands plain arrays back (the
// parent reads them out of the child's memory, or from a pipe), so a decoder that crashes, hangs or
// allocates without bound fails one request, never the process. docs/architecture.md ("Untrusted
// input") says why fork and not threads or exec.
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

namespace detail {
// One piece of a result: `length` bytes, copied into the reply at offset `where`, or left in the
// child's memory at address `where` for the parent to read (three 64-bit fields: no padding on
// the pipe).
struct ResultSegment {
  std::uint64_t length = 0;
  std::uint64_t where = 0;
  std::uint64_t in_child_memory = 0;
};
class ResultSource;
}  // namespace detail

// Written by the child. Small writes (counts, headers) are copied; large ones are recorded by
// address, and the parent reads them straight out of the child's memory, so they must stay alive
// until the child exits (a codec writes from the decoded value, which does). A result in more
// pieces than the reply can describe is refused (ok() is false).
class SandboxSink {
 public:
  void write(const void* data, std::size_t size);
  template <class T>
  void value(const T& v) {
    write(&v, sizeof v);
  }
  bool ok() const { return ok_; }
  std::uint64_t bytes() const { return bytes_; }
  const std::vector<detail::ResultSegment>& segments() const { return segments_; }
  const std::vector<std::uint8_t>& copied() const { return copied_; }

 private:
  std::vector<detail::ResultSegment> segments_;
  std::vector<std::uint8_t> copied_;
  std::uint64_t bytes_ = 0;
  bool ok_ = true;
};

// Read by the parent straight into the result's own arrays, each read bounds-checked against the
// size the child announced; the bytes come from the child's memory (process_vm_readv) or, where
// the kernel refuses that, from the pipe before the deadline.
class SandboxReader {
 public:
  SandboxReader(detail::ResultSource& source, std::uint64_t announced, std::string_view what)
      : source_(source), left_(announced), what_(what) {}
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
  detail::ResultSource& source_;
  std::uint64_t left_;
  std::string_view what_;
};

// How a result type crosses from the child to the parent; `read` must read what `write` wrote.
template <class T>
struct SandboxCodec {
  void (*write)(SandboxSink&, const T&);
  T (*read)(SandboxReader&, const InputLimits&);
};

namespace detail {
// Whether the parent may read results out of the child's memory (default true, and false for good
// once the kernel refuses such a read); false sends every result through the pipe. Returns the
// previous setting. For tests and benchmarks of the pipe.
bool set_child_memory_reads(bool allowed) noexcept;

// Runs decode() in the child; on success the child describes its result with write(), and the
// parent hands it to consume().
void run_in_child(const std::function<void()>& decode, const std::function<void(SandboxSink&)>& write,
                  const std::function<void(SandboxReader&)>& consume, std::uint64_t max_result_bytes,
                  const InputLimits& limits, std::string_view what, std::mutex* hold_during_fork);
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
  detail::run_in_child([&] { value.emplace(decode()); }, [&](SandboxSink& sink) { codec.write(sink, *value); },
                       [&](SandboxReader& reader) {
                         result.emplace(codec.read(reader, limits));
                         reader.expect_end();
                       },
                       max_result_bytes, limits, what, hold_during_fork);
  return std::move(*result);
}

}  // namespace medmesh
