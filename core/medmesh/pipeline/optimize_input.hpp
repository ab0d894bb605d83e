#pragma once
// The optimisation use case that `medmesh optimize`, medmeshd (and through it the PACS hook) and
// the benches share: a decoded input — a mesh, or a mask's label layers — becomes one surface per
// chosen label, each optimised (the slice-aware reconstruction or the paper's cascade), optionally
// decimated, converted to the requested frame and merged, with a typed summary of what ran.
// Callers only decode, encode and format (docs/architecture.md, "Layers and request path").
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "medmesh/cascade/optimize.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/limits.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh::pipeline {

using OptimizeInput = std::variant<Mesh, volume::LabelLayers>;

// Which surfaces a mask yields: one label; every label (one surface each, labelled per vertex);
// by default a segmentation's segments one by one and a label map's non-zero voxels as one.
struct LabelChoice {
  std::optional<std::int32_t> label;  // DICOM SEG: the Segment Number
  bool all_labels = false;
};

struct DecimateTarget {
  std::optional<std::size_t> faces;  // in total, shared by the surfaces in proportion to their size
  std::optional<double> fraction;    // of each surface's faces, in (0, 1)
  double max_error_mm = 0.1;         // quadric error bound, as a distance
};

struct OptimizeJob {
  const cascade::CascadeModel* model = nullptr;
  std::string model_name;  // as reported (a service names models by file); empty: model->name
  cascade::OptimizeParams params;
  LabelChoice labels;  // masks only; a label with a mesh input is InvalidArgument
  std::optional<DecimateTarget> decimate;
  std::optional<WorldFrame> frame;  // nullopt: the input's own
};

struct SurfaceSummary {
  std::int32_t label = 0;  // 0: unlabelled (a mesh, or a label map's union)
  cascade::OptimizeReport report;
};

struct DecimationSummary {
  std::size_t faces_before = 0, faces_after = 0;
  bool reached_target = true;
  double max_error_mm = 0.0;
};

// A mesh input under the slice-aware pipeline: whether its voxel grid and mask were recovered
// (reconstruction/mc_grid_recovery.hpp), so the slice-aware reconstruction ran, or why the
// paper's cascade ran instead.
struct MeshGridSummary {
  bool recovered = false;
  std::string reason;           // when not recovered
  Vec3 spacing = Vec3::Zero();  // mm along the recovered grid's axes
};
// "recovered" or "not recovered: <reason>" (the X-Medmesh-Mesh-Grid header, the CLI's line).
std::string to_string(const MeshGridSummary& grid);
// {"recovered", "reason", "spacing_mm"} for the JSON reports.
nlohmann::json to_json(const MeshGridSummary& grid);

// Everything about a run except the geometry: what a service keeps with a finished job.
struct OptimizeSummary {
  std::string model_name, model_checksum;
  cascade::MaskPipeline pipeline = cascade::MaskPipeline::Cascade;
  WorldFrame frame = WorldFrame::Unknown;
  std::size_t faces = 0, vertices = 0;
  double volume_before = 0.0, volume_after = 0.0;  // mm³, summed over the surfaces
  std::vector<SurfaceSummary> surfaces;
  bool labels_chosen = false;                // a mask whose surfaces were picked or split by label
  std::optional<MeshGridSummary> mesh_grid;  // mesh inputs when the slice-aware pipeline was asked for
  std::optional<DecimationSummary> decimation;
  std::vector<std::pair<std::string, double>> stage_seconds;  // surface, detect, cascade[, decimate]
  const cascade::OptimizeReport& first() const { return surfaces.front().report; }
};

struct OptimizeOutcome {
  Mesh mesh;
  std::vector<std::int32_t> vertex_labels;  // one per vertex when surfaces were split by label
  OptimizeSummary summary;
};

// Meshes are cleaned first (Unusable when no face is left); masks are checked against
// limits.max_voxels and each surface against limits.max_faces (TooLarge). Throws what the stages
// throw (Cancelled through progress).
OptimizeOutcome optimize_input(OptimizeInput input, const OptimizeJob& job, const InputLimits& limits,
                               const Progress& progress = {});

// "medmesh <version> model <name> <checksum> frame <frame>": the comment written into the output.
std::string provenance(const OptimizeSummary& summary);

// The provenance comment, and per-vertex labels where `format` keeps them (Draco only).
io::MeshWriteOptions write_options(const OptimizeOutcome& outcome, io::MeshFormat format);

}  // namespace medmesh::pipeline
