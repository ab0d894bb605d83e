#pragma once
// Runs a decoder of untrusted bytes in a forked child under RLIMIT_AS, RLIMIT_CPU and a wall-clock
// timeout, so a decoder bomb (draco #1169: 61 bytes -> ~20 GB) kills one child, not the process.
#include <functional>
#include <mutex>
#include <string_view>

#include "medmesh/limits.hpp"
#include "medmesh/mesh.hpp"

namespace medmesh::io {

// Calls `decode` in a child process and returns its vertices and faces (sent back over a pipe,
// length-prefixed). Limits: address space = the child's current size +
// limits.max_decode_memory_bytes (not applied under AddressSanitizer, whose shadow memory needs
// terabytes of address space), CPU time and wall clock = limits.decode_timeout_seconds.
// Errors thrown by `decode` come back with their kind and message; a child that dies gives
// TooLarge (killed: timeout, CPU or memory) or InvalidInput (crashed or aborted).
// `hold_during_fork`, when given, is locked across fork() so that state it guards (OpenMesh's
// singleton readers) is copied into the child in a consistent state; the child never locks it.
// The caller must not ignore SIGCHLD (waitpid has to see the child).
Mesh sandboxed_decode(const std::function<Mesh()>& decode, const InputLimits& limits,
                      std::string_view what, std::mutex* hold_during_fork = nullptr);

// Whether RLIMIT_AS is applied in this build (false under AddressSanitizer).
bool sandbox_caps_memory() noexcept;

}  // namespace medmesh::io
