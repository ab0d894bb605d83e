#pragma once
// Smoothness as the RMS of discrete mean curvature H_i = ‖Δ_LB x_i‖/2 (docs/algorithms.md, "Metrics"),
// cotangent Laplace–Beltrami over mixed Voronoi areas (Meyer, Desbrun, Schröder, Barr 2003).
#include <Eigen/Core>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

// H_i per vertex in 1/mm; boundary vertices and vertices without area get NaN.
Eigen::VectorXd mean_curvature(const Mesh& mesh);

// sqrt(mean H_i²) over the vertices with a finite H_i; 0 when there are none.
double smoothness_rms(const Mesh& mesh);

}  // namespace medmesh::metrics
