#pragma once
// Taubin 1995 λ|μ smoothing: a λ pass then a μ pass per iteration, pass band 1/λ + 1/μ ≈ 0.113;
// defaults λ = 0.5, μ = −0.53, 30 pairs (the paper's Figs. 8–9), uniform weights
// (docs/algorithms.md, "Comparison filters").
#include <span>
#include <string_view>

#include "medmesh/filters/laplacian_weights.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

struct TaubinParams {
  int iterations = 30;  // λ+μ pairs
  double lambda = 0.5;
  double mu = -0.53;
  LaplacianWeighting weighting = LaplacianWeighting::Uniform;
  CotangentParams cot;
  bool fix_boundary = true;
};

// step_weights as in laplacian_smoothing (Moench's staircase-weighted λ|μ passes w_v).
void taubin_smoothing(Mesh& mesh, const MeshTopology& topo, const TaubinParams& params,
                      std::span<const double> step_weights = {}, const Progress& progress = {},
                      std::string_view stage = "taubin");

}  // namespace medmesh::filters
