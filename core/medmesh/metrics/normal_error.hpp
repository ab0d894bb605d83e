#pragma once
// Mean angular normal error θ̄ in degrees (docs/algorithms.md, "Metrics"): against the normal of the
// reference triangle nearest each result face centroid (as for training pairs), or face by face for equal
// connectivity.
#include "medmesh/mesh.hpp"
#include "medmesh/metrics/triangle_index.hpp"

namespace medmesh::metrics {

struct NormalErrorStats {
  std::size_t faces = 0;  // faces compared (zero-area faces have no normal and are skipped)
  double mean_deg = 0;    // (1/|F|) Σ acos(clamp(n_f·n_f^gt, -1, 1))
  double rms_deg = 0;     // sqrt(mean θ²)
};

// Nearest-reference-face variant: works for any two meshes in the same world frame.
NormalErrorStats normal_error(const Mesh& result, const Mesh& reference);
NormalErrorStats normal_error(const Mesh& result, const Mesh& reference, const TriangleIndex& reference_index);

// Face f of the result against face f of the reference; throws InvalidArgument when the face
// counts differ.
NormalErrorStats normal_error_same_connectivity(const Mesh& result, const Mesh& reference);

}  // namespace medmesh::metrics
