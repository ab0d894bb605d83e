#pragma once
// Zheng et al. 2011 bilateral filter, the paper's eq. 8: n_i ← normalize(Σ_{N_V(i)} A_j W_c W_s n_j) (eq. 8 divides
// by W_i, which only scales: same direction); σ_c = mean edge-adjacent centroid distance, σ_s = 0.35, n1 = 20 normal
// its, n2 = 10 vertex its (docs/algorithms.md, "Comparison filters").
#include <string_view>

#include "medmesh/filters/vertex_update.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

struct BilateralNormalParams {
  double sigma_c_multiplier = 1.0;  // σ_c = this × mean distance of edge-adjacent centroids
  double sigma_s = 0.35;            // range sigma on ‖n_i − n_j‖
  int iterations = 20;              // n1
};

// Mean distance between the centroids of edge-adjacent faces (Zheng's scale for σ_c).
double mean_adjacent_centroid_distance(const Positions& centroids, const MeshTopology& topo);

// Centre face excluded (Zheng's reference code); centroids and areas stay those of the input.
Positions bilateral_normal_filter(const Positions& normals, const Positions& centroids, const Eigen::VectorXd& areas,
                                  const MeshTopology& topo, const BilateralNormalParams& params,
                                  const Progress& progress = {}, std::string_view stage = "bilateral normal filter");

struct BilateralDenoisingParams {
  BilateralNormalParams normal;
  VertexUpdateParams vertex{.iterations = 10};  // n2
};

VertexUpdateReport bilateral_denoising(Mesh& mesh, const MeshTopology& topo, const BilateralDenoisingParams& params,
                                       const Progress& progress = {}, std::string_view stage = "bilateral");

}  // namespace medmesh::filters
