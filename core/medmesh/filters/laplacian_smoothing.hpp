#pragma once
// Laplacian smoothing x_v ← x_v + λ s_v (Σ_u w_uv x_u − x_v) (the paper's eq. 4 with s_v = λ_v of eq. 7;
// s_v = 1 when no step weights are given); Jacobi, boundary fixed; defaults λ = 0.5, 10 iterations.
#include <cstdint>
#include <span>
#include <string_view>

#include "medmesh/filters/laplacian_weights.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

struct LaplacianParams {
  int iterations = 10;
  double lambda = 0.5;
  LaplacianWeighting weighting = LaplacianWeighting::Uniform;
  CotangentParams cot;
  bool fix_boundary = true;
};

// One Jacobi pass: next_v = x_v + lambda s_v (Σ_u w_uv x_u − x_v), next_v = x_v where fixed[v].
// Empty step_weights means s_v = 1, empty fixed means nothing is fixed. `next` must not alias `x`.
void laplacian_step(const Positions& x, const MeshTopology& topo, std::span<const double> weights, double lambda,
                    std::span<const double> step_weights, std::span<const std::uint8_t> fixed, Positions& next);

// Cotangent weights are recomputed every iteration (the positions change). step_weights, when
// given, holds one factor per vertex (the staircase-sensitive Laplacian passes λ_v).
void laplacian_smoothing(Mesh& mesh, const MeshTopology& topo, const LaplacianParams& params,
                         std::span<const double> step_weights = {}, const Progress& progress = {},
                         std::string_view stage = "laplacian");

}  // namespace medmesh::filters
