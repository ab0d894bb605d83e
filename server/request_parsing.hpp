#pragma once
// POST /v1/optimize and /v1/jobs inputs: what the body is (declared media type checked against the
// sniffed bytes) and the query parameters, validated on the HTTP thread before any work is queued.
#include <cstdint>
#include <optional>
#include <string>

#include "http.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/pipeline/optimize_input.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "model_registry.hpp"

namespace medmesh::server {

struct InputType {
  bool volume = false;                        // mask volume, else mesh
  std::optional<io::MeshFormat> mesh_format;  // set for meshes
  std::optional<volume::VolumeFormat> volume_format;
};

// Media types accepted on upload (documented in proto/openapi.yaml); "" and
// application/octet-stream mean "sniff". Throws UnsupportedFormat (415) for an unknown type, an
// unrecognisable body, or a body whose bytes are another format than its type says.
InputType classify_upload(const Upload& upload);

struct OptimizeRequest {
  InputType input;
  pipeline::OptimizeJob job;  // model, stages, pipeline, labels, slice direction, decimation, frame
  io::MeshFormat output = io::MeshFormat::Draco;
  int quantization_bits = 16;
};

// Throws Error: InvalidArgument (400) for bad or unknown query parameters, UnsupportedFormat (415).
OptimizeRequest parse_optimize_request(const HttpRequest& request, const ModelRegistry& models);

// Media type and file name of each output format.
const char* output_media_type(io::MeshFormat format) noexcept;
const char* output_extension(io::MeshFormat format) noexcept;

}  // namespace medmesh::server
