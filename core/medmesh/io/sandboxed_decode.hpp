#pragma once
// Mesh decoding in the sandbox of medmesh/sandbox.hpp, so that a decoder bomb (draco #1169:
// 61 bytes -> ~20 GB) kills one child, not the process.
#include <functional>
#include <mutex>
#include <string_view>

#include "medmesh/limits.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/sandbox.hpp"

namespace medmesh::io {

using medmesh::DecodeOptions;
using medmesh::sandbox_caps_memory;

// Calls `decode` in a sandboxed child and returns its vertices and faces; results over
// limits.max_vertices / max_faces are refused. See run_sandboxed for the limits and errors.
Mesh sandboxed_decode(const std::function<Mesh()>& decode, const InputLimits& limits, std::string_view what,
                      std::mutex* hold_during_fork = nullptr);

}  // namespace medmesh::io
