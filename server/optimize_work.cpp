// One job's work (docs/architecture.md, "Layers and request path"): bytes → decoded input (sandboxed) →
// pipeline::optimize_input → encoded result. What ran is kept typed in the JobResult; headers and
// stats are formatted from it by result_format.cpp.
#include "optimize_work.hpp"

#include <algorithm>

#include "medmesh/io/mesh_io.hpp"
#include "medmesh/io/sandboxed_decode.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh::server {
namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

JobResult run_optimize(const OptimizeRequest& request, const std::string& body, const InputLimits& base_limits,
                       Clock::time_point deadline, const Progress& progress) {
  const auto started = Clock::now();
  InputLimits limits = base_limits;
  // A decode cannot report progress, so it gets what is left of the request's deadline.
  limits.decode_timeout_seconds =
      std::max(0.1, std::min(limits.decode_timeout_seconds, std::chrono::duration<double>(deadline - started).count()));
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
  // Decoders of untrusted bytes run in a memory-capped child; under AddressSanitizer (no cap,
  // fork-unsafe allocator) in process.
  DecodeOptions decode;
  decode.sandboxed = sandbox_caps_memory();
  progress.report("decode", 0.0);
  pipeline::OptimizeInput input =
      request.input.volume
          ? pipeline::OptimizeInput(volume::read_volume_layers(bytes, *request.input.volume_format, limits, decode))
          : pipeline::OptimizeInput(io::read_mesh(bytes, *request.input.mesh_format, limits, decode));
  const double decode_s = seconds_since(started);

  pipeline::OptimizeOutcome outcome = pipeline::optimize_input(std::move(input), request.job, limits, progress);

  progress.report("encode", 0.0);
  const auto encode_start = Clock::now();
  io::MeshWriteOptions write = pipeline::write_options(outcome, request.output);
  write.draco_position_bits = request.quantization_bits;
  const std::vector<std::uint8_t> encoded = io::write_mesh(outcome.mesh, request.output, write);

  JobResult result;
  result.body.assign(reinterpret_cast<const char*>(encoded.data()), encoded.size());
  result.content_type = output_media_type(request.output);
  result.filename = std::string("result.") + output_extension(request.output);
  result.summary = std::move(outcome.summary);
  result.stage_seconds.emplace_back("decode", decode_s);
  result.stage_seconds.insert(result.stage_seconds.end(), result.summary.stage_seconds.begin(),
                              result.summary.stage_seconds.end());
  result.stage_seconds.emplace_back("encode", seconds_since(encode_start));
  result.seconds = seconds_since(started);
  return result;
}

}  // namespace medmesh::server
