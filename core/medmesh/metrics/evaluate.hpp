#pragma once
// One call for every quality metric of docs/algorithms.md, "Metrics" (distance, E_v, volume, normal error,
// aspect ratio, flips, self-intersections, smoothness) and its JSON form for the CLI and service.
#include <optional>

#include <nlohmann/json.hpp>

#include "medmesh/mesh.hpp"
#include "medmesh/metrics/aspect_ratio.hpp"
#include "medmesh/metrics/normal_error.hpp"
#include "medmesh/metrics/self_intersections.hpp"
#include "medmesh/metrics/surface_distance.hpp"
#include "medmesh/metrics/volume_ratio.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::metrics {

struct EvalParams {
  SurfaceDistanceParams distance;
  SelfIntersectionParams self_intersection;
  bool self_intersections = true;          // the slowest metric; off skips it
  bool same_connectivity_normals = false;  // also compare face f with face f when counts match
};

struct EvalReport {
  std::size_t result_vertices = 0, result_faces = 0;
  std::size_t reference_vertices = 0, reference_faces = 0;
  SurfaceDistanceReport distance;
  VolumeReport volume;
  NormalErrorStats normals;  // nearest reference face
  std::optional<NormalErrorStats> normals_same_connectivity;
  AspectRatioReport aspect;                                  // of the result
  std::optional<SelfIntersectionReport> self_intersections;  // of the result
  double smoothness = 0;                                     // RMS mean curvature of the result, 1/mm
  double reference_smoothness = 0;
  std::optional<std::size_t> flipped_faces;  // against `input`, when given
};

// `input` (optional) is the mesh the result was computed from, with the same connectivity, for
// the flipped-face count. Throws Unusable for meshes without faces, Cancelled via `progress`.
EvalReport evaluate(const Mesh& result, const Mesh& reference, const EvalParams& params = {},
                    const Mesh* input = nullptr, const Progress& progress = {});

nlohmann::json to_json(const EvalReport& report);

}  // namespace medmesh::metrics
