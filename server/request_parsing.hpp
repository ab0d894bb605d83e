#pragma once
// POST /v1/optimize and /v1/jobs inputs: what the body is (declared media type checked against the
// sniffed bytes) and the query parameters, validated on the HTTP thread before any work is queued.
#include <cstdint>
#include <optional>
#include <string>

#include "http.hpp"
#include "medmesh/cascade/optimize.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "model_registry.hpp"

namespace medmesh::server {

struct InputType {
  bool volume = false;                          // mask volume, else mesh
  std::optional<io::MeshFormat> mesh_format;    // set for meshes
  std::optional<io::VolumeFormat> volume_format;
};

// Media types accepted on upload (documented in proto/openapi.yaml); "" and
// application/octet-stream mean "sniff". Throws UnsupportedFormat (415) for an unknown type, an
// unrecognisable body, or a body whose bytes are another format than its type says.
InputType classify_upload(const Upload& upload);

struct DecimateRequest {
  std::optional<std::size_t> faces;   // absolute target
  std::optional<double> fraction;     // of the optimised face count, in (0, 1)
  double max_error_mm = 0.1;          // quadric error bound, as a distance
};

struct OptimizeRequest {
  InputType input;
  const LoadedModel* model = nullptr;
  std::optional<int> stages;
  cascade::MaskPipeline pipeline = cascade::MaskPipeline::SliceAware;  // mask volumes only
  std::optional<std::int32_t> label;   // masks: one label (DICOM SEG: the Segment Number)
  bool all_labels = false;             // masks: every label, one surface each (a SEG's default)
  std::optional<Vec3> slice_direction; // nullopt: the volume's axis for masks, estimated for meshes
  io::MeshFormat output = io::MeshFormat::Draco;
  int quantization_bits = 16;
  std::optional<WorldFrame> frame;     // nullopt: the input's own (RAS for NIfTI, LPS for NRRD, SEG)
  std::optional<DecimateRequest> decimate;
};

// Throws Error: InvalidArgument (400) for bad or unknown query parameters, UnsupportedFormat (415).
OptimizeRequest parse_optimize_request(const HttpRequest& request, const ModelRegistry& models);

// Media type and file name of each output format.
const char* output_media_type(io::MeshFormat format) noexcept;
const char* output_extension(io::MeshFormat format) noexcept;

}  // namespace medmesh::server
