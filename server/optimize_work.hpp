#pragma once
// The work of one optimisation job, run on a worker: decode (sandboxed for meshes), clean,
// the learned cascade (per label for masks), optional decimation, frame, encode.
#include <string>

#include "job_queue.hpp"
#include "medmesh/limits.hpp"
#include "request_parsing.hpp"

namespace medmesh::server {

// Provenance and stats travel in X-Medmesh-* headers and in the job's stats JSON.
JobResult run_optimize(const OptimizeRequest& request, const std::string& body, const InputLimits& limits,
                       Clock::time_point deadline, const Progress& progress);

}  // namespace medmesh::server
