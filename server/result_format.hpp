#pragma once
// A finished job on HTTP: the encoded mesh with its provenance headers (X-Medmesh-*, Server-Timing,
// ETag) and the stats object of GET /v1/jobs/{id}, both formatted from the typed summary.
#include <nlohmann/json.hpp>

#include "http.hpp"
#include "job_backend.hpp"
#include "job_queue.hpp"

namespace medmesh::server {

StoredResult stored_result(const std::shared_ptr<const JobResult>& result);  // shares the body
void write_result(HttpResponse& response, const StoredResult& result);
nlohmann::json result_stats(const JobResult& result);

}  // namespace medmesh::server
