#pragma once
// `medmesh optimize`'s report of a pipeline::OptimizeSummary: one JSON object (--json; the keys the
// benches read) or two lines on stderr. Several segments: totals over them, the stage and
// direction details of the first.
#include <string>

#include <nlohmann/json.hpp>

#include "medmesh/pipeline/optimize_input.hpp"

namespace medmesh::cli {

nlohmann::json optimize_summary_json(const pipeline::OptimizeSummary& summary);
void print_optimize_summary(const std::string& output, const pipeline::OptimizeSummary& summary, double total_seconds);

}  // namespace medmesh::cli
